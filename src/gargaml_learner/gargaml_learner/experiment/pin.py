"""Which code a sweep runs: one commit, pinned on the sweep's first start.

Runs of one sweep must not mix code versions while people keep committing to
the checkout. So the first start records `git rev-parse HEAD` as the sweep's
`code_commit` (manifest.yaml and results/<name>/sweep.yaml), checks that commit
out as a detached worktree, experiments/<name>/code/<commit[:12]>/, and re-execs
the driver from it: the plan (presets), the train processes and their simulators
all import that commit's Python code. Results and the work directory stay where
the command was started (the exec keeps the working directory and the arguments).

One worktree per commit, never checked out again: a `--repin` while an earlier
driver still runs cannot change the code under its train processes.

`--allow-dirty` runs the working tree as is instead, recorded as `<HEAD>-dirty`
(nothing protects it from edits while the sweep runs, so it is never taken for
the clean commit). `--pin COMMIT` pins a new sweep to an earlier commit instead of
HEAD, for example the commit another sweep ran, so that its runs can be reused
(reuse.py).

The driver that settles the pin handles `--pin` and `--reuse` itself, before the
re-exec, and leaves them out of the re-exec'd command: the pinned commit's driver
may predate them.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Callable

from .sweep import DEFINITION, DIRTY, MANIFEST, SweepError, load_yaml
from .sweep import short_commit as short

# set for the re-exec'd driver: the pin its parent settled (the child does not settle it again,
# and refuses to run if it still does not import the pinned code, instead of exec'ing in a loop)
CODE_ENV = "GARGAML_EXPERIMENT_CODE"
PACKAGES = ("gargaml_learner", "fetch_sim_node", "gargaml_common")   # src/<package>: the Python code a run imports
PACKAGE_DIR = Path(__file__).resolve().parents[1]  # the running gargaml_learner package
# options (each with one value) of the driver that settles the pin only: not passed to the re-exec
SETTLING_OPTIONS = ("--pin", "--reuse")


def git(repo: Path, *args: str) -> str:
    """A git command's stdout; SweepError with git's message if it fails."""
    r = subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True)
    if r.returncode != 0:
        raise SweepError(f"git {' '.join(args)} in {repo}: {(r.stderr or r.stdout).strip()}")
    return r.stdout.strip()


def code_checkout() -> Path:
    """The git checkout the running code comes from (its top level)."""
    try:
        return Path(git(PACKAGE_DIR, "rev-parse", "--show-toplevel"))
    except SweepError:
        raise SweepError(f"the running code ({PACKAGE_DIR}) is not in a git checkout, so the sweep cannot be "
                         "pinned to a commit; run it from a clone of the repository") from None


def src_changes(repo: Path) -> list[str]:
    """Tracked files under src/ that differ from HEAD (staged or not)."""
    return git(repo, "diff", "--name-only", "HEAD", "--", "src").splitlines()


def working_tree_version(repo: Path, allow_dirty: bool) -> str:
    """What a sweep started now would pin: HEAD, or HEAD-dirty with --allow-dirty (the working
    tree as is); SweepError when tracked files under src/ have uncommitted changes."""
    head = git(repo, "rev-parse", "HEAD")
    if allow_dirty:
        return head + DIRTY
    changed = src_changes(repo)
    if changed:
        raise SweepError(f"{len(changed)} tracked file(s) under {repo}/src have uncommitted changes "
                         f"({', '.join(changed[:3])}{', ...' if len(changed) > 3 else ''}); a sweep runs one "
                         f"commit: commit them, or give --allow-dirty to run the working tree as is "
                         f"(recorded as {short(head + DIRTY)})")
    return head


def resolve_commit(repo: Path, ref: str) -> str:
    """The full hash of commit `ref` (a hash, a prefix, a tag or a branch); SweepError if it names none."""
    r = subprocess.run(["git", "-C", str(repo), "rev-parse", "--verify", "--quiet", f"{ref}^{{commit}}"],
                       capture_output=True, text=True)
    if r.returncode != 0 or not r.stdout.strip():
        raise SweepError(f"--pin {ref}: not a commit of {repo}")
    return r.stdout.strip()


def checkout_is(repo: Path, commit: str) -> bool:
    """Whether the checkout's Python code is `commit` right now (HEAD, no changes under src/)."""
    return git(repo, "rev-parse", "HEAD") == commit and not src_changes(repo)


def recorded_pin(work_dir: Path, results_dir: Path) -> str | None:
    """The sweep's code_commit: the committed results/<name>/sweep.yaml first (what its results
    are compared against on every machine), else the local manifest."""
    for path in (Path(results_dir) / DEFINITION, Path(work_dir) / MANIFEST):
        commit = load_yaml(path).get("code_commit")
        if commit:
            return str(commit)
    return None


def code_dir(work_dir: Path, commit: str) -> Path:
    return Path(work_dir).resolve() / "code" / commit[:12]


def ensure_worktree(repo: Path, tree: Path, commit: str) -> Path:
    """A detached worktree of `commit` at `tree`, created if missing, checked if present."""
    if tree.exists():
        try:
            here = git(tree, "rev-parse", "HEAD")
            top = Path(git(tree, "rev-parse", "--show-toplevel"))
        except SweepError:
            here, top = None, None
        if here != commit or top != tree:
            raise SweepError(f"{tree} is not a worktree of {short(commit)}; remove it (it only holds a copy of "
                             "committed code) and run this again")
        changed = git(tree, "diff", "--name-only", "HEAD").splitlines()
        if changed:
            raise SweepError(f"{tree}, the sweep's pinned code, has local changes ({', '.join(changed[:3])}); "
                             f"runs must use the commit as it is: undo them (git -C {tree} checkout -- .)")
        return tree
    if subprocess.run(["git", "-C", str(repo), "cat-file", "-e", f"{commit}^{{commit}}"],
                      capture_output=True).returncode != 0:
        raise SweepError(f"the sweep is pinned to commit {short(commit)}, which is not in the history of {repo}: "
                         "fetch it, or give --repin to run the sweep at HEAD (its finished runs become stale)")
    tree.parent.mkdir(parents=True, exist_ok=True)
    (tree.parent / "COLCON_IGNORE").touch()   # a plain `colcon build` must not find the packages twice
    # --force: a worktree deleted by hand is still registered ("missing but already registered")
    git(repo, "worktree", "add", "--force", "--detach", str(tree), commit)
    return tree


def runs_from(tree: Path) -> bool:
    """Whether this process imports its Python code from `tree` (each of PACKAGES that `tree`
    has: a commit from before gargaml_common has two)."""
    import importlib
    dirs = [PACKAGE_DIR] + [Path(importlib.import_module(p).__file__).parent for p in PACKAGES[1:]
                            if (tree / "src" / p).is_dir()]
    return all(d.resolve().is_relative_to(tree.resolve()) for d in dirs)


def child_argv(argv: list[str]) -> list[str]:
    """`argv` without SETTLING_OPTIONS and their values (`--pin X` and `--pin=X` alike)."""
    out, skip = [], False
    for arg in argv:
        if skip:
            skip = False
        elif arg in SETTLING_OPTIONS:
            skip = True
        elif not any(arg.startswith(option + "=") for option in SETTLING_OPTIONS):
            out.append(arg)
    return out


def reexec(tree: Path, commit: str) -> None:
    """Run this `gargaml experiment` command again from `tree`, without SETTLING_OPTIONS (does not return)."""
    if sys.argv[1:2] != ["experiment"]:     # called in-process (a test): never replace the caller
        raise SweepError("the pinned code can only be run from the command line (`gargaml experiment ...`); "
                         "in-process, give --allow-dirty")
    path = os.pathsep.join(str(tree / "src" / p) for p in PACKAGES)
    env = dict(os.environ, **{CODE_ENV: commit})
    env["PYTHONPATH"] = path + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(sys.executable, [sys.executable, "-m", "gargaml_learner.cli", *child_argv(sys.argv[1:])], env)


def from_pinned_code(work_dir: Path, pin: str | None) -> bool:
    """For commands that only read a sweep (status, video): re-exec from its pinned worktree when
    that is here and this process does not run it (then it does not return); False when this
    process runs other code than the pin."""
    if not pin or pin.endswith(DIRTY):     # no worktree to run: a dirty pin ran the working tree
        return True
    tree = code_dir(work_dir, pin)
    if runs_from(tree):
        return True
    if tree.is_dir() and not os.environ.get(CODE_ENV):
        reexec(tree, pin)
    try:
        return checkout_is(code_checkout(), pin)
    except SweepError:      # the running code is not in a git checkout
        return False


def settle_pin(name: str, work_dir: Path, results_dir: Path, repin: bool = False, allow_dirty: bool = False,
               dry_run: bool = False, log=print, pin_to: str | None = None,
               on_pin: Callable[[str], None] | None = None) -> str:
    """The commit sweep `name` runs. Re-execs the driver from the pinned worktree when this
    process does not run that code already (then it does not return); SweepError on a dirty
    src/ (without --allow-dirty) or a pin that cannot be honoured.

    ``pin_to``: the commit a new sweep (or one moved with ``repin``) is pinned to instead of
    HEAD. ``on_pin(commit)``: called once the pin is settled and its code is here, in this
    process, before any re-exec (the re-exec'd driver does not call it again)."""
    inherited = os.environ.get(CODE_ENV)
    if inherited:                              # the re-exec'd driver: its parent settled the pin
        if not runs_from(code_dir(work_dir, inherited)):
            raise SweepError(f"re-run from {code_dir(work_dir, inherited)}, this process still imports "
                             f"{PACKAGE_DIR}: is PYTHONPATH overridden?")
        return inherited
    repo = code_checkout()
    pin = _chosen_pin(name, repo, recorded_pin(work_dir, results_dir), repin, allow_dirty, pin_to, log)
    on_pin = on_pin or (lambda commit: None)
    head = git(repo, "rev-parse", "HEAD")
    if pin.endswith(DIRTY):                    # the working tree as is: only where it was pinned
        if not allow_dirty or pin != head + DIRTY:
            raise SweepError(f"sweep {name} is pinned to the uncommitted working tree of {short(pin)} (this "
                             f"checkout is at {short(head)}): give --allow-dirty to go on with it as is (same "
                             "HEAD only), or --repin to pin the current code (its finished runs become stale)")
        log(f"sweep {name} runs the working tree as is ({short(pin)}, --allow-dirty)")
        on_pin(pin)
        return pin
    log(f"sweep {name} is pinned to {short(pin)}"
        + (f" (this checkout is at {short(head)})" if head != pin else ""))
    tree = code_dir(work_dir, pin)
    if runs_from(tree) or (dry_run and not tree.exists() and checkout_is(repo, pin)):
        on_pin(pin)                            # (a dry run writes nothing: this checkout is the pin right now)
        return pin
    ensure_worktree(repo, tree, pin)
    on_pin(pin)
    reexec(tree, pin)
    raise AssertionError("unreachable: exec returned")


def _chosen_pin(name: str, repo: Path, earlier: str | None, repin: bool, allow_dirty: bool, pin_to: str | None,
                log) -> str:
    """The recorded pin, or the new one: ``pin_to`` (--pin) or the working tree's version."""
    if pin_to and allow_dirty:
        raise SweepError("--pin names a commit to run and --allow-dirty the working tree: give one of them")
    requested = resolve_commit(repo, pin_to) if pin_to else None
    if requested and earlier and requested != earlier and not repin:
        raise SweepError(f"sweep {name} is pinned to {short(earlier)}, not {short(requested)} (--pin): give "
                         f"--repin as well to move it (its runs finished at {short(earlier)} become stale)")
    if earlier is not None and not repin:
        return earlier
    pin = requested or working_tree_version(repo, allow_dirty)
    if earlier and earlier != pin:
        log(f"sweep {name}: --repin moves its code from {short(earlier)} to {short(pin)} "
            f"(runs finished at {short(earlier)} become stale)")
    return pin

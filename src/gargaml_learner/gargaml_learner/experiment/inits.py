"""Fine-tuning inits that outlive the machine: a pre-training run's networks, committed beside its results.

A fine-tuning run starts from its init run's training checkpoint, `runs/<init>/checkpoints/last.pt`
in the work dir (about 25 MB with its replay buffers, never committed). On a fresh machine that file
is gone, and the runner used to train the finished init again (1-2 h for a pre-training run of the
full sweep) before its fine-tuning runs could start. So:

- when an init lands, `results/<sweep>/<init>/init.pt` gets what a fine-tuning run reads of the
  checkpoint (core.checkpoint.init_state: SAC weights and temperature, normaliser, obs_dim, about
  1.5 MB), committed with its results (Sweep.publish; for a sweep pinned to a commit older than
  this module, a watcher process beside the pinned driver writes and commits it: `watch`);
- before a sweep runs, each finished init whose checkpoint is missing gets its run directory back
  from the results: config.yaml, metrics.csv and init.pt as checkpoints/last.pt, and the
  manifest's state for it (done, the pinned code). The runner then sees a checkpoint of the plan
  and starts the fine-tuning runs from it. A fine-tuning run from init.pt is the run from the
  whole checkpoint: it reads nothing else of it (test_experiment_inits.py checks they are equal).

An init is restored only where its results ran the sweep's pinned code and init.pt belongs to
those results (the `results_finished` tag is run.json's `finished`); otherwise the runner's own
rule holds: the init is run again.
"""
from __future__ import annotations

import argparse
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Iterable

import yaml

from ..files import write_atomic
from .sweep import INIT_FILE, MANIFEST, completed_epochs, git_commit, load_yaml, read_json, short_commit

CHECKPOINT = Path("checkpoints") / "last.pt"   # a run directory's training checkpoint (run_dir.CHECKPOINT_NAME)
WATCH_POLL_S = 30.0


def _init_file_matches(path: Path, run_json: dict) -> bool:
    """Whether init.pt at ``path`` was written for these results (a rerun's results need a new one)."""
    from ..core.checkpoint import CheckpointError, load_checkpoint
    try:
        return load_checkpoint(path).get("results_finished") == run_json.get("finished")
    except CheckpointError:
        return False


def _landed(results_dir: Path, name: str, code_commit: str) -> dict | None:
    """run.json of init ``name``'s results when they ran ``code_commit`` and hold complete metrics."""
    run_json = read_json(results_dir / name / "run.json")
    if run_json.get("code_commit") != code_commit or not run_json.get("epochs"):
        return None
    if completed_epochs(results_dir / name / "metrics.csv") < int(run_json["epochs"]):
        return None
    return run_json


def restore_inits(names: Iterable[str], work_dir: Path, results_dir: Path, code_commit: str,
                  dry_run: bool = False, log: Callable[[str], None] = print) -> list[str]:
    """Give each finished init in ``names`` whose checkpoint is missing its run directory back from
    its committed init.pt (see the module docstring); the names restored (a dry run: would be)."""
    restored = []
    for name in names:
        run_dir, src = work_dir / "runs" / name, results_dir / name / INIT_FILE
        if (run_dir / CHECKPOINT).is_file() or not src.is_file():
            continue
        run_json = _landed(results_dir, name, code_commit)
        if run_json is None or not _init_file_matches(src, run_json):
            log(f"{name}: {src} is not of its results at {short_commit(code_commit)}: not restored")
            continue
        restored.append(name)
        if dry_run:
            log(f"would restore {name}'s checkpoint from {src} (what its fine-tuning runs start from)")
            continue
        (run_dir / CHECKPOINT.parent).mkdir(parents=True, exist_ok=True)
        for f in ("config.yaml", "metrics.csv"):
            shutil.copyfile(results_dir / name / f, run_dir / f)
        shutil.copyfile(src, run_dir / f"{CHECKPOINT}.tmp")
        (run_dir / f"{CHECKPOINT}.tmp").replace(run_dir / CHECKPOINT)
        _record_restored(work_dir, name, code_commit, int(run_json["epochs"]), src)
        log(f"restored {name}'s checkpoint from {src}: its fine-tuning runs start from it (it is not run again)")
    return restored


def _record_restored(work_dir: Path, name: str, code_commit: str, epochs: int, src: Path) -> None:
    """The manifest's state of a restored init: done, at the pinned code (what the runner of any
    version checks before it takes a run directory's checkpoint for one of the plan)."""
    doc = load_yaml(work_dir / MANIFEST)
    state = doc.setdefault("state", {})
    if not isinstance(state, dict):
        state = doc["state"] = {}
    entry = state.get(name) if isinstance(state.get(name), dict) else {}
    entry.setdefault("attempts", [])
    entry.update(status="done", code_commit=code_commit, epochs=epochs, init_restored_from=str(src))
    state[name] = entry
    write_atomic(work_dir / MANIFEST, yaml.safe_dump(doc, sort_keys=False))


def save_inits(names: Iterable[str], work_dir: Path, results_dir: Path, code_commit: str, commit: bool,
               log: Callable[[str], None] = print) -> list[Path]:
    """For each init in ``names`` whose results have landed (at ``code_commit``) without an init.pt of
    them, while its checkpoint is here and at their final epoch: write init.pt, and with ``commit``
    commit it. Returns the files written."""
    from ..core.checkpoint import CheckpointError, init_state, load_checkpoint, save_checkpoint
    written = []
    for name in names:
        dst, ckpt = results_dir / name / INIT_FILE, work_dir / "runs" / name / CHECKPOINT
        run_json = _landed(results_dir, name, code_commit)
        if run_json is None or not ckpt.is_file() or (dst.is_file() and _init_file_matches(dst, run_json)):
            continue
        try:
            state = load_checkpoint(ckpt)   # 25 MB: read once, for the epoch check and the init
            if int(state["trainer"]["epoch"]) != int(run_json["epochs"]):
                continue   # a checkpoint of another attempt (a rerun in progress): not these results'
            save_checkpoint(dst, {**init_state(state, ckpt), "results_finished": run_json.get("finished")})
        except (CheckpointError, KeyError, TypeError, ValueError) as e:
            log(f"warning: {name}: no {INIT_FILE} from {ckpt}: {e}")
            continue
        written.append(dst)
        log(f"{name}: wrote {dst} (what its fine-tuning runs start from on a fresh machine)")
    if commit:
        commit_inits([results_dir / n / INIT_FILE for n in names], log)
    return written


def commit_inits(paths: list[Path], log: Callable[[str], None] = print) -> None:
    """Commit each of ``paths`` that exists and is not committed as it is (one commit each)."""
    for path in paths:
        if not path.is_file():
            continue
        status = subprocess.run(["git", "-C", str(path.parent), "status", "--porcelain", "--", path.name],
                                capture_output=True, text=True)
        if status.returncode != 0 or not status.stdout.strip():
            continue   # not in a repository, or committed as is
        why = git_commit([path], f"results: {path.parent.parent.name}/{path.parent.name} {INIT_FILE} "
                                 "(what its fine-tuning runs start from)")
        if why:
            log(f"warning: {path} not committed: {why}")


def watcher_command(names: list[str], work_dir: Path, results_dir: Path, code_commit: str, commit: bool) -> list[str]:
    """The command of `watch` beside a pinned driver whose code writes no init.pt itself."""
    cmd = [sys.executable, "-m", "gargaml_learner.experiment.inits", "--work-dir", str(work_dir),
           "--results-dir", str(results_dir), "--code-commit", code_commit, *(["--commit"] if commit else [])]
    return cmd + [arg for name in names for arg in ("--init", name)]


def watch(names: list[str], work_dir: Path, results_dir: Path, code_commit: str, commit: bool,
          poll_s: float = WATCH_POLL_S, log: Callable[[str], None] = print) -> int:
    """`save_inits` every ``poll_s`` until SIGTERM / SIGINT (then once more)."""
    stop = []
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.append(True))
    while not stop:
        save_inits(names, work_dir, results_dir, code_commit, commit, log)
        deadline = time.monotonic() + poll_s
        while not stop and time.monotonic() < deadline:
            time.sleep(0.2)
    save_inits(names, work_dir, results_dir, code_commit, commit, log)
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gargaml_learner.experiment.inits",
                                description="write and commit init.pt of each init run as it lands (beside a "
                                            "pinned driver whose code does not), until SIGTERM")
    p.add_argument("--work-dir", type=Path, required=True)
    p.add_argument("--results-dir", type=Path, required=True)
    p.add_argument("--code-commit", required=True)
    p.add_argument("--init", action="append", default=[], dest="inits", metavar="RUN")
    p.add_argument("--commit", action="store_true")
    p.add_argument("--poll-s", type=float, default=WATCH_POLL_S)
    a = p.parse_args(argv)
    from .runner import log
    return watch(a.inits, a.work_dir, a.results_dir, a.code_commit, a.commit, a.poll_s, log)


if __name__ == "__main__":
    sys.exit(main())

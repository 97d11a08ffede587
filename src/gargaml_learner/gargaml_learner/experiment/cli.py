"""`gargaml experiment`: the paper's two experiments as resumable, parallel sweeps of `gargaml train`.

    gargaml experiment goals --tasks FetchReach             # experiment 1 (Figure 2): sac_her vs gargaml
    gargaml experiment tasks                                # experiment 2 (Figure 3): pre-train, fine-tune
    gargaml experiment plot results/<sweep>                 # tables, statistics, figures from committed data
    gargaml experiment compare results/<a> results/<b> --out results/<name>   # sweeps side by side (ablations)
    gargaml experiment status experiments/<sweep>
    gargaml experiment video runs/<run>/checkpoints/last.pt --out run.gif
    gargaml experiment tensorboard runs/<run> ...           # TensorBoard events from metrics.csv

A sweep lives in experiments/<name>/ (run directories, logs, manifest) and
copies each finished run's metrics to results/<name>/ (commit them: --commit).
Rerunning the same command continues a killed or interrupted sweep; finished
runs are never repeated. A sweep runs the commit it was first started at (a git
worktree in experiments/<name>/code/); --repin moves it to HEAD. With
--ray [ADDRESS] the runs are Ray tasks on a cluster instead of local processes
(ray_engine.py; the sweep directory on storage the nodes share). See
docs/EXPERIMENTS.md.
"""
from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from ..safe_yaml import short
from .spec import FRESH_SEEDS, HELD_OUT_TASK, INITS, TRAIN_TASKS

MAX_NAME = 100  # a sweep name names directories (255 bytes a component) and, with a run's, a ROS namespace


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("experiment", help="the paper's experiments as sweeps: run, resume, plot, videos",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])
    sub = p.add_subparsers(dest="experiment_command", metavar="SUBCOMMAND")
    _add_goals(sub)
    _add_tasks(sub)
    from .evaluate import register as register_evaluate
    register_evaluate(sub)
    _add_plot(sub)
    from .compare import register as register_compare
    register_compare(sub)
    _add_status(sub)
    _add_video(sub)
    _add_tensorboard(sub)


def _add_goals(sub: argparse._SubParsersAction) -> None:
    g = sub.add_parser("goals", help="experiment 1: sac_her and gargaml per task, train zones A-C, test zone D",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    g.add_argument("--tasks", nargs="+", default=list(TRAIN_TASKS), metavar="TASK")
    g.add_argument("--algos", nargs="+", default=["sac_her", "gargaml"], metavar="ALGO",
                   help="sac_her, gargaml (mtl on one task is possible too)")
    _sweep_args(g, "goals")
    g.set_defaults(func=cmd_goals)


def _add_tasks(sub: argparse._SubParsersAction) -> None:
    t = sub.add_parser("tasks", help="experiment 2: pre-train gargaml / mtl, fine-tune sac_her from each init",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    t.add_argument("--train-tasks", nargs="+", default=list(TRAIN_TASKS), metavar="TASK")
    t.add_argument("--test-task", default=HELD_OUT_TASK, help="the held-out task")
    t.add_argument("--finetune-tasks", nargs="*", metavar="TASK", default=None,
                   help="training tasks also fine-tuned on from each init (default: all of --train-tasks; "
                        "give none to fine-tune on the held-out task only)")
    t.add_argument("--inits", nargs="+", default=list(INITS), choices=INITS)
    t.add_argument("--pretrain-epochs", nargs="+", type=_epochs_spec, metavar="[ALGO=]N",
                   help="epochs of the gargaml / mtl runs: N for both, or per algorithm, e.g. mtl=30 gargaml=5 "
                        "(equal env steps: a gargaml epoch collects every task; default: --epochs or preset)")
    t.add_argument("--finetune-epochs", type=int, help="epochs of the fine-tuning runs")
    t.add_argument("--pretrain-set", action="append", default=[], metavar="KEY=VALUE")
    t.add_argument("--finetune-set", action="append", default=[], metavar="KEY=VALUE")
    _sweep_args(t, "tasks")
    t.set_defaults(func=cmd_tasks)


def _add_plot(sub: argparse._SubParsersAction) -> None:
    pl = sub.add_parser("plot", help="statistics and figures of a sweep from its results folder (or sweep dir)")
    pl.add_argument("dir", help="results/<sweep> (or experiments/<sweep>)")
    pl.add_argument("--reps", type=int, default=2000, help="bootstrap resamples")
    pl.add_argument("--no-plots", action="store_true", help="tables only")
    pl.set_defaults(func=cmd_plot)


def _add_status(sub: argparse._SubParsersAction) -> None:
    st = sub.add_parser("status", help="what a sweep has run, is running and has left")
    st.add_argument("dir", help="experiments/<sweep> (or results/<sweep>)")
    st.set_defaults(func=cmd_status)


def _add_video(sub: argparse._SubParsersAction) -> None:
    v = sub.add_parser("video", help="evaluation episodes of a checkpoint (or of each method of a sweep) to GIF/MP4")
    v.add_argument("source", help="a checkpoint (checkpoints/last.pt), a run directory, or experiments/<sweep>")
    v.add_argument("--task", help="task (default: the checkpoint's evaluation task)")
    v.add_argument("--out", help="output .gif/.mp4 (default: next to the checkpoint; a sweep: "
                                 "results/<sweep>/videos/)")
    v.add_argument("--episodes", type=int, default=2)
    v.add_argument("--seed", type=int, default=0)
    v.add_argument("--goal-split", default="test")
    v.add_argument("--width", type=int, default=320)
    v.add_argument("--height", type=int, default=240)
    v.set_defaults(func=cmd_video)


def _add_tensorboard(sub: argparse._SubParsersAction) -> None:
    tb = sub.add_parser("tensorboard", help="write TensorBoard scalars next to metrics.csv of run directories")
    tb.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
    tb.add_argument("--rewrite", action="store_true", help="write every epoch again (hides earlier events)")
    tb.set_defaults(func=cmd_tensorboard)


LOCAL_RAY = "local"   # `--ray` without an address: a local Ray cluster on this machine


def _sweep_args(p: argparse.ArgumentParser, experiment: str) -> None:
    # (no fetch_sim_node.sim import here: it imports mujoco, which fixes MUJOCO_GL for `video`)
    p.add_argument("--name", help=f"sweep name (default: {experiment}-<preset>)")
    p.add_argument("--sweep-dir", help="working directory (default: experiments/<name>)")
    p.add_argument("--results-dir", help="results folder (default: results/<name>)")
    p.add_argument("--preset", default="budget", help="`gargaml train --preset` of every run")
    p.add_argument("--seeds", nargs="+", type=int, default=list(FRESH_SEEDS),
                   help="training seeds (default: 101-105, never used while tuning the presets; 1-5 were)")
    p.add_argument("--epochs", type=int, help="override the preset's epochs for every run")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="`gargaml train --set` passthrough for every run (repeatable)")
    p.add_argument("--train-split", default="train", help="goal zone of training episodes (train = A-C)")
    p.add_argument("--eval-split", default="test", help="goal zone of evaluation episodes (test = D)")
    p.add_argument("--jobs", type=int, help="runs at once (default: the core count; with --ray, as many as "
                                            "the cluster has room for)")
    p.add_argument("--ray", nargs="?", const=LOCAL_RAY, metavar="ADDRESS",
                   help="run the sweep on a Ray cluster: auto, HOST:PORT, ray://HOST:PORT, or no address for a "
                        "local cluster on this machine; each run is a Ray task of 2 CPUs; the sweep directory must "
                        "be on storage every node mounts at the same path (docs/EXPERIMENTS.md, On a cluster)")
    p.add_argument("--ray-retries", type=int, default=3, metavar="N",
                   help="with --ray: retries of a run whose node or train process dies (it resumes from its "
                        "last checkpoint)")
    p.add_argument("--in-process", action="store_true", help="runs step the simulator in-process (no ROS)")
    p.add_argument("--bags", action="store_true", help="record each run's bag (experiments/<name>/bags/<run>)")
    p.add_argument("--commit", action="store_true", help="git add + commit each finished run's metrics")
    p.add_argument("--sim-timeout", type=float, help="`gargaml train --sim-timeout`")
    p.add_argument("--no-tensorboard", action="store_true", help="no TensorBoard events in the run directories")
    p.add_argument("--no-report", action="store_true", help="no statistics / figures at the end")
    p.add_argument("--reps", type=int, default=2000, help="bootstrap resamples of the statistics")
    p.add_argument("--videos", action="store_true",
                   help="at the end, render evaluation episodes of each method and task to results/<name>/videos")
    p.add_argument("--dry-run", action="store_true", help="print the plan (and what is finished) and exit")
    p.add_argument("--repin", action="store_true",
                   help="pin the sweep to the current HEAD (its runs finished at the old pin become stale)")
    p.add_argument("--allow-dirty", action="store_true",
                   help="run the working tree as is, uncommitted changes under src/ included "
                        "(recorded as <HEAD>-dirty), instead of the pinned commit's worktree")
    p.add_argument("--pin", metavar="COMMIT",
                   help="pin a new sweep (or, with --repin, move one) to this commit instead of HEAD: for "
                        "example the commit of a sweep whose runs --reuse takes")
    p.add_argument("--reuse", action="append", default=[], metavar="RESULTS_DIR",
                   help="take the finished runs of another sweep (results/<sweep>) that are the same run as one "
                        "planned here (same train arguments, same pinned commit, same simulator mode) instead of "
                        "running them again: their results are copied here, naming the source (repeatable)")


# ---------------------------------------------------------------------------- commands
def cmd_goals(args) -> int:
    from .spec import goals_runs
    err = _check_tasks(args.tasks) or _check_algos(args.algos) or _check_splits(args.train_split, args.eval_split)
    if err:
        return _error(err)
    runs = goals_runs(args.tasks, args.algos, args.seeds, preset=args.preset, epochs=args.epochs,
                      sets=args.overrides, train_split=args.train_split, eval_split=args.eval_split)
    return _run_sweep(args, "goals", runs)


def cmd_tasks(args) -> int:
    from .spec import tasks_runs
    finetune = list(args.train_tasks) if args.finetune_tasks is None else list(args.finetune_tasks)
    if finetune in (["none"], ["None"]):
        finetune = []
    err = _check_tasks([*args.train_tasks, args.test_task, *finetune]) or \
        _check_splits(args.train_split, args.eval_split)
    if err:
        return _error(err)
    runs = tasks_runs(args.train_tasks, args.test_task, finetune, args.inits, args.seeds, preset=args.preset,
                      epochs=args.epochs, pretrain_epochs=_pretrain_epochs(args.pretrain_epochs),
                      finetune_epochs=args.finetune_epochs, sets=args.overrides, pretrain_sets=args.pretrain_set,
                      finetune_sets=args.finetune_set, train_split=args.train_split, eval_split=args.eval_split)
    return _run_sweep(args, "tasks", runs)


def _check_tasks(tasks) -> str | None:
    from fetch_sim_node.sim import UnknownTaskError, check_task
    try:
        for task in tasks:
            check_task(task)
    except UnknownTaskError as e:
        return str(e)
    return None


def _check_splits(*splits) -> str | None:
    from fetch_sim_node.sim import GOAL_SPLITS
    bad = [s for s in splits if s not in GOAL_SPLITS]
    return f"unknown goal split(s) {', '.join(bad)}; valid: {', '.join(GOAL_SPLITS)}" if bad else None


def _check_algos(algos) -> str | None:
    from ..core.config import ALGORITHMS
    bad = [a for a in algos if a not in ALGORITHMS]
    return f"unknown algorithm(s) {', '.join(bad)}; valid: {', '.join(ALGORITHMS)}" if bad else None


def _error(msg: str) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return 2


class _Refused(Exception):
    """An argument or a setup the sweep refuses before it writes anything (`error: ...`, exit 2)."""


def _run_sweep(args, experiment: str, runs) -> int:
    """Check the arguments, choose the engine, pin the code (this may re-exec the command from the
    pinned worktree), then print the plan (--dry-run) or run the sweep and its summary."""
    from ..core.config import ConfigError
    from .sweep import Sweep, SweepError

    err = _check_counts(args)
    if err:
        return _error(err)
    try:          # before anything is written, and before the re-exec from the pinned code
        ray_engine = _ray_engine(args)
    except _Refused as e:
        return _error(str(e))
    name = args.name or f"{experiment}-{Path(args.preset).stem}"
    err = _check_seeds(args.seeds) or _check_name(name)
    if err:
        return _error(err)
    work = Path(args.sweep_dir or Path("experiments") / name)
    results = Path(args.results_dir or Path("results") / name)
    err = _precision_check(args, name, work, results)
    if err:
        return _error(err)
    try:
        code_commit = _pin_and_resolve(args, experiment, name, work, results, runs)
    except (ConfigError, SweepError) as e:
        return _error(str(e))
    sweep = Sweep(name, experiment, work, results, runs, _sweep_options(args), code_commit=code_commit)
    if args.dry_run:
        return _dry_run(sweep)
    if ray_engine is None:
        return _locked_sweep(args, sweep, name, work, None)
    return _ray_sweep(args, sweep, name, work, ray_engine)


def _precision_check(args, name: str, work: Path, results: Path) -> str | None:
    """Refuse to go on where `precision: auto` resolves otherwise than for the sweep's runs and those of
    the sweeps --reuse names (precision.py). A dry run only warns."""
    from .precision import precision_conflict
    from .runner import log
    conflict = precision_conflict(name, [results, work / "runs", *map(Path, args.reuse)])
    if conflict and args.dry_run:
        log(f"warning: {conflict}")
        return None
    return conflict


def _check_counts(args) -> str | None:
    if args.jobs is not None and args.jobs < 1:
        return f"--jobs must be >= 1, got {args.jobs}"
    if args.reps < 1:
        return f"--reps must be >= 1 (bootstrap resamples), got {args.reps}"
    if args.ray_retries < 0:
        return f"--ray-retries must be >= 0, got {args.ray_retries}"
    return None


def _check_seeds(seeds: list[int]) -> str | None:
    if not seeds or any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        return f"--seeds must be distinct non-negative integers, got {seeds}"
    return None


def _check_name(name: str) -> str | None:
    if not name.replace("-", "").replace("_", "").replace(".", "").isalnum():
        return f"--name {short(name)}: use letters, digits, '-', '_' and '.' only"
    if len(name) > MAX_NAME:
        return (f"--name is {len(name)} characters long; at most {MAX_NAME} (it names directories and "
                "ROS namespaces)")
    return None


def _ray_address(args) -> str | None:
    """The --ray address for ray.init; None: a local cluster."""
    return None if args.ray == LOCAL_RAY else args.ray


def _ray_engine(args):
    """The ray_engine module with --ray, None without; _Refused where Ray is not installed or the
    cluster cannot take a run. A dry run and the re-exec'd driver (its parent probed) do not probe."""
    from .pin import CODE_ENV
    if args.ray is None:
        return None
    try:
        from . import ray_engine   # imports ray: only here, so that local sweeps never need it
    except ImportError as e:
        if (getattr(e, "name", None) or "").split(".")[0] != "ray":
            raise
        raise _Refused("--ray needs Ray, which is not installed here: scripts/setup.sh installs the version "
                       "pinned in requirements.txt (or pip install 'ray==2.40.0')") from None
    if not args.dry_run and not os.environ.get(CODE_ENV):
        try:
            ray_engine.probe(_ray_address(args))
        except ray_engine.RayUnavailable as e:
            raise _Refused(str(e)) from None
    return ray_engine


def _pin_and_resolve(args, experiment: str, name: str, work: Path, results: Path, runs) -> str:
    """The sweep's code commit, then each run's config resolved. Before the plan is resolved:
    settle_pin re-execs this command from the pinned code (its presets) where this process runs
    other code, and then does not return. ConfigError / SweepError."""
    from .pin import settle_pin
    from .runner import log
    sources = _reuse_sources(args.reuse, results)
    code_commit = settle_pin(name, work, results, repin=args.repin, allow_dirty=args.allow_dirty,
                             dry_run=args.dry_run, log=log, pin_to=args.pin,
                             on_pin=lambda pin: (_reuse(args, experiment, name, work, results, runs, sources, pin),
                                                 _inits(args, work, results, runs, pin)))
    for spec in runs:
        spec.resolve()
    return code_commit


def _reuse_sources(dirs: list[str], results: Path) -> list[Path]:
    """--reuse's folders, checked; SweepError for one that is not a sweep's results folder."""
    from .sweep import DEFINITION, SweepError
    sources = []
    for d in dirs:
        path = Path(d)
        if not path.is_dir():
            raise SweepError(f"--reuse {short(d)}: no such directory")
        if not (path / DEFINITION).is_file():
            raise SweepError(f"--reuse {short(d)}: not a sweep's results folder (no {DEFINITION})")
        if path.resolve() != results.resolve():
            sources.append(path)
    return sources


def _reuse(args, experiment: str, name: str, work: Path, results: Path, runs, sources: list[Path],
           code_commit: str) -> None:
    """Copy the runs of ``sources`` that are runs of this plan into ``results`` (reuse.py), committed
    with --commit; a dry run only says which. SweepError while a driver runs this sweep."""
    from .reuse import copy_reused, describe, find_reusable
    from .runner import log, try_lock
    from .sweep import DEFINITION, SweepError, git_commit, load_yaml, short_commit
    if not sources:
        return
    found = find_reusable(runs, results, sources, code_commit, args.in_process)
    if not found:
        other = [f"{s.name} ran {short_commit(c)}; --pin {short_commit(c)} to reuse its runs" for s in sources
                 if (c := load_yaml(s / DEFINITION).get("code_commit")) and c != code_commit]
        log(f"--reuse: no run of {', '.join(s.name for s in sources)} is the same run as one planned here"
            + (f" ({'; '.join(other)})" if other else ""))
        return
    if args.dry_run:
        for r in found:
            log(f"would reuse {describe(r)}")
        return
    lock = try_lock(work / "locks" / "sweep.lock")
    if lock is None:
        raise SweepError(f"sweep {work} is being run by another process; --reuse copies results only while "
                         "none runs: stop it (Ctrl-C), then run this again")
    try:
        specs = {spec.name: spec for spec in runs}
        for r in found:
            written = copy_reused(r, specs[r.name], results, name, experiment)
            log(f"reuse {describe(r)}")
            if args.commit:
                why = git_commit(written, f"results: {name}/{r.name} reused from {r.source.parent.name}/"
                                          f"{r.source.name} (the same run)")
                if why:
                    log(f"{r.name}: not committed: {why}")
    finally:
        os.close(lock)


def _inits(args, work: Path, results: Path, runs, code_commit: str) -> None:
    """Before the sweep runs (inits.py): write and commit the init.pt of inits that landed without one,
    give finished inits whose checkpoint is gone it back from their init.pt, and where the pinned code
    writes no init.pt itself, start the watcher that does beside its driver. Nothing while another
    driver runs the sweep (it refuses to start then)."""
    import subprocess

    from .inits import restore_inits, save_inits, watcher_command
    from .pin import code_dir
    from .runner import _die_with_parent, log, try_lock
    from .sweep import DIRTY, INIT_FILE, short_commit
    names = list(dict.fromkeys(spec.init_from for spec in runs if spec.init_from))
    if not names:
        return
    if args.dry_run:
        restore_inits(names, work, results, code_commit, dry_run=True, log=log)
        return
    lock = try_lock(work / "locks" / "sweep.lock")
    if lock is None:
        return
    try:
        save_inits(names, work, results, code_commit, args.commit, log)
        restore_inits(names, work, results, code_commit, log=log)
    finally:
        os.close(lock)
    tree = code_dir(work, code_commit)
    if not code_commit.endswith(DIRTY) and tree.is_dir() and \
            not (tree / "src" / "gargaml_learner" / "gargaml_learner" / "experiment" / "inits.py").is_file():
        # dies with the pinned driver this process is about to become (same pid: exec)
        subprocess.Popen(watcher_command(names, work, results, code_commit, args.commit), stdin=subprocess.DEVNULL,
                         preexec_fn=_die_with_parent)
        log(f"{short_commit(code_commit)} writes no {INIT_FILE} itself: a watcher writes and commits those of "
            f"{len(names)} init run(s) as they land")


def _sweep_options(args) -> dict:
    """How this invocation runs the sweep, for its manifest."""
    from .sweep import utc_now
    options = {"command": shlex.join(["gargaml", *sys.argv[1:]]) if sys.argv[1:2] == ["experiment"] else None,
               "in_process": bool(args.in_process), "bags": bool(args.bags),
               "jobs": args.jobs or (os.cpu_count() if args.ray is None else None),
               "updated": utc_now()}
    if args.ray is not None:
        options["engine"] = f"ray {args.ray}"
    return options


def _dry_run(sweep) -> int:
    """Print the plan and what is finished; nothing written."""
    from .sweep import SweepError
    try:
        sweep.open(write=False)
    except SweepError as e:
        return _error(str(e))
    print_plan(sweep)
    return 0


def _ray_sweep(args, sweep, name: str, work: Path, ray_engine) -> int:
    """The sweep as Ray tasks: the pinned code's driver connects (a local cluster starts here)."""
    try:
        ray_engine.connect(_ray_address(args), ray_engine.runtime_env())
    except ray_engine.RayUnavailable as e:
        return _error(str(e))
    try:
        return _locked_sweep(args, sweep, name, work, ray_engine)
    finally:
        ray_engine.disconnect()


def _locked_sweep(args, sweep, name: str, work: Path, ray_engine) -> int:
    from .runner import Runner, RunnerOptions, log, try_lock
    from .sweep import SweepError
    lock = try_lock(work / "locks" / "sweep.lock")
    if lock is None:
        holder = (work / "locks" / "sweep.lock").read_text().strip()
        return _error(f"sweep {work} is being run by another process (pid {holder}); "
                      "wait for it or stop it (Ctrl-C), then run this again")
    try:
        try:
            sweep.open()
        except SweepError as e:
            return _error(str(e))
        opts = RunnerOptions(jobs=args.jobs or 0, in_process=args.in_process, bags=args.bags, commit=args.commit,
                             tensorboard=not args.no_tensorboard, sim_timeout=args.sim_timeout)
        runner = (Runner(sweep, opts) if ray_engine is None
                  else ray_engine.RayRunner(sweep, opts, retries=args.ray_retries))
        rc = runner.run()
        if rc == 130:
            return rc
        if not args.no_report:
            rc = max(rc, _report(sweep.results_dir, args.reps, commit=args.commit, sweep_name=name))
        if args.videos:
            _videos(sweep, sweep.results_dir / "videos", commit=args.commit)
        log(f"results: {sweep.results_dir}")
        return rc
    finally:
        os.close(lock)


def print_plan(sweep) -> None:
    from .sweep import completed_epochs, short_commit
    print(f"sweep {sweep.name} ({sweep.experiment}): code {short_commit(sweep.code_commit)}, "
          f"work dir {sweep.work_dir}, results {sweep.results_dir}")
    notes = []
    for name, spec in sweep.runs.items():
        stale = sweep.stale_notes(name)
        notes += stale
        if sweep.is_finished(name):
            what = "finished"
        elif sweep.has_checkpoint(name):
            what = f"resume at epoch {completed_epochs(sweep.run_dir(name) / 'metrics.csv')}"
        else:
            what = ("stale, new" if stale else "new") + (f" (after {spec.init_from})" if spec.init_from else "")
        print(f"  {name:<40} {spec.planned_epochs:>4} epochs  {what:<28} gargaml train {' '.join(spec.train_args())}"
              + (f" --init <{spec.init_from}>" if spec.init_from else ""))
    for note in notes:
        print(note)


def _report(results_dir: Path, reps: int, commit: bool = False, sweep_name: str = "") -> int:
    from .report import make_report
    from .runner import log
    from .sweep import git_commit
    try:
        res, out, written = make_report(results_dir, reps=reps)
    except Exception as e:  # noqa: BLE001 - the runs are safe; say what failed
        log(f"error: statistics / figures of {results_dir} failed: {e!r}")
        return 1
    log(f"report: {len(res.finished)}/{len(res.specs)} runs finished; wrote "
        + ", ".join(p.name for p in written))
    for r in out["stats"]:
        log(f"  {r['figure']:<14} {r['panel']:<18} {r['method']:<8} n={r['n_runs']} final IQM "
            f"{100 * r['final_iqm']:.1f}% [{100 * r['final_ci_low']:.1f}, {100 * r['final_ci_high']:.1f}]  "
            f"AUC IQM {100 * r['auc_iqm']:.1f}% [{100 * r['auc_ci_low']:.1f}, {100 * r['auc_ci_high']:.1f}]")
    if commit:
        why = git_commit([*written, results_dir / "sweep.yaml"], f"results: {sweep_name} statistics and figures")
        if why:
            log(f"warning: could not commit the report: {why}")
    return 0


def _videos(sweep, out_dir: Path, commit: bool = False) -> None:
    from .runner import log
    from .sweep import git_commit
    from .video import VideoOff, sweep_videos
    try:
        made = sweep_videos(sweep, out_dir)
    except VideoOff as e:
        log(str(e))
        return
    for v in made:
        log(f"video {v['path']}: {v['task']} from {v['run']}, success {v['success']}, {v['frames']} frames, "
            f"{v['bytes'] // 1024} KiB, rendering {v['render_fps']} fps ({v['backend']})")
    if commit and made:
        why = git_commit([Path(v["path"]) for v in made], f"results: {sweep.name} videos")
        if why:
            log(f"warning: could not commit the videos: {why}")


def _results_dir_of(path: Path) -> Path:
    from .sweep import DEFINITION, MANIFEST, load_yaml
    if (path / DEFINITION).is_file():
        return path
    manifest = load_yaml(path / MANIFEST)
    if manifest.get("results_dir"):
        return Path(manifest["results_dir"])
    return path


def cmd_plot(args) -> int:
    from .runner import log
    if args.reps < 1:
        return _error(f"--reps must be >= 1 (bootstrap resamples), got {args.reps}")
    results = _results_dir_of(Path(args.dir))
    from .report import make_report
    try:
        res, out, written = make_report(results, reps=args.reps, plots=not args.no_plots)
    except FileNotFoundError as e:
        return _error(str(e))
    log(f"{results}: {len(res.finished)}/{len(res.specs)} runs finished; wrote {', '.join(p.name for p in written)}")
    return 0


def cmd_status(args) -> int:
    from ..core.config import ConfigError
    from .pin import from_pinned_code
    from .spec import RunSpec
    from .sweep import DEFINITION, MANIFEST, Sweep, SweepError, short_commit
    path = Path(args.dir)
    located = _status_source(path)
    if located is None:
        return _error(f"{path}: neither a sweep directory ({MANIFEST}) nor a results folder ({DEFINITION})")
    manifest, work, results = located
    pin = manifest.get("code_commit")
    try:   # stale or not: the plan is resolved with the pinned presets where they are here
        pinned = from_pinned_code(work or Path("experiments") / manifest.get("name", ""), pin)
    except SweepError as e:
        return _error(str(e))
    specs = [RunSpec.from_dict(d) for d in manifest.get("runs", [])]
    sweep = Sweep(manifest.get("name", path.name), manifest.get("experiment", "?"), work or path, results, specs, {},
                  code_commit=pin)
    sweep.state = manifest.get("state") or {}
    sweep.compare_config = pinned
    counts: dict[str, int] = {}
    print(f"sweep {sweep.name} ({sweep.experiment}): {len(specs)} runs, code {short_commit(pin)}"
          + ("" if pinned else " (its worktree is not here: configs not compared, only the code)"))
    for spec in specs:
        try:
            status = _run_status(sweep, spec.name)
        except ConfigError as e:
            return _error(f"{spec.name}: {e}")
        counts[status] = counts.get(status, 0) + 1
        print(_status_line(sweep, spec, status, work, results))
    print("  " + ", ".join(f"{v} {k}" for k, v in counts.items()))
    return 0


def _status_source(path: Path) -> tuple[dict, Path | None, Path] | None:
    """(manifest or definition, sweep directory or None, results folder) of `path`: a sweep
    directory or a results folder; None where it is neither."""
    from .sweep import DEFINITION, MANIFEST, load_yaml
    manifest = load_yaml(path / MANIFEST)
    if manifest:
        return manifest, path, Path(manifest.get("results_dir") or path)
    if (path / DEFINITION).is_file():
        return load_yaml(path / DEFINITION), None, path
    return None


def _run_status(sweep, name: str) -> str:
    """finished, stale, interrupted, or the status the manifest records (pending where none);
    ConfigError where the run's config cannot be compared."""
    finished, stale = sweep.is_finished(name), sweep.is_stale(name)
    if finished:
        status = "finished"
    elif stale:
        status = "stale"
    else:
        status = sweep.state.get(name, {}).get("status", "pending")
    if status == "running" and not _still_running(sweep, name):
        status = "interrupted"  # its runner was killed: the manifest could not say so
    return status


def _status_line(sweep, spec, status: str, work: Path | None, results: Path) -> str:
    """One run's line of `status`: epochs done (in its run directory or its copied results), attempts."""
    from .sweep import completed_epochs
    st = sweep.state.get(spec.name, {})
    metrics = (work / "runs" / spec.name if work else results / spec.name) / "metrics.csv"
    done = max(completed_epochs(metrics), completed_epochs(results / spec.name / "metrics.csv"))
    walls = [a.get("wall_s") or 0 for a in st.get("attempts", [])]
    return (f"  {spec.name:<40} {status:<12} {done:>4}/{spec.planned_epochs} epochs  "
            f"{len(walls)} attempt(s) {sum(walls):.0f} s" + (f"  {st['error']}" if st.get("error") else ""))


def _still_running(sweep, name: str) -> bool:
    """Whether a run the manifest calls running has a live process: its lock file is locked
    (the runner and its train process hold it; the kernel drops it when they die). Probed
    with a non-blocking flock, released at once; nothing is written."""
    import fcntl
    try:
        fd = os.open(sweep.lock_path(name), os.O_RDONLY)
    except OSError:
        return False  # no lock file: never started here
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    except OSError:
        return True  # no flock on this filesystem: keep what the manifest says
    finally:
        os.close(fd)
    return False


def cmd_video(args) -> int:
    from .runner import log
    from .video import VideoOff, render_episodes
    src = Path(args.source)
    try:
        if (src / "manifest.yaml").is_file():
            from .spec import RunSpec
            from .sweep import Sweep, load_yaml
            from .video import sweep_videos
            from .pin import from_pinned_code
            m = load_yaml(src / "manifest.yaml")
            from_pinned_code(src, m.get("code_commit"))  # the code that wrote the checkpoints
            sweep = Sweep(m["name"], m["experiment"], src, Path(m["results_dir"]),
                          [RunSpec.from_dict(d) for d in m["runs"]], {}, code_commit=m.get("code_commit"))
            sweep.state = m.get("state") or {}   # the code each run directory ran
            made = sweep_videos(sweep, Path(args.out) if args.out else sweep.results_dir / "videos",
                                episodes=args.episodes, seed=args.seed)
        else:
            ckpt = src / "checkpoints" / "last.pt" if src.is_dir() else src
            if not ckpt.is_file():
                return _error(f"{src}: no checkpoint there")
            out = Path(args.out) if args.out else ckpt.parent.parent / f"video-{args.task or 'eval'}.gif"
            made = [render_episodes(ckpt, out, task=args.task, episodes=args.episodes, seed=args.seed,
                                    goal_split=args.goal_split, width=args.width, height=args.height)]
    except VideoOff as e:
        print(f"error: {e}", file=sys.stderr)
        return 3
    except Exception as e:  # noqa: BLE001 - e.g. a corrupt checkpoint
        from ..core import CheckpointError
        from .sweep import SweepError
        if isinstance(e, (CheckpointError, FileNotFoundError, SweepError)):
            return _error(str(e))
        raise
    for v in made:
        log(f"video {v['path']}: {v['task']}, {v['episodes']} episodes, success {v['success']}, "
            f"{v['frames']} frames, {v['bytes'] // 1024} KiB, rendering {v['render_fps']} fps ({v['backend']})")
    return 0


def cmd_tensorboard(args) -> int:
    from .runner import log
    from ..tensorboard import write_run
    rc = 0
    for d in args.run_dirs:
        if not (Path(d) / "metrics.csv").is_file():
            print(f"error: {d}: no metrics.csv", file=sys.stderr)
            rc = 2
            continue
        n = write_run(d, rewrite=args.rewrite)
        log(f"{d}: {n} epoch(s) written")
    return rc


def _epochs_spec(text: str) -> tuple[str | None, int]:
    """'30' -> (None, 30); 'mtl=30' -> ('mtl', 30)."""
    algo, _, n = text.rpartition("=")
    if algo and algo not in ("gargaml", "mtl"):
        raise argparse.ArgumentTypeError(f"{text!r}: the algorithm must be gargaml or mtl")
    try:
        epochs = int(n)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected N or ALGO=N with an integer N") from None
    if epochs < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: epochs must be >= 1")
    return (algo or None, epochs)


def _pretrain_epochs(specs) -> int | dict[str, int] | None:
    """None, one count for both algorithms, or {algo: epochs}."""
    if not specs:
        return None
    if len(specs) == 1 and specs[0][0] is None:
        return specs[0][1]
    if any(algo is None for algo, _ in specs):
        raise SystemExit("error: --pretrain-epochs: give either one N or ALGO=N for each algorithm")
    return {algo: n for algo, n in specs}


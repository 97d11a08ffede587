"""Everything `gargaml train` decides, settled once, before anything is started or written.

`resolve_plan(args)` turns the command line into an immutable :class:`TrainPlan`:
the validated config, the run and bag directories, the simulator namespaces, the
checkpoint a resumed or fine-tuned run starts from (read and restored into a
scratch trainer, so a damaged one is refused here), and the offline episodes of
`--from-bag`. Every user error is a :class:`TrainError` raised from here, so a
refused command leaves no simulator, log, bag or run directory behind.

`resolve_plan(args, locks)` also takes the run's directory locks (ros/run_lock.py)
onto `locks`, the ExitStack the caller holds until the process ends: one process
per run directory and per bag directory. A resumed run locks its run directory
before reading anything in it (what it reads cannot change under it); a new run
locks both directories after every check passed (creating them only then) and
checks again that they are still empty.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
import secrets
import sys
from contextlib import ExitStack
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from fetch_sim_node.interface import (LEARNER_NAMESPACE, SIM_NAMESPACE, check_namespace, check_ros_domain,
                                      normalize_namespace)

from .run_lock import DirectoryInUse, lock_holder, locked_directory

RUN_FILE = "run.yaml"  # run_id, bag directory, simulator namespaces of a run (for --resume)

# command-line flag -> config key (--task and --tasks: task_flag_values, by the algorithm)
FLAG_KEYS = (("algo", "algorithm"), ("train_split", "train_goal_split"), ("eval_task", "eval_task"),
             ("eval_split", "eval_goal_split"), ("epochs", "epochs"), ("seed", "seed"), ("num_envs", "num_envs"),
             ("init", "init_checkpoint"))
# config keys the task flags set, for naming the flag in a ConfigError
TASK_FLAG_KEYS = (("task", "task"), ("tasks", "train_tasks"))
# flags a resumed run may not change (it continues the saved config exactly)
RESUME_FIXED_FLAGS = ("algo", "task", "tasks", "train_split", "eval_task", "eval_split", "seed", "num_envs",
                      "init", "run_dir", "from_bag", "offline_updates", "eval_sim")


class TrainError(Exception):
    """A user error: printed as `error: ...`, exit code 2, nothing written."""


@dataclass(frozen=True)
class TrainPlan:
    """A `gargaml train` run, fully resolved (read-only: derive changes with `dataclasses.replace`)."""

    cfg: Any                        # the validated core.Config
    run_dir: Path
    run_id: str
    bag_dir: Path | None            # None: no recording
    namespaces: tuple[str, ...]     # simulator nodes (started or attached)
    attach: bool                    # the simulators run already (--attach, or a resumed attached run)
    use_ros: bool                   # False: in-process simulator, or offline without --eval-sim
    sim_timeout: float
    tensorboard: bool               # per-epoch TensorBoard scalars in run_dir
    resume_epoch: int | None = None  # the checkpoint's epoch when resuming (None: a new run)
    from_bag: tuple[str, ...] = ()  # offline run: the bags it trains from
    offline_updates: int | None = None
    offline_episodes: Any = None    # the complete training episodes read from `from_bag`
    learner_namespace: str = LEARNER_NAMESPACE  # the live episode/status topics (--namespace)

    @property
    def resuming(self) -> bool:
        return self.resume_epoch is not None

    @property
    def offline(self) -> bool:
        return bool(self.from_bag)

    def with_num_envs(self, num_envs: int) -> "TrainPlan":
        """The plan with the environment count the connected simulators actually host."""
        return dataclasses.replace(self, cfg=dataclasses.replace(self.cfg, num_envs=num_envs).validate())

    def run_record(self) -> dict:
        """run.yaml: what --resume needs beyond config.yaml (absolute paths: resume from any directory)."""
        return {"run_id": self.run_id, "bag_dir": str(self.bag_dir.resolve()) if self.bag_dir else None,
                "namespaces": list(self.namespaces), "num_sims": len(self.namespaces), "attached": self.attach,
                "from_bag": [str(Path(b).resolve()) for b in self.from_bag] or None, "ros": self.use_ros,
                "offline_updates": self.offline_updates}


def resolve_plan(args: argparse.Namespace, locks: ExitStack | None = None) -> TrainPlan:
    """The whole run, checked; raises TrainError (and has written nothing) on any user error.

    With `locks`, the run and bag directories are locked on it (made if missing, once every
    check passed); another process holding either is a TrainError naming its pid."""
    _check_sim_flags(args)
    if args.resume:
        plan = _resumed_plan(args, locks)
    else:
        plan = _new_plan(args)
    plan = dataclasses.replace(plan, learner_namespace=getattr(args, "namespace", None) or LEARNER_NAMESPACE)
    if plan.offline:
        plan = dataclasses.replace(plan, offline_episodes=read_offline_episodes(plan.from_bag, plan.cfg))
    _check_writable(plan.run_dir, "run directory")
    if plan.bag_dir is not None:
        _check_writable(plan.bag_dir, "bag directory")
    _check_free_space(plan)
    if plan.use_ros or plan.bag_dir is not None:  # DDS: the simulators, or the learner node of the bag
        try:
            check_ros_domain()
        except ValueError as e:
            raise TrainError(str(e)) from None
    if locks is not None:
        _lock_directories(locks, plan)
    return plan


# ---------------------------------------------------------------------------- a new run
def _new_plan(args: argparse.Namespace) -> TrainPlan:
    cfg = build_config(args)
    run_id = Path(args.run_dir).name if args.run_dir else default_run_name(cfg)
    run_dir = Path(args.run_dir) if args.run_dir else Path("runs") / run_id
    offline = bool(args.from_bag)
    bag_dir = None if (args.no_bag or offline) else Path(args.bag_dir or Path("bags") / run_id)
    _check_separate(run_dir, bag_dir)
    _check_fresh(run_dir, "run directory")
    if bag_dir is not None:
        _check_fresh(bag_dir, "bag directory")
    if cfg.init_checkpoint:
        _dry_run_restore(cfg, None, f"--init {cfg.init_checkpoint}")
    use_ros = not args.in_process and (not offline or args.eval_sim)
    namespaces = sim_namespaces(args.attach, args.sim_namespace, args.num_sims or 1)
    return TrainPlan(cfg, run_dir, run_id, bag_dir, tuple(namespaces), bool(args.attach), use_ros,
                     args.sim_timeout, not args.no_tensorboard, None, tuple(args.from_bag or ()),
                     args.offline_updates)


def build_config(args: argparse.Namespace):
    """The run's Config from preset + flags + --set overrides, validated."""
    from ..core.config import ConfigError, load_config

    from ..core.config import resolved_algorithm
    try:
        algorithm = resolved_algorithm(args.preset, args.overrides, args.algo)
    except ConfigError as e:
        raise TrainError(str(e)) from None
    kwargs = task_flag_values(algorithm, args.task, args.tasks)
    # after the task flags: --eval-task names another evaluation task than --task's
    kwargs.update({key: getattr(args, flag) for flag, key in FLAG_KEYS if getattr(args, flag) is not None})
    if args.no_progress:
        kwargs["progress"] = False
    if args.from_bag and not args.eval_sim:
        kwargs["eval_episodes"] = 0  # nothing to evaluate on
    try:
        cfg = load_config(args.preset, args.overrides, **kwargs)
    except ConfigError as e:
        message = str(e)
        for flag, key in FLAG_KEYS + TASK_FLAG_KEYS:  # name the flag the user typed, not only the config key
            if getattr(args, flag) is not None and key in kwargs and message.startswith(f"{key} "):
                message = f"--{flag.replace('_', '-')}: {message}"
        raise TrainError(message) from None
    check_against_simulator(cfg)
    cores = os.cpu_count() or 1
    if cfg.torch_threads > cores:  # a new run only: a resumed one keeps the threads it was started with
        raise TrainError(f"torch_threads {cfg.torch_threads} > this machine's {cores} CPU cores (more threads "
                         "than cores only slow the updates down)")
    if cfg.init_checkpoint and not Path(cfg.init_checkpoint).is_file():
        raise TrainError(f"--init {cfg.init_checkpoint}: no such file")
    return cfg


def task_flag_values(algorithm: str, task: str | None, tasks: list[str] | None) -> dict:
    """The config values of `--task` / `--tasks` for `algorithm`.

    `--task X` trains and evaluates on X alone, whatever the algorithm: sac_her's `task`, or
    single-task mtl / gargaml (train_tasks [X], eval_task X: how experiment 1 runs them).
    `--tasks A B ...` are the training tasks of mtl / gargaml; sac_her trains on one task, so
    it is refused there (it used to be ignored), as is giving both flags."""
    from ..core.config import ALGORITHMS, MULTITASK_ALGORITHMS
    if task is not None and tasks is not None:
        raise TrainError(f"--task and --tasks contradict each other (--task {task}: train and evaluate on "
                         f"{task} alone; --tasks: the training tasks); drop one (--eval-task names the evaluation "
                         "task)")
    if algorithm not in ALGORITHMS:  # refused by the config, with the valid algorithms
        return {}
    if algorithm in MULTITASK_ALGORITHMS:
        if task is not None:
            return {"train_tasks": [task], "eval_task": task}
        return {} if tasks is None else {"train_tasks": list(tasks)}
    if tasks is not None:
        hint = f"--task {tasks[0]}" if len(tasks) == 1 else f"--task TASK, or --algo {' / '.join(MULTITASK_ALGORITHMS)}"
        raise TrainError(f"--tasks is for {' / '.join(MULTITASK_ALGORITHMS)} (training tasks); {algorithm} trains "
                         f"on one task: use {hint}")
    return {} if task is None else {"task": task}


def check_against_simulator(cfg, where: str = "") -> None:
    """What only the simulator knows: task names and the episode length it supports."""
    from fetch_sim_node.sim import MAX_EPISODE_STEPS, UnknownTaskError, check_task
    for task in dict.fromkeys([*cfg.tasks, cfg.evaluation_task, *(cfg.eval_tasks or ())]):
        try:
            check_task(task)
        except UnknownTaskError as e:
            raise TrainError(f"{where}{e}") from None
    if cfg.max_episode_steps > MAX_EPISODE_STEPS:
        raise TrainError(f"{where}max_episode_steps {cfg.max_episode_steps} > the simulator's {MAX_EPISODE_STEPS}")


def default_run_name(cfg) -> str:
    tasks = cfg.task if cfg.algorithm == "sac_her" else "+".join(t.removeprefix("Fetch") for t in cfg.tasks)
    stamp = datetime.now(timezone.utc).strftime("%Y%m%d-%H%M%S")
    return f"{cfg.algorithm}-{tasks}-s{cfg.seed}-{stamp}"


# ---------------------------------------------------------------------------- a resumed run
def resume_plan(args: argparse.Namespace, plan: TrainPlan) -> TrainPlan:
    """The plan that continues `plan`'s run from its last checkpoint, as `--resume` would
    (the same simulator namespaces, attached or started; the same epoch count)."""
    cleared = {k: None for k in RESUME_FIXED_FLAGS}
    again = argparse.Namespace(**{**vars(args), **cleared, "overrides": [], "resume": str(plan.run_dir),
                                  "epochs": plan.cfg.epochs, "attach": list(plan.namespaces) if plan.attach else None,
                                  "sim_namespace": None, "num_sims": None})
    return resolve_plan(again)


def _resumed_plan(args: argparse.Namespace, locks: ExitStack | None) -> TrainPlan:
    run_dir = Path(args.resume)
    if locks is not None and run_dir.is_dir():  # first: a run still training changes what is read below
        _lock(locks, run_dir, "run directory")
    given = [f"--{k.replace('_', '-')}" for k in RESUME_FIXED_FLAGS if getattr(args, k)]
    if given or args.overrides:
        raise TrainError(f"--resume continues the saved config exactly; drop "
                         f"{', '.join(given + ['--set'] * bool(args.overrides))} (only --epochs may extend the run)")
    cfg = _saved_config(run_dir, args)
    info = _read_run_file(run_dir)
    bag_dir = _saved_path(info.get("bag_dir"), run_dir)
    from_bag = tuple(str(_saved_path(b, run_dir)) for b in (info.get("from_bag") or ()))
    if not (run_dir / "checkpoints" / "last.pt").is_file():
        raise TrainError(f"--resume {run_dir}: no checkpoint yet (the run died in its first epoch); "
                         "start it again in a new directory")
    resume_epoch = _dry_run_restore(cfg, run_dir, f"--resume {run_dir}")
    if bag_dir is not None and resume_epoch > 0 and not bag_dir.is_dir():
        raise TrainError(f"--resume {run_dir}: the run's bag {bag_dir} is missing (moved?); "
                         f"fix bag_dir in {run_dir / RUN_FILE}")
    if bag_dir is not None:
        _check_bag_resumable(run_dir, bag_dir, resume_epoch)
    if not args.attach and not args.sim_namespace and info.get("namespaces"):
        # the run's own simulator namespaces (re-attached if it was attached)
        namespaces, attach = list(info["namespaces"]), bool(info.get("attached"))
    else:
        namespaces = sim_namespaces(args.attach, args.sim_namespace, int(info.get("num_sims") or args.num_sims or 1))
        attach = bool(args.attach)
    # an offline run evaluates on a simulator if it did so before (--eval-sim, saved as `ros`)
    use_ros = not args.in_process and (not from_bag or bool(info.get("ros")))
    return TrainPlan(cfg, run_dir, str(info.get("run_id", run_dir.name)), bag_dir, tuple(namespaces), attach,
                     use_ros, args.sim_timeout, not args.no_tensorboard, resume_epoch, from_bag,
                     info.get("offline_updates"))


def _saved_config(run_dir: Path, args: argparse.Namespace):
    from ..core.config import ConfigError, load_run_config
    if not (run_dir / "config.yaml").is_file():
        raise TrainError(f"--resume {run_dir}: no config.yaml there (not a run directory)")
    try:
        cfg = load_run_config(run_dir)
    except ConfigError as e:
        raise TrainError(f"--resume {run_dir}: {e}") from None
    check_against_simulator(cfg, f"--resume {run_dir}: config.yaml: ")
    changes = {}
    if args.epochs is not None:
        if args.epochs < cfg.epochs:
            raise TrainError(f"--epochs {args.epochs} < the run's {cfg.epochs}")
        changes["epochs"] = args.epochs
    if args.no_progress:
        changes["progress"] = False
    return dataclasses.replace(cfg, **changes).validate()


def _read_run_file(run_dir: Path) -> dict:
    from ..core.config import ConfigError, read_yaml_mapping
    path = run_dir / RUN_FILE
    if not path.is_file():
        return {}
    try:
        info = read_yaml_mapping(path, RUN_FILE)
    except ConfigError as e:
        raise TrainError(f"--resume {run_dir}: {e}") from None
    if info is None:
        raise TrainError(f"--resume {run_dir}: {RUN_FILE} is empty (damaged run directory)")
    kinds = {"run_id": str, "bag_dir": str, "namespaces": list, "num_sims": int, "attached": bool,
             "from_bag": list, "ros": bool, "offline_updates": int}
    for key, kind in kinds.items():
        value = info.get(key)
        if value is not None and not isinstance(value, kind):
            raise TrainError(f"--resume {run_dir}: {RUN_FILE} is damaged ({key}: expected {kind.__name__}, "
                             f"got {type(value).__name__})")
    if any(not isinstance(x, str) for x in (info.get("namespaces") or []) + (info.get("from_bag") or [])):
        raise TrainError(f"--resume {run_dir}: {RUN_FILE} is damaged (namespaces / from_bag must be strings)")
    return info


def _saved_path(value, run_dir: Path) -> Path | None:
    """A path saved in run.yaml: absolute (current runs); relative ones (older runs) are relative
    to the working directory of the original run, taken to be the parent of runs/<run>."""
    if not value:
        return None
    path = Path(value)
    if path.is_absolute() or path.exists():
        return path
    candidate = run_dir.resolve().parent.parent / path
    return candidate if candidate.exists() else path


# ---------------------------------------------------------------------------- checks
def _dry_run_restore(cfg, run_dir: Path | None, what: str) -> int:
    """Build a scratch trainer (no simulator, nothing written) and restore the checkpoint into it.

    A checkpoint with the right format tag but missing or wrong entries fails here, not after a
    simulator started and the bag got a new split. Returns the checkpoint's epoch (0 for --init).
    """
    from ..core import CheckpointError, Trainer
    from .offline_env import OfflineEnv

    try:
        env = OfflineEnv(cfg.tasks[0], cfg.max_episode_steps, cfg.reward_type)
        if run_dir is None:
            Trainer(cfg, env, progress=False)
            return 0
        trainer = Trainer.resume(run_dir, env, progress=False, write_metrics=False)
        return int(trainer.epoch)
    except CheckpointError as e:
        raise TrainError(f"{what}: {' '.join(str(e).split())[:400]}") from None
    except (KeyError, TypeError, ValueError, IndexError, AttributeError, RuntimeError, ArithmeticError) as e:
        detail = " ".join(str(e).split())[:300]
        raise TrainError(f"{what}: the checkpoint is damaged or belongs to another kind of run "
                         f"({type(e).__name__}: {detail})") from None


def _check_bag_resumable(run_dir: Path, bag_dir: Path, epoch: int) -> None:
    """The bag must hold the checkpoint's `epoch` complete splits (one per epoch); refused here,
    before a simulator starts, rather than when the recorder opens the bag."""
    from ..bag.errors import BagError
    from ..bag.writer import BagWriter
    try:
        BagWriter.check_resumable(bag_dir, epoch)
    except BagError as e:
        raise TrainError(f"--resume {run_dir}: the checkpoint is at epoch {epoch} but its bag does not match: "
                         f"{e}") from None


def _check_separate(run_dir: Path, bag_dir: Path | None) -> None:
    """The bag directory holds only the bag: not the run directory, nor one that contains it."""
    if bag_dir is None:
        return
    run, bag = run_dir.resolve(), bag_dir.resolve()
    if run == bag or bag in run.parents:
        raise TrainError(f"--bag-dir {bag_dir} and --run-dir {run_dir}: the bag needs a directory of its own "
                         "(not the run directory, nor one containing it)")


# flags that make no sense together: (flag, flag it contradicts, why)
CONFLICTING_FLAGS = (
    ("attach", "in_process", "--in-process steps the simulator in this process, --attach uses running nodes"),
    ("attach", "num_sims", "--num-sims counts the simulators to start; --attach starts none"),
    ("attach", "sim_namespace", "--sim-namespace names the simulator to start; --attach starts none"),
    ("in_process", "num_sims", "--in-process starts no simulator process"),
    ("in_process", "sim_namespace", "--in-process starts no simulator node"),
)


def _check_sim_flags(args: argparse.Namespace) -> None:
    for flag, other, why in CONFLICTING_FLAGS:
        if _given(args, flag) and _given(args, other):
            raise TrainError(f"--{flag.replace('_', '-')} and --{other.replace('_', '-')} contradict each other "
                             f"({why}); drop one")
    if args.attach and args.from_bag and not args.eval_sim:
        raise TrainError("--attach with --from-bag uses no simulator (offline training); add --eval-sim to "
                         "evaluate on the attached ones, or drop --attach")
    if args.offline_updates is not None and (args.offline_updates < 1 or not (args.from_bag or args.resume)):
        raise TrainError(f"--offline-updates {args.offline_updates}: give a count >= 1, with --from-bag "
                         "(gradient updates per task per offline epoch)")
    if args.num_sims is not None and args.num_sims < 1:
        raise TrainError(f"--num-sims must be >= 1, got {args.num_sims}")
    if args.sim_timeout is not None and not (math.isfinite(args.sim_timeout) and args.sim_timeout > 0):
        raise TrainError(f"--sim-timeout must be a positive number of seconds, got {args.sim_timeout}")


def _given(args: argparse.Namespace, flag: str) -> bool:
    """Whether the command line sets `flag` (store_true flags are False, others None when not)."""
    value = getattr(args, flag)
    return value is not None and value is not False


def _check_fresh(path: Path, what: str) -> None:
    _check_not_in_use(path, what)
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        raise TrainError(f"{what} {path} exists and is not empty: not writing over earlier results "
                         "(use --resume to continue that run, or another directory)")


def _check_writable(path: Path, what: str) -> None:
    """Refuse a directory that cannot be written (read-only filesystem, permissions) up front,
    without creating anything: the nearest existing ancestor must be a writable directory."""
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise TrainError(f"cannot write to the {what} {path}: {existing} is not a directory")
    if not os.access(existing, os.W_OK | os.X_OK):
        reason = "read-only file system" if _read_only_mount(existing) else "permission denied"
        raise TrainError(f"cannot write to the {what} {path}: {reason} ({existing})")


def _check_free_space(plan: TrainPlan) -> None:
    """Room for two checkpoints and a bag split (ros/train_space.py), before anything starts."""
    from .train_space import needed_bytes, shortfall
    why = shortfall(needed_bytes(plan))
    if why:
        raise TrainError(f"not enough disk space: {why} (two checkpoints and one bag split); "
                         "free some space or choose another --run-dir / --bag-dir")


def _read_only_mount(path: Path) -> bool:
    try:
        return bool(os.statvfs(path).f_flag & os.ST_RDONLY)
    except OSError:
        return False


# ---------------------------------------------------------------------------- locks
def _lock_directories(locks: ExitStack, plan: TrainPlan) -> None:
    """Lock the run's directories (a resumed run's run directory is locked already); a new
    run's are checked again under the lock, since another run may have filled them after
    the first check."""
    if not plan.resuming:
        _lock(locks, plan.run_dir, "run directory")
    if plan.bag_dir is not None and not _same_directory(plan.bag_dir, plan.run_dir):
        _lock(locks, plan.bag_dir, "bag directory")
    if not plan.resuming:
        _check_fresh(plan.run_dir, "run directory")
        if plan.bag_dir is not None:
            _check_fresh(plan.bag_dir, "bag directory")


def run_sim_namespace() -> str:
    """The default namespace of the simulators a run starts, unique to the run
    (/fetch_sim_<pid>_<random>): two runs in one ROS domain never share a simulator."""
    return f"{SIM_NAMESPACE}_{os.getpid()}_{secrets.token_hex(3)}"


def _lock(locks: ExitStack, path: Path, what: str) -> None:
    try:
        locks.enter_context(locked_directory(path))
    except DirectoryInUse as e:
        raise TrainError(_in_use_message(path, what, e)) from None


def _in_use_message(path: Path, what: str, error: DirectoryInUse) -> str:
    return (f"{what} {path} {error} (one process at a time per run and bag directory); "
            "wait for it to end, or stop it")


def _same_directory(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _check_not_in_use(path: Path, what: str) -> None:
    """Refuse a directory another process holds locked, before the slower or less clear checks
    (a new run on the directory of a running one would otherwise read "not empty")."""
    pid = lock_holder(path) if path.is_dir() else None
    if pid is not None and pid != os.getpid():
        raise TrainError(_in_use_message(path, what, DirectoryInUse(path, pid)))


# ---------------------------------------------------------------------------- simulators and offline data
def sim_namespaces(attach: list[str] | None, namespace: str | None, count: int) -> list[str]:
    """The simulator namespaces of a run (--attach NS..., or --sim-namespace NS / NS0..NS{count-1};
    without either, a namespace unique to the run)."""
    if attach:
        names = list(attach)
    else:
        base = normalize_namespace(namespace) if namespace else run_sim_namespace()
        names = [base] if count == 1 else [f"{base}{k}" for k in range(count)]
    try:
        return [check_namespace(ns) for ns in names]
    except ValueError as e:
        raise TrainError(str(e)) from None


def read_offline_episodes(bags, cfg):
    """Complete training episodes of the bags (damaged bags: what could be recovered, with a warning)."""
    from ..bag.errors import BagError
    from ..bag.transitions import read_transitions
    try:
        episodes = read_transitions(list(bags), include_eval=False)
    except (BagError, OSError) as e:
        raise TrainError(f"cannot read --from-bag {' '.join(map(str, bags))}: {e}") from None
    print(f"[train] offline data: {episodes.summary()}")
    for path, report in episodes.bag_reports.items():
        problems = [line.strip() for line in report.splitlines() if line.strip().startswith("- ")]
        print(f"[train] warning: bag {path} is damaged; training on what could be recovered "
              f"(`gargaml bag info {path}`): {' '.join(problems)[:500]}", file=sys.stderr)
    if not len(episodes.items):
        raise TrainError("the bags hold no complete training episode")
    wanted = set(cfg.tasks)
    if not any(ep.task in wanted for ep in episodes.items):
        found = sorted({ep.task for ep in episodes.items})
        raise TrainError(f"the bags hold episodes of {found}, none of the training tasks {sorted(wanted)}")
    return episodes

"""`gargaml train` / `ros2 run gargaml_learner train`: train against simulator nodes over ROS.

By default the simulator node(s) are started as child processes and stopped
on exit (Ctrl-C included); `--attach NS...` uses nodes already running (another
terminal, another host). Tasks are switched through the simulators' set_task
service. Every transition goes to the run's bag (`bags/<run>/`), one MCAP file
per epoch; `--resume RUN_DIR` continues an interrupted run exactly, and
`--from-bag DIR...` trains offline from recorded experience.
"""
from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import time
from contextlib import ExitStack
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import yaml

from fetch_sim_node.interface import ACTION_SIZE, GOAL_SIZE, SIM_NAMESPACE, normalize_namespace

RUN_FILE = "run.yaml"  # run_id, bag directory, simulator namespaces of a run (for --resume)


class TrainError(Exception):
    """A user error: printed as `error: ...`, exit code 2, nothing written."""


def register(subparsers: argparse._SubParsersAction) -> None:
    from ..core.config import ALGORITHMS, available_presets
    from fetch_sim_node.sim import GOAL_SPLITS

    p = subparsers.add_parser(
        "train", help="train sac_her / mtl / gargaml against the simulator over ROS",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_argument_group("what to train")
    g.add_argument("--algo", choices=ALGORITHMS, help="algorithm (default: the preset's)")
    g.add_argument("--preset", default="fast",
                   help=f"hyper-parameter preset, one of {', '.join(available_presets())} or a YAML path "
                        "(default: fast)")
    g.add_argument("--task", help="task of sac_her, or the fine-tuning task")
    g.add_argument("--tasks", nargs="+", metavar="TASK", help="training tasks of mtl / gargaml")
    g.add_argument("--train-split", choices=GOAL_SPLITS, help="goal zone of training episodes")
    g.add_argument("--eval-task", help="held-out evaluation task (default: the (first) training task)")
    g.add_argument("--eval-split", choices=GOAL_SPLITS, help="goal zone of evaluation episodes")
    g.add_argument("--epochs", type=int)
    g.add_argument("--seed", type=int)
    g.add_argument("--num-envs", type=int, help="environment instances stepped in lockstep")
    g.add_argument("--init", metavar="CKPT", help="fine-tune: start from this checkpoint's networks")
    g.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override any config value (repeatable), e.g. --set tau=0.05")
    r = p.add_argument_group("run, resume and bags")
    r.add_argument("--run-dir", help="where config, metrics and checkpoints go (default: runs/<run>)")
    r.add_argument("--resume", metavar="RUN_DIR", help="continue the interrupted run in RUN_DIR exactly")
    r.add_argument("--bag-dir", help="the run's bag directory (default: bags/<run>)")
    r.add_argument("--no-bag", action="store_true", help="do not record the run's experience")
    r.add_argument("--from-bag", nargs="+", metavar="BAG", help="train offline from these bags (no simulator)")
    r.add_argument("--offline-updates", type=int,
                   help="gradient updates per task per epoch with --from-bag (default: cycles * gradient_updates)")
    r.add_argument("--eval-sim", action="store_true",
                   help="with --from-bag: evaluate each epoch on a simulator (started or attached)")
    s = p.add_argument_group("simulators")
    s.add_argument("--attach", nargs="+", metavar="NS",
                   help="use simulator nodes already running under these namespaces")
    s.add_argument("--num-sims", type=int, default=1, help="simulator processes to start (default 1)")
    s.add_argument("--sim-namespace",
                   help="namespace of the started simulator (several: NS0, NS1, ...; default /fetch_sim, "
                        "with --resume the run's own)")
    s.add_argument("--in-process", action="store_true",
                   help="no ROS: step the simulator in this process (comparisons, benchmarks)")
    s.add_argument("--sim-timeout", type=float, default=30.0, help="seconds to wait for simulator replies")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (one line per epoch)")
    p.set_defaults(func=run)


# ---------------------------------------------------------------------------- configuration
# command-line flag -> config key
FLAG_KEYS = (("algo", "algorithm"), ("task", "task"), ("tasks", "train_tasks"), ("train_split", "train_goal_split"),
             ("eval_task", "eval_task"), ("eval_split", "eval_goal_split"), ("epochs", "epochs"), ("seed", "seed"),
             ("num_envs", "num_envs"), ("init", "init_checkpoint"))


def build_config(args: argparse.Namespace):
    """The run's Config from preset + flags + --set overrides (or the saved one with --resume)."""
    from ..core.config import ConfigError, load_config, load_run_config
    from fetch_sim_node.sim import TASKS

    if args.resume:
        given = [f"--{k.replace('_', '-')}" for k in ("algo", "task", "tasks", "train_split", "eval_task",
                                                       "eval_split", "seed", "num_envs", "init", "run_dir",
                                                       "from_bag") if getattr(args, k)]
        if given or args.overrides:
            raise TrainError(f"--resume continues the saved config exactly; drop {', '.join(given + ['--set'] * bool(args.overrides))} "
                             "(only --epochs may extend the run)")
        if not (Path(args.resume) / "config.yaml").is_file():
            raise TrainError(f"--resume {args.resume}: no config.yaml there (not a run directory)")
        cfg = load_run_config(args.resume)
        if args.epochs is not None:
            if args.epochs < cfg.epochs:
                raise TrainError(f"--epochs {args.epochs} < the run's {cfg.epochs}")
            cfg.epochs = args.epochs
        return cfg
    import math
    if args.num_sims is not None and args.num_sims < 1:
        raise TrainError(f"--num-sims must be >= 1, got {args.num_sims}")
    if args.sim_timeout is not None and not (math.isfinite(args.sim_timeout) and args.sim_timeout > 0):
        raise TrainError(f"--sim-timeout must be a positive number of seconds, got {args.sim_timeout}")
    kwargs = {}
    for flag, key in FLAG_KEYS:
        value = getattr(args, flag)
        if value is not None:
            kwargs[key] = value
    try:
        cfg = load_config(args.preset, args.overrides, **kwargs)
    except ConfigError as e:
        message = str(e)
        for flag, key in FLAG_KEYS:  # name the flag the user typed, not only the config key
            if key in kwargs and message.startswith(f"{key} "):
                message = f"--{flag.replace('_', '-')}: {message}"
        raise TrainError(message) from None
    for task in dict.fromkeys([*cfg.tasks, cfg.evaluation_task, *(cfg.eval_tasks or ())]):
        if task not in TASKS:
            raise TrainError(f"unknown task {task!r}; valid tasks: {', '.join(TASKS)}")
    from fetch_sim_node.sim import MAX_EPISODE_STEPS
    if cfg.max_episode_steps > MAX_EPISODE_STEPS:
        raise TrainError(f"max_episode_steps {cfg.max_episode_steps} > the simulator's {MAX_EPISODE_STEPS}")
    if cfg.init_checkpoint and not Path(cfg.init_checkpoint).is_file():
        raise TrainError(f"--init {cfg.init_checkpoint}: no such file")
    if cfg.init_checkpoint:
        # Read it now, before a simulator is started or the run/bag directories are created,
        # so that a corrupt file leaves nothing behind (the Trainer reads it again).
        from ..core import CheckpointError, load_checkpoint
        try:
            load_checkpoint(cfg.init_checkpoint)
        except CheckpointError as e:
            raise TrainError(f"--init: {e}") from None
    if args.no_progress:
        cfg.progress = False
    return cfg


def default_run_name(cfg) -> str:
    tasks = cfg.task if cfg.algorithm == "sac_her" else "+".join(t.removeprefix("Fetch") for t in cfg.tasks)
    stamp = datetime.now(timezone.utc).strftime("%Y%m%d-%H%M%S")
    return f"{cfg.algorithm}-{tasks}-s{cfg.seed}-{stamp}"


def _check_fresh(path: Path, what: str) -> None:
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        raise TrainError(f"{what} {path} exists and is not empty: not writing over earlier results "
                         "(use --resume to continue that run, or another directory)")


# ---------------------------------------------------------------------------- simulators
def sim_namespaces(args, count: int) -> list[str]:
    if args.attach:
        return list(args.attach)
    base = normalize_namespace(args.sim_namespace or SIM_NAMESPACE)
    return [base] if count == 1 else [f"{base}{k}" for k in range(count)]


def start_simulators(stack: ExitStack, namespaces: list[str], cfg, log_dir: Path | None) -> None:
    """Start one simulator process per namespace (envs split evenly); stopped by `stack`."""
    from .sim_client import start_sim_process, stop_process_groups

    if cfg.num_envs % len(namespaces):
        raise TrainError(f"num_envs {cfg.num_envs} does not split evenly over {len(namespaces)} simulators")
    per_sim = cfg.num_envs // len(namespaces)
    procs: list = []
    stack.callback(stop_process_groups, procs)  # all at once, not one timeout after another
    for k, ns in enumerate(namespaces):
        log = open(log_dir / f"sim{k}.log", "ab") if log_dir is not None else None
        if log is not None:
            stack.callback(log.close)
        proc = start_sim_process(ns, task=cfg.tasks[0], num_envs=per_sim, seed=cfg.seed + k * per_sim,
                                 goal_split=cfg.train_goal_split, reward_type=cfg.reward_type,
                                 mode="lockstep", stdout=log, stderr=log)
        procs.append(proc)


class OfflineEnv:
    """Stands in for a simulator in offline runs: knows sizes, refuses to step."""

    goal_size, action_size, num_envs = GOAL_SIZE, ACTION_SIZE, 1

    def __init__(self, task: str, max_episode_steps: int) -> None:
        from fetch_sim_node.sim import MAX_EPISODE_STEPS
        self.max_episode_steps = max(max_episode_steps, MAX_EPISODE_STEPS)
        self.set_task(task)

    def set_task(self, task, goal_split=None, seed=None):
        from fetch_sim_node.sim import SPECS, TASKS
        if task not in TASKS:
            raise TrainError(f"unknown task {task!r}; valid tasks: {', '.join(TASKS)}")
        self.task = task
        self.observation_size = 25 if SPECS[task].has_object else 10

    def reset(self, seed=None):
        raise RuntimeError("offline run: no simulator to step (pass --eval-sim to evaluate on one)")

    step = reset


# ---------------------------------------------------------------------------- the command
@dataclass
class RunPlan:
    """Where a run writes (and, resuming, what it had written), settled before anything starts."""

    run_dir: Path
    run_id: str
    bag_dir: Path | None
    offline: bool
    run_info: dict          # run.yaml of a resumed run ({} for a new one)
    resume_epoch: int | None  # the checkpoint's epoch when resuming


def plan_run(args: argparse.Namespace, cfg) -> RunPlan:
    """Run and bag directories: fresh ones (refusing to write over results) or the resumed run's."""
    if not args.resume:
        run_id = Path(args.run_dir).name if args.run_dir else default_run_name(cfg)
        run_dir = Path(args.run_dir) if args.run_dir else Path("runs") / run_id
        offline = bool(args.from_bag)
        bag_dir = None if (args.no_bag or offline) else Path(args.bag_dir or Path("bags") / run_id)
        _check_fresh(run_dir, "run directory")
        if bag_dir is not None:
            _check_fresh(bag_dir, "bag directory")
        return RunPlan(run_dir, run_id, bag_dir, offline, {}, None)
    run_dir = Path(args.resume)
    run_info = {}
    if (run_dir / RUN_FILE).is_file():
        try:
            run_info = yaml.safe_load((run_dir / RUN_FILE).read_text())
        except yaml.YAMLError as e:
            raise TrainError(f"--resume {run_dir}: {RUN_FILE} is not valid YAML ({e})") from None
        if not isinstance(run_info, dict):
            raise TrainError(f"--resume {run_dir}: {RUN_FILE} is damaged (not a mapping)")
    bag_dir = _saved_path(run_info.get("bag_dir"), run_dir)
    offline = bool(run_info.get("from_bag"))
    if offline:
        args.from_bag = [str(_saved_path(b, run_dir)) for b in run_info["from_bag"]]
    if not (run_dir / "checkpoints" / "last.pt").is_file():
        raise TrainError(f"--resume {run_dir}: no checkpoint yet (the run died in its first epoch); "
                         "start it again in a new directory")
    # Read the checkpoint before anything is started or touched (simulators, sim logs, the
    # bag, whose files after the checkpoint's epoch open_for_resume deletes).
    resume_epoch = _checkpoint_epoch(run_dir)
    if bag_dir is not None and resume_epoch > 0 and not bag_dir.is_dir():
        raise TrainError(f"--resume {run_dir}: the run's bag {bag_dir} is missing (moved?); "
                         f"fix bag_dir in {run_dir / RUN_FILE}")
    return RunPlan(run_dir, run_info.get("run_id", run_dir.name), bag_dir, offline, run_info, resume_epoch)


def read_offline_episodes(bags: list[str], cfg):
    """Complete training episodes of the bags (damaged bags: what could be recovered, with a warning)."""
    from ..bag.errors import BagError
    from ..bag.transitions import read_transitions
    try:
        episodes = read_transitions(bags, include_eval=False)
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


def run(args: argparse.Namespace) -> int:
    from .sim_client import SimulatorError, SimulatorTimeout
    try:
        return _run(args)
    except TrainError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except (SimulatorTimeout, SimulatorError) as e:  # before training started (connect, set_task)
        print(f"error: {e}", file=sys.stderr)
        return 1


def _run(args: argparse.Namespace) -> int:
    from ..core import CheckpointError, ConfigError, Trainer
    from .sim_client import SimulatorError, SimulatorTimeout
    from fetch_sim_node.sim import SimError
    from ..bag.errors import BagError

    cfg = build_config(args)
    plan = plan_run(args, cfg)
    run_dir, run_id, bag_dir, run_info = plan.run_dir, plan.run_id, plan.bag_dir, plan.run_info
    offline = plan.offline
    episodes = read_offline_episodes(args.from_bag, cfg) if offline else None
    if offline and not args.eval_sim:
        cfg.eval_episodes = 0

    use_ros = not args.in_process and (not offline or args.eval_sim)
    if args.resume and not args.attach and not args.sim_namespace and run_info.get("namespaces"):
        # continue with the run's own simulator namespaces (re-attach if it was attached)
        namespaces = [str(ns) for ns in run_info["namespaces"]]
        if run_info.get("attached"):
            args.attach = namespaces
    else:
        namespaces = sim_namespaces(args, run_info.get("num_sims", args.num_sims) if args.resume else args.num_sims)
    with ExitStack() as stack:
        stop = GracefulStop(stack)
        env = OfflineEnv(cfg.tasks[0], cfg.max_episode_steps) if offline and not use_ros else None
        node = None
        if use_ros:
            from .sim_client import RosSimClient
            run_dir.mkdir(parents=True, exist_ok=True)
            if not args.attach:
                start_simulators(stack, namespaces, cfg, run_dir)
            print(f"[train] simulators: {', '.join(namespaces)} "
                  f"({'attached' if args.attach else 'started as child processes'})")
            env = RosSimClient(namespaces, timeout=args.sim_timeout, connect_timeout=max(30.0, args.sim_timeout),
                               interrupt=stop.check)
            stack.callback(env.close)
            if env.num_envs != cfg.num_envs:
                print(f"[train] note: the simulators host {env.num_envs} environments; num_envs={env.num_envs}")
                cfg.num_envs = env.num_envs
        elif env is None:
            from ..core import make_env
            env = make_env(cfg)
        bag = None
        if bag_dir is not None:
            from .learner_node import ExperienceBag
            try:
                bag = ExperienceBag(bag_dir, run_id, custom_data={"algorithm": cfg.algorithm},
                                    resume_epochs=plan.resume_epoch)
            except BagError as e:
                raise TrainError(f"bag {bag_dir}: {e}") from None
            stack.callback(bag.close)
        if not args.in_process or bag is not None:
            from .learner_node import LearnerNode
            node = LearnerNode(run_id, cfg.algorithm, cfg.epochs, bag)
            stack.callback(node.close)
            if bag is not None and use_ros:
                for ns in env.namespaces:
                    bag.tap_simulator(ns)
                env.on_message = node.on_sim_message
        progress = ProgressReporter(cfg, enabled=cfg.progress and not args.no_progress)
        stack.callback(progress.close)
        callbacks = dict(on_transition=_chain(node and node.on_transition, progress.on_transition, stop.check),
                         on_episode_end=_chain(node and node.on_episode_end, progress.on_episode_end, stop.check),
                         on_epoch_end=_chain(node and node.on_epoch_end, progress.on_epoch_end),
                         progress=False)
        try:
            if args.resume:
                trainer = Trainer.resume(run_dir, env, **callbacks)
                trainer.cfg.epochs = cfg.epochs
                print(f"[train] resuming {run_dir} at epoch {trainer.epoch}/{cfg.epochs}")
            else:
                trainer = Trainer(cfg, env, run_dir=run_dir, **callbacks)
                _write_atomic(run_dir / RUN_FILE, yaml.safe_dump(
                    # absolute paths, so that --resume works from any working directory
                    {"run_id": run_id, "bag_dir": str(bag_dir.resolve()) if bag_dir else None,
                     "namespaces": namespaces, "num_sims": len(namespaces), "attached": bool(args.attach),
                     "from_bag": [str(Path(b).resolve()) for b in args.from_bag] if offline else None,
                     "ros": use_ros}, sort_keys=False))
        except (CheckpointError, ConfigError, ValueError) as e:
            raise TrainError(str(e)) from None
        if episodes is not None and args.resume and cfg.checkpoint_buffer:
            # the checkpoint restored the buffers (and normaliser) filled from the bags: filling
            # them again would double every episode and break the exact continuation
            print(f"[train] replay buffer restored from the checkpoint ({len(args.from_bag)} bag(s))")
        elif episodes is not None:
            n = trainer.fill_buffer_from_transitions(
                {"obs": ep.obs, "ag": ep.achieved_goal, "g": ep.desired_goal, "actions": ep.actions,
                 "task": ep.task} for ep in episodes.items if ep.task in set(cfg.tasks))
            print(f"[train] replay buffer filled with {n} episodes from {len(args.from_bag)} bag(s)")
        if node is not None:
            node.start(trainer)
        progress.start(trainer)
        print(f"[train] {cfg.algorithm} on {','.join(cfg.tasks)} -> {run_dir}"
              + (f", bag {bag_dir}" if bag_dir else "") + f" ({cfg.epochs} epochs, {cfg.num_envs} envs)")
        try:
            while trainer.epoch < cfg.epochs:
                stop.check()
                if offline:
                    trainer.train_offline_epoch(args.offline_updates)
                else:
                    trainer.train_epoch()
        except (KeyboardInterrupt, SimulatorTimeout, SimulatorError, SimError) as e:
            progress.close()
            interrupted = isinstance(e, KeyboardInterrupt)
            what = "interrupted" if interrupted else f"stopped: simulator failure: {e}\n[train] stopped"
            hint = (f"continue with `gargaml train --resume {run_dir}`" if trainer.epoch > 0
                    else "no epoch finished yet: start the run again in a new directory")
            print(f"\n[train] {what} at epoch {trainer.epoch}/{cfg.epochs}; {hint}", file=sys.stderr)
            if node is not None:
                try:
                    node.publish_status("failed")
                except Exception:  # noqa: BLE001 - best effort: the context may be gone already
                    pass
            return 130 if interrupted else 1
        if node is not None:
            node.publish_status("finished")
        progress.close()
        last = trainer.history[-1] if trainer.history else {}
        print(f"[train] done: {trainer.epoch} epochs, {trainer.env_steps} env steps, "
              f"{trainer.algo.grad_updates} gradient updates in {trainer.wall_time_s:.1f} s")
        split = cfg.eval_goal_split
        print(f"[train] final test success ({cfg.evaluation_task}, goal split {split}): "
              f"{_pct(last.get('test_success'))}")
        if bag is not None:
            counts = bag.message_counts
            print(f"[train] bag {bag_dir}: " + ", ".join(f"{k} {v}" for k, v in counts.items() if v))
    return 0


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


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _checkpoint_epoch(run_dir: Path) -> int:
    from ..core import CheckpointError, load_checkpoint
    path = run_dir / "checkpoints" / "last.pt"
    try:
        return int(load_checkpoint(path)["trainer"]["epoch"])
    except CheckpointError as e:
        raise TrainError(f"--resume {run_dir}: {e}") from None
    except (KeyError, TypeError, ValueError) as e:
        raise TrainError(f"--resume {run_dir}: {path} is not a training checkpoint ({e!r})") from None


class GracefulStop:
    """Ctrl-C / SIGTERM stop training at a safe point.

    The first signal only sets a flag; `check()` (called after every env step and
    episode, and between epochs) then raises KeyboardInterrupt in plain Python.
    Raising from the signal handler itself could land inside rclpy's C++ executor
    (pybind11 then turns it into an unrelated RuntimeError). A second signal stops
    at once (e.g. when a simulator no longer answers).
    """

    def __init__(self, stack: ExitStack) -> None:
        self.requested = False
        for signum in (signal.SIGINT, signal.SIGTERM):
            previous = signal.signal(signum, self._handle)
            stack.callback(signal.signal, signum, previous)

    def _handle(self, signum, frame) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def check(self, _arg=None) -> None:
        if self.requested:
            raise KeyboardInterrupt


def _chain(*fns):
    fns = [f for f in fns if f is not None]
    if not fns:
        return None
    if len(fns) == 1:
        return fns[0]

    def call(arg):
        for f in fns:
            f(arg)
    return call


def _pct(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a (no evaluation)"
    return f"{100 * float(value):.1f}%"


class ProgressReporter:
    """A tqdm bar over episodes (live success and env steps/s) and one line per epoch."""

    def __init__(self, cfg, enabled: bool) -> None:
        self.cfg, self.enabled = cfg, enabled
        self.bar = None
        self._t0 = time.perf_counter()
        self._steps0 = 0
        self._recent: list[float] = []

    def start(self, trainer) -> None:
        self._steps0, self._t0 = trainer.env_steps, time.perf_counter()
        self._epoch_t0 = time.perf_counter()
        self.trainer = trainer
        if self.enabled:
            from tqdm import tqdm
            per_epoch = self.cfg.episodes_per_cycle * self.cfg.cycles * max(1, len(self.cfg.tasks)
                                                                             if self.cfg.algorithm == "gargaml" else 1)
            self.bar = tqdm(total=per_epoch * self.cfg.epochs, initial=per_epoch * trainer.epoch,
                            desc=self.cfg.algorithm, unit="ep", dynamic_ncols=True, file=sys.stderr)

    def on_transition(self, batch: dict) -> None:
        pass

    def on_episode_end(self, episodes) -> None:
        if episodes.phase == "eval":
            return
        self._recent = (self._recent + [float(s) for s in episodes.success])[-50:]
        if self.bar is not None:
            self.bar.update(len(episodes.success))
            elapsed = time.perf_counter() - self._t0
            rate = (self.trainer.env_steps - self._steps0) / elapsed if elapsed > 0 else 0.0
            self.bar.set_postfix(task=episodes.task.removeprefix("Fetch"),
                                 success=f"{sum(self._recent) / len(self._recent):.2f}", steps_s=f"{rate:.0f}")

    def on_epoch_end(self, row: dict) -> None:
        elapsed = time.perf_counter() - self._epoch_t0
        self._epoch_t0 = time.perf_counter()
        line = (f"epoch {row['epoch']:>3}/{self.cfg.epochs} task {row.get('task', '')} "
                f"train {_pct(row.get('train_success'))} test {_pct(row.get('test_success'))} "
                + "".join(f"{k.removeprefix('test_success_Fetch')} {_pct(v)} " for k, v in row.items()
                          if k.startswith("test_success_"))
                + f"env_steps {row['env_steps']} updates {row['grad_updates']} "
                f"critic_loss {row.get('critic_loss', float('nan')):.4f} alpha {row.get('alpha', float('nan')):.4f} "
                f"({elapsed:.1f} s)")
        if self.bar is not None:
            self.bar.write(line)
        else:
            print(line, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

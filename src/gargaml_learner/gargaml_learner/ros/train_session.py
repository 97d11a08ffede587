"""The parts `gargaml train` assembles from a :class:`TrainPlan`, in the order it uses them.

open_env -> open_recorder -> build_trainer -> fill_from_bags -> train_loop -> print_summary.
Each builder registers its clean-up on the caller's ExitStack, so whatever was
started is stopped on every way out (Ctrl-C, a simulator failure, an error). The epochs
are the core's loop (``Trainer.train``): the recorder, TensorBoard, the progress reporter
and the stop signals reach it as callbacks.
"""
from __future__ import annotations

import sys
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

import yaml

from gargaml_common.stop_signals import StopSignals

from ..core.collector import chain_callbacks
from ..core.config import read_yaml_mapping
from ..core.progress import ProgressReporter, format_pct
from ..files import write_atomic
from .train_plan import RUN_FILE, TrainError, TrainPlan


def stop_on_signals(stack: ExitStack) -> StopSignals:
    """Ctrl-C / SIGTERM: stop training at the next safe point (`check()` runs after every env
    step and episode, between epochs, and inside every wait for a simulator); a second signal
    stops at once (e.g. when a simulator no longer answers)."""
    return stack.enter_context(StopSignals(second_raises=True))


# ---------------------------------------------------------------------------- the environment
def open_env(stack: ExitStack, plan: TrainPlan, stop: StopSignals):
    """The env the trainer steps: simulator nodes over ROS, in-process, or none (offline).

    Returns (env, plan); the plan's num_envs follows what the connected simulators host.
    """
    if not plan.use_ros:
        if plan.offline:
            from .offline_env import OfflineEnv
            return OfflineEnv(plan.cfg.tasks[0], plan.cfg.max_episode_steps, plan.cfg.reward_type), plan
        from ..envs import make_env
        return make_env(plan.cfg), plan
    from .sim_client import RosSimClient
    from .sim_processes import SimProcesses
    plan.run_dir.mkdir(parents=True, exist_ok=True)  # the simulators' logs go there
    watch = None
    if not plan.attach:
        try:
            watch = SimProcesses(stack, plan.namespaces, plan.cfg, plan.run_dir).check
        except ValueError as e:
            raise TrainError(str(e)) from None
    print(f"[train] simulators: {', '.join(plan.namespaces)} "
          f"({'attached' if plan.attach else 'started as child processes'})")
    env = RosSimClient(list(plan.namespaces), timeout=plan.sim_timeout,
                       connect_timeout=max(30.0, plan.sim_timeout),
                       interrupt=chain_callbacks(stop.check, watch))
    stack.callback(env.close)
    if env.num_envs != plan.cfg.num_envs:
        print(f"[train] note: the simulators host {env.num_envs} environments; num_envs={env.num_envs}")
        plan = plan.with_num_envs(env.num_envs)
    return env, plan


# ---------------------------------------------------------------------------- recording
@dataclass
class Recorder:
    """The run's bag and the learner node that records into it and publishes status."""

    bag: object | None = None   # learner_node.ExperienceBag
    node: object | None = None  # learner_node.LearnerNode

    def publish_status(self, status: str) -> None:
        if self.node is not None:
            self.node.publish_status(status)


def open_recorder(stack: ExitStack, plan: TrainPlan, env) -> Recorder:
    """The bag (unless --no-bag / offline) and the learner node (whenever ROS or a bag is used)."""
    from ..bag.errors import BagError
    rec = Recorder()
    if plan.bag_dir is not None:
        from .learner_node import ExperienceBag
        try:
            rec.bag = ExperienceBag(plan.bag_dir, plan.run_id, custom_data={"algorithm": plan.cfg.algorithm},
                                    resume_epochs=plan.resume_epoch)
        except BagError as e:
            raise TrainError(f"bag {plan.bag_dir}: {e}") from None
        stack.callback(rec.bag.close)
    if plan.use_ros or rec.bag is not None:
        from gargaml_common.ros_session import RosSession
        from .learner_node import LearnerNode
        # signals stay with stop_on_signals; publishers only, so no executor
        ros = stack.enter_context(RosSession(signals=False, executor=None))
        rec.node = LearnerNode(plan.run_id, plan.cfg.algorithm, plan.cfg.epochs, rec.bag,
                               namespace=plan.learner_namespace, context=ros.context)
        stack.callback(rec.node.close)
        if rec.bag is not None and plan.use_ros:
            for ns in env.namespaces:
                rec.bag.tap_simulator(ns)
            env.on_message = rec.node.on_sim_message
    return rec


# ---------------------------------------------------------------------------- the trainer
class TensorBoardEpochs:
    """After each epoch, that epoch's metrics.csv row as TensorBoard scalars in the run directory.

    A convenience: if the events cannot be written, one warning and the run goes on without them.
    """

    def __init__(self, stack: ExitStack, run_dir: Path) -> None:
        from ..tensorboard import MetricsToTensorBoard
        self.events = MetricsToTensorBoard(run_dir)
        stack.callback(self.events.close)

    def on_epoch_end(self, row: dict) -> None:
        if self.events is None:
            return
        try:
            self.events.update()
        except Exception as e:  # noqa: BLE001 - never stop training over its TensorBoard view
            print(f"[train] warning: TensorBoard events not written ({e!r}); continuing without them "
                  "(--no-tensorboard turns them off)", file=sys.stderr)
            self.events = None


def build_trainer(stack: ExitStack, plan: TrainPlan, env, rec: Recorder, progress: ProgressReporter,
                  stop: StopSignals):
    """A new trainer (and run.yaml), or the resumed one, with the recorder's, TensorBoard's,
    progress and stop callbacks (the stop signals are checked after every env step and
    episode and before every epoch)."""
    from ..core import Trainer
    node = rec.node
    tensorboard = TensorBoardEpochs(stack, plan.run_dir) if plan.tensorboard else None
    callbacks = dict(on_transition=chain_callbacks(node and node.on_transition, stop.check),
                     on_episode_end=chain_callbacks(node and node.on_episode_end, stop.check),
                     on_epoch_end=chain_callbacks(node and node.on_epoch_end,
                                                  tensorboard and tensorboard.on_epoch_end),
                     before_epoch=stop.check, progress=progress)
    if plan.resuming:
        trainer = Trainer.resume(plan.run_dir, env, cfg=plan.cfg, **callbacks)
        print(f"[train] resuming {plan.run_dir} at epoch {trainer.epoch}/{plan.cfg.epochs}")
        record = read_yaml_mapping(plan.run_dir / RUN_FILE, RUN_FILE) or {}
    else:
        trainer = Trainer(plan.cfg, env, run_dir=plan.run_dir, **callbacks)
        record = plan.run_record()
    record["execution"] = execution_history(record.get("execution"), trainer.epoch, trainer.algo.execution())
    write_atomic(plan.run_dir / RUN_FILE, yaml.safe_dump(record, sort_keys=False))
    return trainer


def execution_history(history, epoch: int, execution: dict) -> list[dict]:
    """run.yaml's ``execution``: how the updates ran (the precision ``auto`` resolved to, the
    update path), one entry from each epoch at which that changed (a resume on another CPU may
    resolve ``auto`` otherwise): [{'from_epoch': 0, 'precision': 'float32', ...}, ...]."""
    history = [dict(h) for h in history] if isinstance(history, list) else []
    last = {k: v for k, v in history[-1].items() if k != "from_epoch"} if history else None
    if last != execution:
        history.append({"from_epoch": int(epoch), **execution})
    return history


def fill_from_bags(plan: TrainPlan, trainer) -> None:
    """Offline runs: the replay buffers from the bags' episodes (a resumed run has them restored)."""
    if plan.offline_episodes is None:
        return
    if plan.resuming and plan.cfg.checkpoint_buffer:
        # filling them again would double every episode and break the exact continuation
        print(f"[train] replay buffer restored from the checkpoint ({len(plan.from_bag)} bag(s))")
        return
    tasks = set(plan.cfg.tasks)
    n = trainer.fill_buffer_from_transitions(
        {"obs": ep.obs, "ag": ep.achieved_goal, "g": ep.desired_goal, "actions": ep.actions, "task": ep.task}
        for ep in plan.offline_episodes.items if ep.task in tasks)
    print(f"[train] replay buffer filled with {n} episodes from {len(plan.from_bag)} bag(s)")


# ---------------------------------------------------------------------------- the loop
def precision_label(requested: str, resolved: str) -> str:
    """'float32', or 'float32 (auto: no native bf16 on this CPU)' where ``auto`` chose it."""
    if requested != "auto":
        return resolved
    why = "native bf16 on this CPU" if resolved == "bfloat16" else "no native bf16 on this CPU"
    return f"{resolved} (auto: {why})"


def train_loop(plan: TrainPlan, trainer, rec: Recorder) -> int:
    """Epochs until the plan's count (``Trainer.train``). Ctrl-C ends with a resume hint (130); a
    simulator failure propagates to the caller, which may restart the simulators and resume."""
    if rec.node is not None:
        rec.node.start(trainer)
    cfg = plan.cfg
    line = parallel_tasks_line(cfg, trainer, plan.namespaces if plan.use_ros else ())
    if line:
        print(line)
    precision = precision_label(cfg.precision, trainer.algo.sac.precision)
    print(f"[train] {cfg.algorithm} on {','.join(cfg.tasks)} -> {plan.run_dir}"
          + (f", bag {plan.bag_dir}" if plan.bag_dir else "") + f" ({cfg.epochs} epochs, {cfg.num_envs} envs, {precision})")
    try:
        trainer.train(offline=plan.offline, offline_updates=plan.offline_updates)
    except BaseException as e:  # the progress bar is closed already: the interrupt line is not glued to it
        _publish_failed(rec)
        if isinstance(e, KeyboardInterrupt):
            print(f"\n[train] interrupted at epoch {trainer.epoch}/{cfg.epochs}; {resume_hint(plan, trainer.epoch)}",
                  file=sys.stderr)
            return 130
        raise
    rec.publish_status("finished")
    print_summary(plan, trainer, rec)
    return 0


def parallel_tasks_line(cfg, trainer, namespaces) -> str | None:
    """The line saying which simulators collect which of a GARGAML cycle's tasks side by side
    (``Collector.collect_tasks``: when there are at least as many simulators as tasks per cycle);
    None when the tasks are collected one after the other. MTL trains one task per epoch."""
    if cfg.algorithm != "gargaml" or not namespaces:
        return None
    tasks = list(cfg.train_tasks)
    k = len(tasks) if cfg.meta_tasks is None else min(cfg.meta_tasks, len(tasks))
    if not trainer.collector.collects_in_parallel(k):
        return None
    from ..core.env import split_evenly
    groups = [", ".join(namespaces[i] for i in run) for run in split_evenly(len(namespaces), k)]
    if k == len(tasks):  # every task every cycle, in train_tasks order: each has its simulators
        where = "; ".join(f"{task} on {group}" for task, group in zip(tasks, groups))
    else:
        where = f"the {k} tasks sampled each cycle on " + "; ".join(f"[{group}]" for group in groups)
    return f"[train] tasks collected in parallel: {where}"


def resume_hint(plan: TrainPlan, epochs_done: int) -> str:
    return (f"continue with `gargaml train --resume {plan.run_dir}`" if epochs_done > 0
            else "no epoch finished yet: start the run again in a new directory")


def _publish_failed(rec: Recorder) -> None:
    try:
        rec.publish_status("failed")
    except Exception:  # noqa: BLE001 - best effort: the context may be gone already
        pass


def print_summary(plan: TrainPlan, trainer, rec: Recorder) -> None:
    last = trainer.history[-1] if trainer.history else {}
    print(f"[train] done: {trainer.epoch} epochs, {trainer.env_steps} env steps, "
          f"{trainer.algo.grad_updates} gradient updates in {trainer.wall_time_s:.1f} s")
    print(f"[train] final test success ({plan.cfg.evaluation_task}, goal split {plan.cfg.eval_goal_split}): "
          f"{format_pct(last.get('test_success'))}")
    if rec.bag is not None:
        counts = rec.bag.message_counts
        print(f"[train] bag {plan.bag_dir}: " + ", ".join(f"{k} {v}" for k, v in counts.items() if v))

"""Opt-in section timers for ``bench_run_cost.py``, in the learner and simulator processes.

Python imports ``sitecustomize`` at start-up from the first ``sys.path`` entry that has one, so
the bench puts this folder first on ``PYTHONPATH`` and sets ``BENCH_RUN_COST_OUT`` (a folder);
the simulator children inherit both. Without that variable this module does nothing. It
wraps, by class, the calls a training run spends its time in, and records for each the
exclusive CPU time of the calling thread (``time.thread_time``: what other processes on a
shared core do not disturb) and its wall time, split by phase (train / eval). It writes
``learner.json`` (a snapshot after every epoch) or ``sim-<pid>.json``.
"""
from __future__ import annotations

import atexit
import functools
import json
import os
import sys
import threading
import time

OUT = os.environ.get("BENCH_RUN_COST_OUT")
ARGV = " ".join(getattr(sys, "orig_argv", sys.argv))


class Sections:
    """Exclusive CPU / wall seconds and call counts per (phase, section); nested sections are
    subtracted from the one that called them, so the sections add up to the thread's time."""

    def __init__(self) -> None:
        self.cpu: dict[str, float] = {}
        self.wall: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self.env_steps = {"train": 0, "eval": 0}
        self.phase = "train"
        self.local = threading.local()

    def wrap(self, name: str, fn, count_steps: bool = False):
        @functools.wraps(fn)
        def timed(*args, **kwargs):
            stack = self.local.__dict__.setdefault("stack", [])
            frame = [0.0, 0.0]  # the CPU and wall time of the sections it calls
            stack.append(frame)
            c0, w0 = time.thread_time(), time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                dc, dw = time.thread_time() - c0, time.perf_counter() - w0
                stack.pop()
                if stack:
                    stack[-1][0] += dc
                    stack[-1][1] += dw
                key = f"{self.phase}/{name}"
                self.cpu[key] = self.cpu.get(key, 0.0) + dc - frame[0]
                self.wall[key] = self.wall.get(key, 0.0) + dw - frame[1]
                self.calls[key] = self.calls.get(key, 0) + 1
                if count_steps:
                    self.env_steps[self.phase] += len(args[1])
        return timed

    def patch(self, cls, method: str, name: str, **kw) -> None:
        setattr(cls, method, self.wrap(name, getattr(cls, method), **kw))

    def state(self) -> dict:
        return {"cpu": dict(self.cpu), "wall": dict(self.wall), "calls": dict(self.calls),
                "env_steps": dict(self.env_steps)}


def thread_cpu() -> dict[str, float]:
    """CPU seconds (user + system) of each live thread of this process, by 'name:tid'."""
    ticks = os.sysconf("SC_CLK_TCK")
    out = {}
    for tid in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{tid}/stat") as f:
                text = f.read()
        except OSError:
            continue
        name = text[text.index("(") + 1:text.rindex(")")]
        fields = text.rsplit(")", 1)[1].split()
        out[f"{name}:{tid}"] = (int(fields[11]) + int(fields[12])) / ticks
    return out


def write_json(path: str, data: dict) -> None:
    tmp = f"{path}.tmp"
    with open(tmp, "w") as f:
        json.dump(data, f)
    os.replace(tmp, path)


def install_learner(s: Sections) -> None:
    from gargaml_learner.core import algorithms, sac, trainer
    from fetch_sim_node.sim import env as sim_env
    import mujoco

    s.patch(sac.SAC, "update", "update")
    s.patch(algorithms.OffPolicyAlgorithm, "sample", "HER sampling")
    s.patch(algorithms.OffPolicyAlgorithm, "store", "store + normaliser")
    s.patch(sim_env.FetchVecEnv, "step", "simulator env step (obs, reward)", count_steps=True)
    s.patch(sim_env.FetchVecEnv, "reset", "simulator env step (obs, reward)")
    mujoco.mj_step = s.wrap("simulator mj_step", mujoco.mj_step)
    s.patch(trainer.Trainer, "save_checkpoint", "checkpoint")

    policy = algorithms.OffPolicyAlgorithm.policy

    @functools.wraps(policy)
    def timed_policy(self, *args, **kwargs):
        return s.wrap("policy inference", policy(self, *args, **kwargs))
    algorithms.OffPolicyAlgorithm.policy = timed_policy

    evaluate = s.wrap("evaluation (rest)", trainer.Trainer.evaluate)

    @functools.wraps(evaluate)
    def timed_evaluate(self, *args, **kwargs):
        s.phase = "eval"
        try:
            return evaluate(self, *args, **kwargs)
        finally:
            s.phase = "train"
    trainer.Trainer.evaluate = timed_evaluate

    snapshots = []
    finish = trainer.Trainer._finish_epoch

    @functools.wraps(finish)
    def snapshot_epoch(self, *args, **kwargs):
        row = finish(self, *args, **kwargs)
        benchmarks = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        if benchmarks not in sys.path:
            sys.path.append(benchmarks)
        from bench_ros_train import _cpu_s  # the process tree's CPU (this learner + its simulators)
        snapshots.append({"epoch": self.epoch, "tree_cpu_s": _cpu_s(os.getpid()), "self_cpu_s": time.process_time(),
                          "main_thread_cpu_s": time.thread_time(), "wall_s": time.perf_counter(),
                          "threads": thread_cpu(), "grad_updates": self.algo.grad_updates,
                          "train_env_steps": self.env_steps, "batch_size": self.cfg.batch_size,
                          "obs_dim": self.obs_dim, "goal_dim": int(self.env.goal_size),
                          "precision": self.algo.sac.precision, "sac_update": self.algo.sac.update_impl,
                          **s.state()})
        write_json(os.path.join(OUT, "learner.json"), {"snapshots": snapshots})
        return row
    trainer.Trainer._finish_epoch = snapshot_epoch

    try:
        from gargaml_learner.ros import learner_node, sim_client
    except ImportError:  # no ROS: in-process runs without a bag only
        return
    for method in ("step", "reset", "set_task"):
        s.patch(sim_client.RosSimClient, method, "ROS lockstep client (serialise, spin, wait)",
                count_steps=method == "step")
    for method in ("on_transition", "on_episode_end", "on_epoch_end", "on_sim_message"):
        s.patch(learner_node.LearnerNode, method, "bag: messages (learner node)")
    s.patch(learner_node.ExperienceBag, "write", "bag: mcap write")
    s.patch(learner_node.ExperienceBag, "end_epoch", "bag: mcap write")


def install_sim(s: Sections) -> None:
    import mujoco

    from fetch_sim_node import host

    path = os.path.join(OUT, f"sim-{os.getpid()}.json")
    # the node steps its instances through the host (checks, then FetchVecEnv.advance)
    s.patch(host.SimHost, "step", "simulator env step (obs, reward)", count_steps=True)
    s.patch(host.SimHost, "reset", "simulator env step (obs, reward)")
    raw = s.wrap("simulator mj_step", mujoco.mj_step)
    last = [time.monotonic()]

    def mj_step(*args, **kwargs):
        raw(*args, **kwargs)
        if time.monotonic() - last[0] > 2.0:  # the node may be killed: keep a recent copy on disk
            last[0] = time.monotonic()
            dump()
    mujoco.mj_step = mj_step

    def dump():
        write_json(path, {"cpu_s": time.process_time(), "main_thread_cpu_s": time.thread_time(),
                          "threads": thread_cpu(), **s.state()})
    atexit.register(dump)


if OUT:
    if "gargaml_learner.cli" in ARGV:
        install_learner(Sections())
    elif "fetch_sim_node.node" in ARGV:
        install_sim(Sections())

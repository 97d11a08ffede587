"""Simulator node processes: started (each in its own process group), watched, stopped.

    proc = start_sim_process("/sim0", task="FetchPush", num_envs=4, seed=0)
    ...                                              # a RosSimClient steps it (sim_client.py)
    stop_sim_process(proc)                           # SIGINT, SIGKILL after 5 s

`SimProcesses` is the set a `gargaml train` run starts itself. A child that exits is an
event, not a timeout: `check()` runs inside every wait of the ROS client (its `interrupt`
hook), so a simulator that dies is reported at once, with the last lines of its log,
instead of after `--sim-timeout` seconds of silence. `stop_process_groups` also stops the
train processes of `gargaml experiment` (any child started with start_new_session).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from contextlib import ExitStack
from pathlib import Path
from typing import Iterable

import fetch_sim_node.interface as iface

from .sim_client import SimulatorError

LOG_TAIL_LINES = 12


# ---------------------------------------------------------------- one process
def _param_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def sim_command(namespace: str = iface.SIM_NAMESPACE, executor: str = "events", **params) -> list[str]:
    """The argv that starts a simulator node: python -m fetch_sim_node.node --ros-args ..."""
    argv = [sys.executable, "-m", "fetch_sim_node.node", "--executor", executor,
            "--ros-args", "-r", f"__ns:={iface.normalize_namespace(namespace)}"]
    for key, value in params.items():
        if value is None:
            continue
        argv += ["-p", f"{key}:={_param_text(value)}"]
    return argv


def start_sim_process(namespace: str = iface.SIM_NAMESPACE, *, executor: str = "events", env: dict | None = None,
                      stdout=None, stderr=None, **params) -> subprocess.Popen:
    """Start a simulator node as a child process in its own process group.

    params are node parameters (task, seed, goal_split, reward_type, mode,
    num_envs, ...). Stop it with stop_sim_process (SIGINT, then SIGKILL). The
    node also exits by itself within ~0.5 s if this process dies (it watches
    its parent pid, passed in $GARGAML_SIM_PARENT_PID), so no orphan is left."""
    full_env = dict(os.environ if env is None else env)
    full_env.setdefault("OMP_NUM_THREADS", "1")
    full_env[iface.SIM_PARENT_PID_ENV] = str(os.getpid())   # the node exits if we die
    return subprocess.Popen(sim_command(namespace, executor, **params), env=full_env,
                            stdout=stdout, stderr=stderr, start_new_session=True)


def stop_process_groups(procs: Iterable[subprocess.Popen], timeout: float = 5.0) -> list[int]:
    """SIGINT the process groups of `procs` (started with start_new_session), wait up to
    `timeout` s for all of them, SIGKILL the groups still running; returns the exit codes."""
    procs = list(procs)
    for proc in procs:
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + timeout
    for proc in procs:
        try:
            proc.wait(timeout=max(0.05, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait()
    return [proc.returncode for proc in procs]


def stop_sim_process(proc: subprocess.Popen, timeout: float = 5.0) -> int:
    """SIGINT the node's process group, SIGKILL it after `timeout` s; returns the exit code."""
    return stop_process_groups([proc], timeout)[0]


# ---------------------------------------------------------------- a run's simulators


class SimulatorExited(SimulatorError):
    """A simulator process this run started has exited."""


def log_tail(path: Path, lines: int = LOG_TAIL_LINES) -> str:
    try:
        text = path.read_bytes()[-16384:].decode("utf-8", "replace")
    except OSError:
        return ""
    return "\n".join(text.splitlines()[-lines:])


class SimProcesses:
    """One simulator process per namespace, environments split evenly, logs `sim<k>.log` in log_dir.

    All are stopped when `stack` closes (together: not one timeout after another).
    """

    def __init__(self, stack: ExitStack, namespaces, cfg, log_dir: Path) -> None:
        if cfg.num_envs % len(namespaces):
            raise ValueError(f"num_envs {cfg.num_envs} does not split evenly over {len(namespaces)} simulators")
        per_sim = cfg.num_envs // len(namespaces)
        self.procs: list[subprocess.Popen] = []
        self.logs: list[Path] = []
        self.namespaces = list(namespaces)
        stack.callback(stop_process_groups, self.procs)
        for k, ns in enumerate(self.namespaces):
            path = log_dir / f"sim{k}.log"
            log = open(path, "ab")
            stack.callback(log.close)
            self.logs.append(path)
            self.procs.append(start_sim_process(ns, task=cfg.tasks[0], num_envs=per_sim, seed=cfg.seed + k * per_sim,
                                                goal_split=cfg.train_goal_split, reward_type=cfg.reward_type,
                                                mode="lockstep", stdout=log, stderr=log))

    def check(self, _arg=None) -> None:
        """Raise SimulatorExited if any of the processes has exited."""
        for ns, proc, path in zip(self.namespaces, self.procs, self.logs):
            rc = proc.poll()
            if rc is not None:
                how = f"was killed by signal {-rc}" if rc < 0 else f"exited with code {rc}"
                tail = log_tail(path)
                raise SimulatorExited(f"the simulator on {ns} (pid {proc.pid}) {how}; last lines of {path}:\n"
                                      + (tail or "(empty log)"))

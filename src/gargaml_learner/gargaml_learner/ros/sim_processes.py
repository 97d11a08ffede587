"""The simulator processes a `gargaml train` run starts itself: started, watched, stopped.

A child that exits is an event, not a timeout: `check()` runs inside every wait of the
ROS client (its `interrupt` hook), so a simulator that dies is reported at once, with the
last lines of its log, instead of after `--sim-timeout` seconds of silence.
"""
from __future__ import annotations

import subprocess
from contextlib import ExitStack
from pathlib import Path

from .sim_client import SimulatorError, start_sim_process, stop_process_groups

LOG_TAIL_LINES = 12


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

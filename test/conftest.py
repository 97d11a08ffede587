"""Test-session isolation for ROS traffic.

A ROS_DOMAIN_ID of its own per test session (each pytest-xdist worker is one)
and localhost-only discovery, set before anything imports rclpy, so tests never
see (or disturb) other ROS graphs on the machine or network. The id is drawn at
random and claimed with the experiment runner's machine-wide lock file, held
for the session: two workers, two test sessions, or a sweep's runs never share
one. Child processes inherit the environment.
"""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from gargaml_learner.experiment.runner import DomainPool

os.environ.pop("ROS_DOMAIN_ID", None)
_SESSION_DOMAIN, _SESSION_DOMAIN_LOCK = DomainPool().acquire()  # the lock lives as long as the session
os.environ["ROS_DOMAIN_ID"] = str(_SESSION_DOMAIN)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")


class ChildProcesses:
    """Starts processes for one test and stops them all when it ends."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen] = []

    def start(self, args: list[str], **kwargs) -> subprocess.Popen:
        kwargs.setdefault("stdout", subprocess.PIPE)
        kwargs.setdefault("stderr", subprocess.STDOUT)
        kwargs.setdefault("text", True)
        proc = subprocess.Popen(args, start_new_session=True, **kwargs)
        self.procs.append(proc)
        return proc

    def python(self, *args: str, **kwargs) -> subprocess.Popen:
        return self.start([sys.executable, *args], **kwargs)

    def stop_all(self, timeout: float = 10.0) -> None:
        from gargaml_learner.ros.sim_processes import stop_process_groups
        stop_process_groups(self.procs, timeout)


@pytest.fixture
def children():
    """Start child processes with `children.start([...])`; all are stopped after the test."""
    group = ChildProcesses()
    yield group
    group.stop_all()

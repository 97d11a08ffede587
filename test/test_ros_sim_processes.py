"""The learner's simulator children: a child that exits is reported at once, with its log."""
from __future__ import annotations

import sys
import time
from contextlib import ExitStack
from pathlib import Path
from types import SimpleNamespace

import pytest

from gargaml_learner.ros import sim_processes
from gargaml_learner.ros.sim_processes import SimProcesses, SimulatorExited

pytestmark = pytest.mark.ros


@pytest.fixture
def dying_sims(monkeypatch, tmp_path):
    """SimProcesses whose 'simulator' prints a line and exits with code 3 at once."""
    import subprocess

    def fake_start(ns, *, stdout=None, stderr=None, **params):
        return subprocess.Popen([sys.executable, "-c", "print('no MuJoCo model here'); raise SystemExit(3)"],
                                stdout=stdout, stderr=stderr, start_new_session=True)
    monkeypatch.setattr(sim_processes, "start_sim_process", fake_start)
    cfg = SimpleNamespace(num_envs=2, tasks=["FetchReach"], seed=1, train_goal_split="train", reward_type="binary")
    with ExitStack() as stack:
        yield SimProcesses(stack, ["/dies"], cfg, tmp_path)


def test_exited_child_raises_with_code_and_log_tail(dying_sims):
    dying_sims.procs[0].wait(timeout=30)
    with pytest.raises(SimulatorExited, match=r"/dies .* exited with code 3; last lines of .*sim0\.log:\n"
                                              r"no MuJoCo model here"):
        dying_sims.check()


def test_ros_client_notices_a_dead_child_at_once(dying_sims):
    """Connecting to a simulator whose process died: SimulatorExited within a second or two,
    not SimulatorTimeout after the 30 s connect timeout."""
    from gargaml_learner.ros.sim_client import RosSimClient
    t0 = time.monotonic()
    with pytest.raises(SimulatorExited, match="exited with code 3"):
        RosSimClient(["/dies"], connect_timeout=30.0, interrupt=dying_sims.check)
    assert time.monotonic() - t0 < 10.0


def test_uneven_env_split_is_refused(tmp_path):
    cfg = SimpleNamespace(num_envs=3, tasks=["FetchReach"], seed=1, train_goal_split="train", reward_type="binary")
    with ExitStack() as stack, pytest.raises(ValueError, match="does not split evenly over 2"):
        SimProcesses(stack, ["/a", "/b"], cfg, tmp_path)


def test_process_management_lives_here_and_the_client_is_the_protocol():
    """Starting, stopping and watching simulator processes is this module's (issue 24): the
    client module neither defines nor imports any of it, nor the process modules it needs."""
    from import_scan import imported_modules

    from gargaml_learner.ros import lockstep, sim_client, task_groups
    for name in ("sim_command", "start_sim_process", "stop_sim_process", "stop_process_groups"):
        assert callable(getattr(sim_processes, name))
        assert not hasattr(sim_client, name), name
    for module in (sim_client, lockstep, task_groups):  # the client and the protocol under it
        assert not {"subprocess", "signal"} & set(imported_modules(Path(module.__file__))), module.__name__


def test_stop_process_groups_stops_a_child_that_ignores_sigint(tmp_path):
    """SIGINT first; a group still running after the timeout is SIGKILLed (exit -9)."""
    import subprocess
    code = "import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); print('up', flush=True); time.sleep(60)"
    stubborn = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                                start_new_session=True)
    polite = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"], start_new_session=True)
    assert stubborn.stdout.readline().strip() == "up"
    t0 = time.monotonic()
    codes = sim_processes.stop_process_groups([stubborn, polite], timeout=1.0)
    assert codes[0] == -9 and codes[1] != 0 and time.monotonic() - t0 < 10

"""gargaml_common.ros_session.RosSession: the one rclpy lifecycle of every entry point.

Init, the stop signals, the executor and a shutdown that never raises: closed twice, on a
context somebody else shut down, after a failed node start. A second session in the same
process gets a fresh default context (rclpy.init refuses a used one).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.context import Context  # noqa: E402

from gargaml_common.ros_session import EXECUTORS, RosSession, make_executor  # noqa: E402
from train_support import gargaml_argv, child_env, unique_ns  # noqa: E402

pytestmark = pytest.mark.ros


def test_a_session_inits_spins_and_shuts_the_default_context_down():
    handler = signal.getsignal(signal.SIGTERM)
    with RosSession() as ros:
        assert rclpy.ok() and ros.ok() and ros.context is rclpy.get_default_context()
        node = ros.create_node("session_test")
        assert node in ros.executor.get_nodes()
        ros.spin_once(timeout_sec=0.01)
    assert not rclpy.ok()
    assert signal.getsignal(signal.SIGTERM) is handler  # the stop signals restored
    ros.close()                                          # a second close: nothing, no error


def test_a_second_session_in_the_same_process_gets_a_fresh_default_context():
    """`gargaml train` opens one per attempt (a healed simulator failure is another attempt)."""
    for _ in range(2):
        with RosSession(executor=None) as ros:
            assert ros.ok() and ros.executor is None
            ros.create_node("again")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_a_stop_signal_is_a_request_seen_by_ok(signum):
    with RosSession(context=Context()) as ros:
        os.kill(os.getpid(), signum)
        deadline = time.monotonic() + 5
        while ros.ok() and time.monotonic() < deadline:
            ros.spin_once(timeout_sec=0.05)
        assert ros.stop.requested and ros.stop.name == signal.Signals(signum).name
        assert ros.context.ok()   # the context is not shut down by the signal: clean-up still publishes


def test_without_signals_the_handlers_are_left_alone():
    handler = signal.getsignal(signal.SIGINT)
    with RosSession(context=Context(), signals=False, executor="events") as ros:
        assert ros.stop is None and signal.getsignal(signal.SIGINT) is handler
        ros.create_node("quiet")
        assert ros.ok()


def test_closing_never_raises_on_a_context_shut_down_elsewhere():
    with RosSession(context=Context(), executor="events") as ros:
        node = ros.create_node("gone")
        ros.context.try_shutdown()       # e.g. rclpy's own handler on the default context
        node.destroy_node()              # and the node destroyed by its owner already
        assert not ros.ok()
    ros.close()


def test_rclpy_signal_handlers_are_taken_over_and_removed():
    """`gargaml run`'s mode: rclpy's handlers installed, StopSignals on top, both gone after."""
    before = signal.getsignal(signal.SIGINT)
    with RosSession(rclpy_signal_handlers=True) as ros:
        assert signal.getsignal(signal.SIGINT) == ros.stop._handle
    assert signal.getsignal(signal.SIGINT) is before


def test_a_bad_ros_argument_leaves_nothing_behind():
    handler = signal.getsignal(signal.SIGTERM)
    with pytest.raises(Exception):
        RosSession(["prog", "--ros-args", "-r"]).open()
    assert signal.getsignal(signal.SIGTERM) is handler and not rclpy.ok()


def test_unknown_executor_kinds_are_named():
    assert EXECUTORS == ("events", "single")
    with pytest.raises(ValueError, match="valid: events, single"):
        RosSession(executor="multi")
    with pytest.raises(ValueError, match="valid: events, single"):
        make_executor("multi")


def test_gargaml_goal_stops_on_sigterm_with_130(tmp_path):
    """`gargaml goal` waiting for a simulator that never comes: SIGTERM ends it at once with 130
    (with rclpy's own handlers it ended in an ExternalShutdownException traceback, exit 1)."""
    proc = subprocess.Popen(gargaml_argv("goal", "1.3", "0.75", "0.6", "--namespace", unique_ns("sigterm"),
                                         "--timeout", "60"),
                            cwd=tmp_path, env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        time.sleep(4.0)    # python, rclpy and the node started: it is in the wait for a subscriber
        assert proc.poll() is None
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, (proc.returncode, out, err)
    assert "interrupted" in err and "Traceback" not in err

"""Typed refusals over real DDS (issue 24 item 1): a simulator node says why it refused a
set_task, a reset or a command with an error code (ObservationArray / SetTask / Reset
`error`, constants ERROR_* in the .msg/.srv files), and the learner raises its exception
type from that code alone. The node under test words its refusals differently from the
real one, so a learner that still parsed `message` would raise the wrong types here.
"""
from __future__ import annotations

import sys
import time

import pytest

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip("rclpy")

from fetch_sim_node.sim import UnknownGoalSplitError, UnknownTaskError  # noqa: E402
from gargaml_learner.ros.sim_client import RosSimClient, SimulatorBusy, SimulatorError  # noqa: E402
from gargaml_learner.ros.sim_processes import sim_command  # noqa: E402
from test_node_ros import Probe  # noqa: E402
from train_support import unique_ns  # noqa: E402

#: runs the real node with every refusal the learner maps reworded (none of the old prefixes)
REWORDED_NODE = """
import sys
from fetch_sim_node import ownership
from fetch_sim_node.sim import env, errors

def reworded(check, error, text):
    def checked(value):
        try:
            return check(value)
        except error:
            raise error(text) from None
    return checked

env.check_task = reworded(env.check_task, errors.UnknownTaskError, "REWORDED no such task")
env.check_goal_split = reworded(env.check_goal_split, errors.UnknownGoalSplitError, "REWORDED no such split")
ownership.Ownership.refusal = lambda self, fields: "REWORDED busy with somebody else"
from fetch_sim_node.node import main
sys.exit(main(sys.argv))
"""


def _reworded_node(children, ns: str, **params):
    argv = sim_command(ns, **params)
    assert argv[:3] == [sys.executable, "-m", "fetch_sim_node.node"]
    return children.start([sys.executable, "-c", REWORDED_NODE, *argv[3:]])


def test_the_error_codes_are_the_same_numbers_in_every_interface_file():
    from gargaml_msgs.msg import ObservationArray
    from gargaml_msgs.srv import Reset, SetTask
    reply = {n: getattr(ObservationArray, n) for n in dir(ObservationArray) if n.startswith("ERROR_")}
    assert len(set(reply.values())) == len(reply) == 6
    for response in (SetTask.Response, Reset.Response):
        codes = {n: getattr(response, n) for n in dir(response) if n.startswith("ERROR_")}
        assert codes and all(reply[n] == v for n, v in codes.items()), (response, codes)
    # ... and the plain ints the node's ROS-free logic (commands.py) uses
    from gargaml_msgs.msg import GripperCommandArray
    from fetch_sim_node import interface as iface
    assert {n: getattr(iface, n) for n in reply} == reply
    assert [getattr(GripperCommandArray, n) for n in ("STEP", "RESET", "QUERY")] == [
        iface.OP_STEP, iface.OP_RESET, iface.OP_QUERY]
    assert iface.OP_SET_TASK not in (iface.OP_STEP, iface.OP_RESET, iface.OP_QUERY)


def test_refusals_are_typed_by_their_error_code_not_their_wording(children):
    """Unknown task / goal split (op SET_TASK and the set_task service), an owned node (a second
    learner session, anonymous set_task and reset calls) and a bad reset index, each refused with
    its code; the learner raises UnknownTaskError / UnknownGoalSplitError / SimulatorBusy."""
    ns = unique_ns("codes")
    proc = _reworded_node(children, ns, task="FetchReach", num_envs=2, seed=1)
    probe = Probe(ns)
    try:
        probe.wait_ready()
        E = probe.SetTask.Response
        owner = RosSimClient(ns, connect_timeout=30)
        try:
            with pytest.raises(UnknownTaskError, match="REWORDED no such task"):
                owner.set_task("FetchFly", "all", seed=1)
            with pytest.raises(UnknownGoalSplitError, match="REWORDED no such split"):
                owner.set_task("FetchPush", "nowhere", seed=1)
            assert owner.set_task("FetchPush", "train", seed=2)["observation"].shape == (2, 25)
            with pytest.raises(SimulatorBusy, match="REWORDED busy"):
                RosSimClient(ns, connect_timeout=30, session="another_learner").close()
            res = probe.call(probe.set_task_cli, probe.SetTask.Request(task="FetchReach", goal_split="all", seed=-1))
            assert (res.success, res.error) == (False, E.ERROR_OWNED), res
            assert res.message.startswith("REWORDED busy")
            res = probe.call(probe.reset_cli, probe.Reset.Request(seed=1, env_index=-1))
            assert (res.success, res.error) == (False, probe.Reset.Response.ERROR_OWNED), res
        finally:
            owner.close()
        # the owner's node has left the graph: the node is free (it notices at the next request)
        deadline = time.monotonic() + 20
        while True:
            res = probe.call(probe.set_task_cli, probe.SetTask.Request(task="FetchFly", goal_split="all", seed=-1))
            if res.error != E.ERROR_OWNED or time.monotonic() > deadline:
                break
            time.sleep(0.2)
        assert (res.success, res.error) == (False, E.ERROR_UNKNOWN_TASK), res
        res = probe.call(probe.set_task_cli, probe.SetTask.Request(task="FetchSlide", goal_split="nowhere", seed=-1))
        assert (res.success, res.error) == (False, E.ERROR_UNKNOWN_GOAL_SPLIT), res
        res = probe.call(probe.set_task_cli, probe.SetTask.Request(task="FetchSlide", goal_split="test", seed=-1))
        assert (res.success, res.error) == (True, E.ERROR_NONE), res
        res = probe.call(probe.reset_cli, probe.Reset.Request(seed=1, env_index=7))
        assert (res.success, res.error) == (False, probe.Reset.Response.ERROR_BAD_REQUEST), res
        G = probe.GripperCommandArray
        reply = probe.send_batch(G.STEP, actions=[0.0] * 4, env_indices=[9])
        assert (reply.accepted, reply.error) == (False, reply.ERROR_BAD_REQUEST), reply.message
        reply = probe.query()
        assert (reply.accepted, reply.error, reply.task) == (True, reply.ERROR_NONE, "FetchSlide")
        assert proc.poll() is None
    finally:
        probe.close()


def test_an_error_code_this_learner_does_not_know_is_a_simulator_error():
    """A newer node's code: a SimulatorError that names it, not a guess from the text."""
    from gargaml_msgs.msg import ObservationArray
    from gargaml_learner.ros.lockstep import NodeLink, _rejection
    reply = ObservationArray(accepted=False, error=200, message="unknown task, but code 200")
    exc = _rejection(NodeLink("/sim"), reply)
    assert type(exc) is SimulatorError and "error code 200" in str(exc)
    internal = _rejection(NodeLink("/sim"), ObservationArray(accepted=False, error=ObservationArray.ERROR_INTERNAL,
                                                          message="internal error: ZeroDivisionError()"))
    assert type(internal) is SimulatorError

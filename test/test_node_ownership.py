"""The ROS-free parts of one learner per simulator: session frames and `Ownership`."""
from __future__ import annotations

import pytest

from fetch_sim_node import interface as iface
from fetch_sim_node.ownership import NotOwner, Ownership


def _frame(session: str, node: str = "/client", **fields) -> str:
    return iface.session_frame(session, node, **fields)


def test_session_frames_round_trip_and_refuse_bad_values():
    frame = _frame("abc", "/ns/sim_client_1_1", task="FetchPush", goal_split="train")
    assert frame == "gargaml_session=abc;node=/ns/sim_client_1_1;task=FetchPush;goal_split=train"
    assert iface.parse_session_frame(frame) == {iface.SESSION_KEY: "abc", "node": "/ns/sim_client_1_1",
                                                "task": "FetchPush", "goal_split": "train"}
    for anonymous in ("", "world", "map", "gargaml_session=abc", "gargaml_session=;node=/x", "x;node=/y"):
        assert iface.parse_session_frame(anonymous) is None, anonymous
    for bad in ("", "a;b", "a=b"):
        with pytest.raises(ValueError):
            iface.session_frame(bad, "/client")
        with pytest.raises(ValueError):
            iface.session_frame("abc", "/client", task=bad)


def test_ownership_claim_refuse_and_lapse():
    logged: list[str] = []
    own = Ownership(log=logged.append)
    alive = {"/a": True, "/b": True}

    def check(frame):
        own.admit(frame, own.sender(frame), alive.__getitem__)

    check("world")                      # anonymous senders never claim
    assert own.session is None
    check(_frame("A", "/a"))            # the first session claims
    assert (own.session, own.node) == ("A", "/a") and "claimed" in logged[-1]
    check(_frame("A", "/a", task="FetchPush"))   # the owner's SET_TASK frames pass too
    for foreign in ("world", "", _frame("B", "/b")):
        with pytest.raises(NotOwner, match=iface.OWNED_REFUSAL) as refused:
            check(foreign)
        assert "session A" in str(refused.value) and "node /a" in str(refused.value)
    assert own.refused == 3 and own.session == "A"
    alive["/a"] = False                 # the owner's node left the graph: the next sender gets it
    check(_frame("B", "/b"))
    assert own.session == "B" and "left the ROS graph" in logged[-2]
    with pytest.raises(NotOwner):       # B's node is seen in the graph ...
        check("world")
    alive["/b"] = False
    check("world")                      # ... then leaves it: an anonymous sender frees it without claiming
    assert own.session is None


def test_an_owner_not_yet_discovered_keeps_the_node_while_it_speaks():
    """Discovery lags: the sim node may get a learner's messages before its name is in the graph.
    A knock then must not free the node (CI failure of 2026-12-18: an intruder's set_task got in);
    an owner never seen that falls silent past the grace frees it."""
    now = [100.0]
    own = Ownership(discovery_grace_s=15.0, clock=lambda: now[0])
    in_graph = {"/a": False}

    def check(frame):
        own.admit(frame, own.sender(frame), in_graph.__getitem__)

    check(_frame("A", "/a"))
    for _ in range(3):                  # the owner keeps stepping, its name not yet discovered
        now[0] += 10.0
        check(_frame("A", "/a"))
        with pytest.raises(NotOwner):
            check(_frame("B", "/b"))
    now[0] += 14.0                      # silent, but within the grace
    with pytest.raises(NotOwner):
        check("world")
    now[0] += 2.0                       # silent past the grace, never seen: gone (killed at start)
    check(_frame("B", "/b"))
    assert own.session == "B"
    in_graph["/b"] = True               # the node's timer sees B in the graph (no knock needed) ...
    own.watch(in_graph.__getitem__)
    in_graph["/b"] = False              # ... so when B exits, the next learner gets the node at once
    check(_frame("C", "/c"))
    assert own.session == "C"

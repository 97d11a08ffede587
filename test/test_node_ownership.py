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
    alive["/b"] = False
    check("world")                      # ... an anonymous one frees it without claiming
    assert own.session is None

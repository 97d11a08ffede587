"""CommandHandler (the simulator node's request logic without ROS): op dispatch, the answer
again to a repeated (session, seq), ownership, error codes, realtime holding, the status
schedule and the throttled log, each called directly with a request's fields."""
from __future__ import annotations

import numpy as np
import pytest

from fetch_sim_node import interface as iface
from fetch_sim_node.commands import CommandHandler, Reply, ThrottledLog, check_mode, error_code, refusal_text
from fetch_sim_node.host import CommandRejected, SimHost
from fetch_sim_node.ownership import NotOwner
from fetch_sim_node.sim import UnknownGoalSplitError, UnknownTaskError

STEP, RESET, QUERY, SET_TASK = iface.OP_STEP, iface.OP_RESET, iface.OP_QUERY, iface.OP_SET_TASK


class Logs:
    """The three sinks of a ThrottledLog, recorded, and a clock the test moves."""

    def __init__(self):
        self.lines: list[tuple[str, str]] = []
        self.now = 100.0
        self.log = ThrottledLog(info=lambda t: self.lines.append(("info", t)),
                                warning=lambda t: self.lines.append(("warning", t)),
                                error=lambda t: self.lines.append(("error", t)), clock=lambda: self.now)

    def last(self, severity: str) -> str:
        return [t for s, t in self.lines if s == severity][-1]


def _handler(mode: str = "lockstep", num_envs: int = 2, alive=None, **kwargs) -> tuple[CommandHandler, Logs]:
    logs = Logs()
    host = SimHost(num_envs, "FetchReach", seed=3)
    alive = alive if alive is not None else (lambda _node: True)
    return CommandHandler(host, mode, logs.log, alive=alive, **kwargs), logs


def _frame(session: str, node: str = "/client", **fields) -> str:
    return iface.session_frame(session, node, **fields)


def test_a_repeated_session_seq_is_answered_again_without_stepping():
    h, _ = _handler()
    frame = _frame("A")
    reply = h.command_batch(frame, STEP, [], [0.5] * 8, seq=7, seed=-1)
    assert (reply.refusal, reply.command_seq, reply.reply_to, reply.repeat) == (None, 7, "A", False)
    h.replied(reply)
    steps = h.host.counters.env_steps
    again = h.command_batch(frame, STEP, [], [0.5] * 8, seq=7, seed=-1)
    assert again.repeat and again.command_seq == 7 and h.host.counters.env_steps == steps
    # the next seq steps; a seq of 0 is never a repeat; an anonymous reply forgets the last
    assert not h.command_batch(frame, STEP, [], [0.5] * 8, seq=8, seed=-1).repeat
    h.replied(h.command_batch(frame, QUERY, [], [], seq=0, seed=-1))
    assert not h.command_batch(frame, QUERY, [], [], seq=0, seed=-1).repeat
    h.replied(h.command_batch(frame, STEP, [], [0.0] * 8, seq=9, seed=-1))
    h.replied(Reply(np.arange(2)))                  # e.g. a realtime tick or a goal's broadcast
    assert not h.command_batch(frame, STEP, [], [0.0] * 8, seq=9, seed=-1).repeat
    assert h.host.counters.env_steps == steps + 3 * 2


def test_op_dispatch_and_refusals_with_their_error_codes():
    h, logs = _handler()
    frame = _frame("A")
    before = h.host.obs["observation"].copy()
    reply = h.command_batch(frame, 9, [], [0.0] * 8, seq=1, seed=-1)
    assert isinstance(reply.refusal, CommandRejected) and error_code(reply.refusal) == iface.ERROR_BAD_REQUEST
    assert "unknown op 9 (STEP=0, RESET=1, QUERY=2, SET_TASK=3)" in str(reply.refusal)
    assert not reply.per_env and list(reply.indices) == [0, 1] and reply.command_seq == 1
    assert h.host.counters.commands_rejected == 1 and "rejected command: unknown op 9" in logs.last("warning")
    reply = h.command_batch(frame, STEP, [0], [np.nan] * 4, seq=2, seed=-1)
    assert error_code(reply.refusal) == iface.ERROR_BAD_REQUEST
    np.testing.assert_array_equal(h.host.obs["observation"], before)
    assert list(h.command_batch(frame, QUERY, [1], [], seq=3, seed=-1).indices) == [1]
    np.testing.assert_array_equal(h.host.obs["observation"], before)
    reply = h.command_batch(frame, RESET, [1], [], seq=4, seed=5)
    assert reply.refusal is None and list(reply.indices) == [1] and h.host.episode[1] == 1
    # op SET_TASK: the task travels in the session frame; unknown names keep their own codes
    reply = h.command_batch(frame, SET_TASK, [], [], seq=5, seed=-1)
    assert error_code(reply.refusal) == iface.ERROR_BAD_REQUEST and "needs a session frame" in str(reply.refusal)
    reply = h.command_batch(_frame("A", task="FetchFly"), SET_TASK, [], [], seq=6, seed=-1)
    assert isinstance(reply.refusal, UnknownTaskError) and error_code(reply.refusal) == iface.ERROR_UNKNOWN_TASK
    reply = h.command_batch(_frame("A", task="FetchPush", goal_split="x"), SET_TASK, [], [], seq=7, seed=-1)
    assert error_code(reply.refusal) == iface.ERROR_UNKNOWN_GOAL_SPLIT and h.host.task == "FetchReach"
    changed = []
    h._on_task_changed = lambda: changed.append(h.host.task)
    reply = h.command_batch(_frame("A", task="FetchPush", goal_split="train"), SET_TASK, [], [], seq=8, seed=1)
    assert reply.refusal is None and (h.host.task, h.host.goal_split) == ("FetchPush", "train")
    assert changed == ["FetchPush"] and logs.last("info") == "task set: FetchPush (train)"


def test_an_internal_error_is_counted_logged_and_still_answered(monkeypatch):
    h, logs = _handler()
    monkeypatch.setattr(h.host, "step", lambda *a, **k: 1 / 0)
    reply = h.command_batch(_frame("A"), STEP, [], [0.0] * 8, seq=1, seed=-1)
    assert error_code(reply.refusal) == iface.ERROR_INTERNAL
    assert refusal_text(reply.refusal) == "internal error: ZeroDivisionError('division by zero')"
    assert h.host.counters.callback_errors == 1 and h.status_dirty
    assert logs.last("error").startswith("command_batch failed: ZeroDivisionError")


def test_one_session_owns_the_node_until_its_client_leaves_the_graph():
    graph = {"/a": True, "/b": True}
    h, logs = _handler(alive=graph.__getitem__)
    assert h.command_batch(_frame("A", "/a"), STEP, [], [0.0] * 8, seq=1, seed=-1).refusal is None
    assert "claimed by learner session A (/a)" in logs.last("info")
    reply = h.command_batch(_frame("B", "/b"), STEP, [], [0.0] * 8, seq=1, seed=-1)
    assert isinstance(reply.refusal, NotOwner) and error_code(reply.refusal) == iface.ERROR_OWNED
    assert reply.reply_to == "B"           # the refused sender tells its reply from the owner's
    assert h.goal("world", (1.3, 0.75, 0.6)) is None and h.host.counters.goals_refused == 1
    assert h.command("", 0, (0.0, 0.0, 0.0, 0.0), 1) is None
    answered = []
    refusal = h.reset_service(-1, -1, answered.append)
    assert isinstance(refusal, NotOwner) and answered == []
    assert logs.last("warning").startswith("reset refused: " + iface.OWNED_REFUSAL)
    refusal = h.set_task_service("FetchPush", "all", -1, lambda: answered.append("set"))
    assert isinstance(refusal, NotOwner) and answered == [] and h.host.task == "FetchReach"
    graph["/a"] = False                    # the owner left: the next sender gets the node
    assert h.command_batch(_frame("B", "/b"), STEP, [], [0.0] * 8, seq=2, seed=-1).refusal is None
    assert h.owner.session == "B"


def test_services_answer_or_refuse_with_the_error():
    graph = {}
    h, logs = _handler(alive=graph.get)
    answered = []
    assert h.reset_service(1, 4, answered.append) is None and [list(i) for i in answered] == [[1]]
    refusal = h.reset_service(5, -1, answered.append)
    assert error_code(refusal) == iface.ERROR_BAD_REQUEST and "reset refused: env index" in logs.last("warning")
    refusal = h.set_task_service("FetchFly", "all", -1, lambda: answered.append("set"))
    assert error_code(refusal) == iface.ERROR_UNKNOWN_TASK and logs.last("warning").startswith("set_task refused")
    h.status_dirty = False
    assert h.set_task_service("FetchSlide", "test", -1, lambda: answered.append("set")) is None
    assert answered[-1] == "set" and (h.host.task, h.host.goal_split) == ("FetchSlide", "test") and h.status_dirty

    def broken_answer():
        raise RuntimeError("publish failed")
    refusal = h.set_task_service("FetchReach", "all", -1, broken_answer)
    assert error_code(refusal) == iface.ERROR_INTERNAL and h.host.counters.callback_errors == 1


def test_goals_need_the_world_frame_and_the_workspace():
    h, logs = _handler()
    assert h.goal("base_link", (1.3, 0.75, 0.6)) is None and "is not one of" in logs.last("warning")
    assert h.goal("world", (9.0, 9.0, 9.0)) is None and h.host.counters.goals_refused == 2
    idx = h.goal(_frame("A"), (1.3, 0.75, 0.6))
    assert list(idx) == [0, 1] and logs.last("info") == "goal set to (1.300, 0.750, 0.600) on 2 instance(s)"
    np.testing.assert_allclose(h.host.obs["desired_goal"], [[1.3, 0.75, 0.6]] * 2)


def test_realtime_holds_the_latest_command_and_auto_resets():
    h, _ = _handler("realtime", auto_reset=True)
    assert h.command_batch(_frame("A"), STEP, [1], [0.2, 0, 0, 0], seq=11, seed=-1) is None   # the tick answers
    # an anonymous GripperCommand is refused: session A owns the node
    assert h.command("", 0, (0.0, 0.3, 0.0, 0.0), 12) is None
    assert h.host.counters.commands_rejected == 1 and not h.held[0].any()
    np.testing.assert_array_equal(h.held[1], [0.2, 0, 0, 0])
    assert h.command_batch(_frame("A"), STEP, [0], [5.0, 0, 0, 0], seq=13, seed=-1) is None
    np.testing.assert_array_equal(h.held[0], [1.0, 0, 0, 0])      # clipped, and counted
    assert h.host.counters.commands_clipped == 1
    assert list(h.realtime_step()) == [0, 1] and list(h.host.command_seq) == [13, 11]
    assert len(h.end_finished_episodes()) == 0
    h.host.step_count[1] = h.host.max_episode_steps
    assert list(h.end_finished_episodes()) == [1] and h.host.step_count[1] == 0 and not h.held[1].any()
    assert h.held[0].any()
    plain, _ = _handler("realtime")
    plain.host.step_count[:] = plain.host.max_episode_steps
    assert len(plain.end_finished_episodes()) == 0


def test_lockstep_single_commands_step_at_once():
    h, logs = _handler()
    assert list(h.command(_frame("A"), 1, (0.1, 0.0, 0.0, 0.0), 5)) == [1] and h.host.command_seq[1] == 5
    assert h.command(_frame("A"), 7, (0.1, 0.0, 0.0, 0.0), 6) is None
    assert logs.last("warning") == "rejected command: env index out of range 0..1: [7] (1 rejected so far)"


def test_the_log_throttles_each_kind_and_keeps_the_last_warning():
    logs = Logs()
    for i in range(3):
        logs.log.warn(f"rejected command: {i}\nsecond line")
    logs.log.warn("goal refused: far")
    assert [t for _, t in logs.lines] == ["rejected command: 0\nsecond line", "goal refused: far"]
    assert logs.log.last_warning == "goal refused: far"
    logs.now += 1.5
    logs.log.error("rejected command: 3")
    assert logs.lines[-1] == ("error", "rejected command: 3 (2 more like this in the last second)")


def test_status_is_due_on_a_change_or_once_a_second():
    h, _ = _handler()
    assert h.status_due(0.5)
    h.status_published(0.5)
    assert not h.status_due(1.0) and h.status_due(1.5)
    h.command_batch(_frame("A"), STEP, [9], [0.0] * 4, seq=1, seed=-1)     # a rejection marks it
    assert h.status_due(1.0)


def test_an_unknown_mode_is_refused():
    assert check_mode("realtime") == "realtime"
    with pytest.raises(ValueError, match="parameter mode must be one of lockstep, realtime, got 'fast'"):
        _handler("fast")


def test_error_codes_by_exception_type():
    assert error_code(NotOwner("x")) == iface.ERROR_OWNED
    assert error_code(UnknownTaskError("x")) == iface.ERROR_UNKNOWN_TASK
    assert error_code(UnknownGoalSplitError("x")) == iface.ERROR_UNKNOWN_GOAL_SPLIT
    assert error_code(CommandRejected("x")) == iface.ERROR_BAD_REQUEST
    assert error_code(KeyError("x")) == iface.ERROR_INTERNAL
    assert refusal_text(CommandRejected("bad seq")) == "bad seq"

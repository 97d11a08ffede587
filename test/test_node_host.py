"""SimHost (the node's ROS-free logic): counters, checks, and equality with FetchVecEnv."""
from __future__ import annotations

import numpy as np
import pytest

from fetch_sim_node.host import CommandRejected, SimHost
from fetch_sim_node.sim import FetchVecEnv, GoalOutOfWorkspaceError, UnknownTaskError


def test_host_matches_vec_env_and_counts():
    h = SimHost(3, "FetchPush", seed=5)
    ref = FetchVecEnv(3, "FetchPush", seed=5)
    h.reset()
    o = ref.reset()
    np.testing.assert_array_equal(h.obs["observation"], o["observation"])
    assert list(h.episode) == [1, 1, 1] and list(h.step_count) == [0, 0, 0] and h.is_first.all()
    rng = np.random.default_rng(1)
    for t in range(1, 11):
        a = rng.uniform(-2, 2, (3, 4))
        h.step(None, a, seq=t)
        o, r, s = ref.step(np.clip(a, -1, 1))
        np.testing.assert_array_equal(h.obs["observation"], o["observation"])
        np.testing.assert_array_equal(h.reward, r)
        np.testing.assert_array_equal(h.success, s)
    assert list(h.step_count) == [10] * 3 and list(h.command_seq) == [10] * 3 and not h.is_first.any()
    assert h.counters.env_steps == 30 and h.counters.commands_clipped == 10


@pytest.mark.parametrize("indices, actions", [
    (None, [np.nan] * 8), (None, [0.0] * 7), (None, [np.inf, 0, 0, 0] * 2),
    ([2], [0.0] * 4), ([0, 0], [0.0] * 8), ([-1], [0.0] * 4),
])
def test_host_rejects_bad_commands_without_touching_state(indices, actions):
    h = SimHost(2, "FetchReach", seed=0)
    before = {k: v.copy() for k, v in h.obs.items()}
    with pytest.raises(CommandRejected):
        h.step(indices, actions)
    for k in before:
        np.testing.assert_array_equal(h.obs[k], before[k])
    assert list(h.step_count) == [0, 0] and h.counters.env_steps == 0


def test_host_goal_and_task_errors():
    h = SimHost(2, "FetchReach", seed=0)
    dg = h.obs["desired_goal"].copy()
    with pytest.raises(GoalOutOfWorkspaceError):
        h.set_goal([9.0, 9.0, 9.0])
    np.testing.assert_array_equal(h.obs["desired_goal"], dg)
    assert h.counters.goals_refused == 1
    h.set_goal([1.3, 0.75, 0.6])
    np.testing.assert_array_equal(h.obs["desired_goal"], [[1.3, 0.75, 0.6]] * 2)
    with pytest.raises(UnknownTaskError, match="FetchPickAndPlace"):
        h.set_task("FetchFly")
    assert h.task == "FetchReach"
    h.set_task("FetchSlide", "test", seed=1)
    assert h.task == "FetchSlide" and h.goal_split == "test" and h.obs["observation"].shape == (2, 25)


# ---------------------------------------------------------------- issue 9 item 1: seq
def _snapshot(h: SimHost) -> dict:
    """Everything a command may change: physics, goals, observations and the counters."""
    return {"physics": [e.get_state()["physics"].copy() for e in h.envs],
            "obs": {k: v.copy() for k, v in h.obs.items()},
            "arrays": [a.copy() for a in (h.step_count, h.episode, h.command_seq, h.reward, h.success)],
            "env_steps": h.counters.env_steps, "clipped": h.counters.commands_clipped}


def _assert_unchanged(h: SimHost, before: dict) -> None:
    after = _snapshot(h)
    for p0, p1 in zip(before["physics"], after["physics"]):
        np.testing.assert_array_equal(p0, p1)
    for k in before["obs"]:
        np.testing.assert_array_equal(before["obs"][k], after["obs"][k])
    for a0, a1 in zip(before["arrays"], after["arrays"]):
        np.testing.assert_array_equal(a0, a1)
    assert (before["env_steps"], before["clipped"]) == (after["env_steps"], after["clipped"])


@pytest.mark.parametrize("seq", [-1, 2**64, 2**70, 1.5, True, "7"])
def test_host_rejects_a_bad_seq_before_stepping(seq):
    """Before the fix the seq was stored after the physics stepped: 2**64 raised
    OverflowError with the env already stepped."""
    h = SimHost(2, "FetchPush", seed=3)
    before = _snapshot(h)
    with pytest.raises(CommandRejected, match="seq"):
        h.step(None, np.full((2, 4), 0.5), seq=seq)
    _assert_unchanged(h, before)


@pytest.mark.parametrize("seq", [2**63, 2**64 - 1])
def test_host_keeps_every_uint64_seq(seq):
    """The messages' seq is uint64: 2**63 (issue 9 item 1's reproduction) is a valid seq."""
    h = SimHost(2, "FetchReach", seed=0)
    h.step([1], [0.1, 0.0, 0.0, 0.0], seq=seq)
    assert int(h.command_seq[1]) == seq and int(h.command_seq[0]) == 0
    assert list(h.step_count) == [0, 1]


# ---------------------------------------------------------------- fuzzing (issue 9)
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

FUZZ = settings(max_examples=400, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture])
any_float = st.floats(allow_nan=True, allow_infinity=True, width=64)
any_seq = st.one_of(st.integers(0, 2**64 - 1), st.integers(-2**80, 2**80), st.sampled_from([0, 2**63, 2**64 - 1]))
any_indices = st.one_of(st.none(), st.lists(st.integers(0, 3), max_size=4),
                        st.lists(st.integers(-2**70, 2**70), max_size=3))
any_actions = st.one_of(st.lists(any_float, max_size=13),
                        st.lists(st.floats(-2.0, 2.0), min_size=4, max_size=12))


@pytest.fixture(scope="module")
def fuzz_host():
    return SimHost(3, "FetchPush", seed=11)


def _valid_command(h: SimHost, indices, actions, seq) -> bool:
    """An independent statement of what SimHost.step must accept."""
    idx = list(range(h.num_envs)) if not indices else list(indices)
    return (all(0 <= i < h.num_envs for i in idx) and len(set(idx)) == len(idx)
            and len(actions) == 4 * len(idx) and bool(np.all(np.isfinite(actions)))
            and 0 <= seq < 2**64)


@FUZZ
@given(indices=any_indices, actions=any_actions, seq=any_seq)
def test_fuzz_host_step_applies_or_rejects_cleanly(fuzz_host, indices, actions, seq):
    """Any (env_indices, actions, seq) over their full ranges: a valid command steps exactly
    the addressed instances and records its seq; anything else raises CommandRejected
    with nothing changed."""
    h = fuzz_host
    before = _snapshot(h)
    if _valid_command(h, indices, actions, seq):
        idx = h.step(indices, actions, seq=seq)
        expect = np.array(before["arrays"][0])
        expect[idx] += 1
        np.testing.assert_array_equal(h.step_count, expect)
        assert all(int(h.command_seq[i]) == seq for i in idx)
    else:
        with pytest.raises(CommandRejected):
            h.step(indices, actions, seq=seq)
        _assert_unchanged(h, before)
    if h.step_count.max() >= 40:     # keep episodes in range; reset is not under test here
        h.reset()

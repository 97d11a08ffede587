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

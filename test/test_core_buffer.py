"""Episode replay buffer and HER 'future' relabelling."""
from __future__ import annotations

import numpy as np
import pytest

from gargaml_learner.core.buffer import EpisodeReplayBuffer
from gargaml_learner.core.toy_env import toy_goal_reward

T, OBS, G, A = 10, 5, 3, 4


def make_buffer(capacity_episodes=8, k_her=4, her=True, seed=0, reward_fn=toy_goal_reward):
    return EpisodeReplayBuffer(capacity_episodes * T, T, OBS, G, A, reward_fn, k_her, her, np.random.default_rng(seed))


def episodes(n, start=0, T_=T):
    """Episodes whose entries encode (episode id, time step) so samples can be traced."""
    ids = np.arange(start, start + n, dtype=np.float32)
    obs = np.zeros((n, T_ + 1, OBS), np.float32)
    obs[..., 0] = ids[:, None]
    obs[..., 1] = np.arange(T_ + 1)[None]
    ag = np.zeros((n, T_ + 1, G), np.float32)
    ag[..., 0] = ids[:, None]
    ag[..., 1] = np.arange(T_ + 1)[None] * 0.01  # 1 cm per step along y
    goal = np.stack([ids, np.full(n, 5.0), np.zeros(n)], 1).astype(np.float32)
    actions = np.zeros((n, T_, A), np.float32)
    actions[..., 0] = ids[:, None]
    actions[..., 1] = np.arange(T_)[None]
    return obs, ag, goal, actions


def test_relabelled_goals_are_later_achieved_goals_of_the_same_episode():
    buf = make_buffer()
    buf.add_episodes(*episodes(6))
    b = buf.sample(4000)
    ep_id, t = b.obs[:, 0], b.obs[:, 1]
    assert np.all(b.action[:, 0] == ep_id) and np.all(b.action[:, 1] == t)
    assert np.all(b.next_obs[:, 1] == t + 1) and np.all(b.next_obs[:, 0] == ep_id)
    r = b.relabelled
    # relabelled goal: ag of the same episode at a step in [t+1, T]
    assert np.all(b.goal[r, 0] == ep_id[r])
    step = np.round(b.goal[r, 1] / 0.01)
    assert np.all(step >= t[r] + 1) and np.all(step <= T)
    assert np.array_equal(step, b.goal_t[r])
    # kept goal: the episode's desired goal
    assert np.all(b.goal[~r, 1] == 5.0) and np.all(b.goal_t[~r] == -1)


def test_relabel_fraction_is_one_minus_one_over_one_plus_k():
    buf = make_buffer(k_her=4)
    buf.add_episodes(*episodes(4))
    assert buf.relabel_prob == pytest.approx(0.8)
    frac = buf.sample(20000).relabelled.mean()
    assert abs(frac - 0.8) < 0.015
    assert make_buffer(her=False).relabel_prob == 0.0


def test_rewards_recomputed_for_the_relabelled_goal():
    calls = []

    def reward_fn(ag, g):
        calls.append(ag.shape)
        return toy_goal_reward(ag, g)

    buf = make_buffer(reward_fn=reward_fn)
    buf.add_episodes(*episodes(5))
    b = buf.sample(3000)
    ep, t = b.episode, b.t
    expected = toy_goal_reward(buf.ag[ep, t + 1], b.goal)
    assert np.array_equal(b.reward, expected.astype(np.float32))
    # goal = ag at t+1 -> reward 1 (distance 0); much later goals -> 0 (1 cm per step, 5 cm threshold)
    assert np.all(b.reward[b.goal_t == t + 1] == 1.0)
    assert np.all(b.reward[(b.goal_t >= t + 7)] == 0.0)
    assert np.all(b.reward[~b.relabelled] == 0.0)  # desired goal far away
    assert calls and calls[-1] == (3000, 3)


def test_wrap_around_capacity_and_valid_indices_only():
    buf = make_buffer(capacity_episodes=5)
    assert buf.n_slots == 5
    buf.add_episodes(*episodes(3, start=0))
    b = buf.sample(2000)
    assert set(np.unique(b.obs[:, 0])) <= {0, 1, 2}      # never the empty slots 3, 4
    assert set(np.unique(b.episode)) == {0, 1, 2}
    buf.add_episodes(*episodes(4, start=3))              # ids 3..6, slots 3, 4, 0, 1
    assert len(buf) == 5 and buf.ptr == 2
    assert list(buf.obs[:, 0, 0]) == [5, 6, 2, 3, 4]
    assert set(np.unique(buf.sample(3000).obs[:, 0])) == {2, 3, 4, 5, 6}
    buf.add_episodes(*episodes(7, start=10))             # more than capacity in one call: last 5 remain
    assert set(buf.obs[:, 0, 0]) == {12, 13, 14, 15, 16} and len(buf) == 5


def test_task_names_and_short_episodes():
    buf = make_buffer()
    buf.add_episodes(*episodes(2), task="FetchPush")
    obs, ag, goal, actions = episodes(1, start=7, T_=4)
    buf.add_episodes(obs, ag, goal, actions, task=["FetchReach"])
    assert buf.task_names == ["FetchPush", "FetchReach"]
    assert list(buf.task[:3]) == [0, 0, 1] and list(buf.length[:3]) == [T, T, 4]
    b = buf.sample(5000)
    short = b.obs[:, 0] == 7
    assert short.any() and np.all(b.t[short] < 4)
    assert np.all(b.goal_t[short & b.relabelled] <= 4)
    assert buf.n_transitions == 2 * T + 4


def test_shape_errors_and_state_round_trip():
    buf = make_buffer()
    obs, ag, goal, actions = episodes(2)
    with pytest.raises(ValueError):
        buf.add_episodes(obs[:, :, :3], ag, goal, actions)
    with pytest.raises(RuntimeError):
        buf.sample(4)
    buf.add_episodes(obs, ag, goal, actions, task="X")
    other = make_buffer(seed=0)
    other.load_state_dict(buf.state_dict())
    assert other.size == 2 and other.task_names == ["X"] and np.array_equal(other.obs, buf.obs)
    a, b = buf.sample(50, np.random.default_rng(1)), other.sample(50, np.random.default_rng(1))
    assert np.array_equal(a.goal, b.goal) and np.array_equal(a.reward, b.reward)

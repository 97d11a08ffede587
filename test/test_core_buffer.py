"""Episode replay buffer and HER 'future' relabelling."""
from __future__ import annotations

import numpy as np
import pytest

from gargaml_learner.core.buffer import EpisodeReplayBuffer
from toy_env import toy_goal_reward

T, OBS, G, A = 10, 5, 3, 4


def make_buffer(capacity_episodes=8, k_her=4, her=True, seed=0, reward_fn=toy_goal_reward, **kw):
    return EpisodeReplayBuffer(capacity=capacity_episodes * T, max_episode_steps=T, obs_dim=OBS, goal_dim=G, action_dim=A,
                               reward_fn=reward_fn, k_her=k_her, her=her, rng=np.random.default_rng(seed), **kw)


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


def future_offsets(buf, episode, t, n=20000, seed=0):
    """Offsets goal_t - t of the relabelled goals of n draws of her_relabel for one fixed (episode, t)."""
    goal, goal_t, relabelled = buf.her_relabel(np.full(n, episode), np.full(n, t), np.random.default_rng(seed))
    assert relabelled.mean() > 0.7  # k_her=4: 80 % relabelled
    assert np.all(goal_t[~relabelled] == -1)
    # the relabelled goal is the achieved goal at goal_t (ag[..., 1] encodes the step)
    assert np.array_equal(np.round(goal[relabelled, 1] / 0.01), goal_t[relabelled])
    return goal_t[relabelled] - t


def assert_uniform_on(offsets, n_values):
    """offsets cover exactly {1, ..., n_values}, each with frequency ~1/n_values (chi-square, p ~ 1e-4)."""
    values, counts = np.unique(offsets, return_counts=True)
    assert values.tolist() == list(range(1, n_values + 1)), values
    expected = len(offsets) / n_values
    chi2 = float(((counts - expected) ** 2 / expected).sum())
    # chi-square critical value at p = 1e-4 is below 2 * df + 20 for df <= 10
    assert chi2 < 2 * (n_values - 1) + 20, (chi2, counts)
    assert np.abs(counts / len(offsets) - 1 / n_values).max() < 0.02


@pytest.mark.parametrize("t", [0, 3, T - 2, T - 1])
def test_her_future_index_is_uniform_up_to_and_including_the_final_step(t):
    """'future' HER: for a transition at step t the goal is ag[t'] with t' uniform on {t+1, ..., T},
    so the final achieved goal ag[T] is drawn with probability 1/(T-t) like every other step."""
    buf = make_buffer()
    buf.add_episodes(*episodes(3))
    offsets = future_offsets(buf, 1, t)
    assert_uniform_on(offsets, T - t)
    assert np.any(t + offsets == T)


@pytest.mark.parametrize("t", [0, 2, 5, 6])
def test_her_future_index_of_short_episodes_stops_at_their_own_final_step(t):
    """Episodes shorter than T (``lengths`` of add_episodes): t' uniform on {t+1, ..., length},
    never past the episode's last step, the last step included."""
    buf = make_buffer()
    buf.add_episodes(*episodes(3), lengths=np.array([T, 7, 4]))
    assert list(buf.length[:3]) == [T, 7, 4]
    assert_uniform_on(future_offsets(buf, 1, t), 7 - t)
    if t < 4:
        assert_uniform_on(future_offsets(buf, 2, t, seed=1), 4 - t)
    # through sample(): relabelled goal steps of the short episodes stay within and reach their length
    b = buf.sample(20000)
    for e, length in ((1, 7), (2, 4)):
        sel = (b.episode == e) & b.relabelled
        assert np.all(b.goal_t[sel] <= length) and np.any(b.goal_t[sel] == length)
        assert np.all(b.goal_t[sel] > b.t[sel])


def test_n_step_return_sums_discounted_rewards_and_truncates_at_the_episode_end():
    """n-step batches: reward = sum_k gamma^k r(ag[t+k+1], g) over n' = min(n, L - t) steps,
    next_obs = o_{t+n'} and discount = gamma^n' (what the TD target bootstraps with)."""
    gamma, n = 0.9, 3
    buf = make_buffer(gamma=gamma, n_step=n)
    buf.add_episodes(*episodes(4))
    obs, ag, goal, actions = episodes(1, start=9, T_=6)
    buf.add_episodes(obs, ag, goal, actions)
    b = buf.sample(4000)
    L = buf.length[b.episode]
    steps = np.minimum(n, L - b.t)
    assert steps.min() == 1 and steps.max() == n          # truncated near the end, full elsewhere
    assert np.array_equal(b.next_obs[:, 1], b.t + steps)  # o_{t+n'} of the same episode
    assert np.array_equal(b.next_obs[:, 0], b.obs[:, 0])
    np.testing.assert_allclose(b.discount, gamma ** steps, rtol=1e-6)
    expected = np.zeros(len(b.t))
    for k in range(n):
        r = toy_goal_reward(buf.ag[b.episode, np.minimum(b.t + 1 + k, L)], b.goal)
        expected += np.where(k < steps, gamma ** k * r, 0.0)
    np.testing.assert_allclose(b.reward, expected, rtol=1e-6)
    # relabelled to the achieved goal at t+1 (distance 0): the first steps within 5 cm all pay
    near = b.goal_t == b.t + 1
    assert np.all(b.reward[near] >= 1.0) and np.any(b.reward[near] > 1.0 + gamma - 1e-6)
    # n_step = 1 is the one-step transition with discount gamma
    one = make_buffer(gamma=gamma)
    one.add_episodes(*episodes(4))
    b1 = one.sample(500)
    assert np.array_equal(b1.next_obs[:, 1], b1.t + 1) and np.allclose(b1.discount, gamma)
    with pytest.raises(ValueError):
        make_buffer(n_step=0)


def test_constructor_arguments_are_keyword_only():
    """Capacity, episode length and the three sizes are adjacent ints: no positional calls."""
    with pytest.raises(TypeError):
        EpisodeReplayBuffer(8 * T, T, OBS, G, A, toy_goal_reward)
    buf = make_buffer(capacity_episodes=3)
    assert (buf.n_slots, buf.T, buf.obs.shape[2], buf.goal.shape[1], buf.actions.shape[2]) == (3, T, OBS, G, A)

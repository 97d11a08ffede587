"""core/normalizer.py: running mean / std of observations and goals, by value (HER baselines' rule)."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from gargaml_learner.core.normalizer import GoalObsNormalizer, RunningNormalizer


def test_mean_and_std_are_the_running_statistics_of_every_update():
    rng = np.random.default_rng(0)
    a, b = rng.normal(3.0, 2.0, (40, 3)), rng.normal(-1.0, 0.5, (2, 5, 3))  # any leading shape
    norm = RunningNormalizer(3)
    norm.update(a)
    norm.update(b)
    data = np.concatenate([a, b.reshape(-1, 3)])
    np.testing.assert_allclose(norm.mean.numpy(), data.mean(0), rtol=1e-6)
    np.testing.assert_allclose(norm.std.numpy(), data.std(0), rtol=1e-5)
    assert norm.count == 50


def test_normalize_is_clipped_standardisation_with_an_std_floor():
    norm = RunningNormalizer(2, eps=0.01, clip=5.0, clip_obs=200.0)
    norm.update(np.array([[1.0, 7.0], [3.0, 7.0]]))   # mean (2, 7); std (1, 0 -> eps)
    x = torch.tensor([[4.0, 7.005], [2.0, 6.0], [-1e6, 7.0]])
    out = norm.normalize(x)
    torch.testing.assert_close(out[0], torch.tensor([2.0, 0.5]), rtol=1e-4, atol=1e-4)  # (4 - 2) / 1, 0.005 / 0.01
    torch.testing.assert_close(out[1], torch.tensor([0.0, -5.0]))      # -1 / 0.01 = -100, clipped to -5
    torch.testing.assert_close(out[2], torch.tensor([-5.0, 0.0]))      # clip_obs, then clip
    assert out.dtype == torch.float32


def test_inputs_are_clipped_to_clip_obs_before_the_statistics():
    norm = RunningNormalizer(1, clip_obs=10.0)
    norm.update(np.array([[1e9], [0.0]]))  # counted as 10 and 0
    assert float(norm.mean) == pytest.approx(5.0)
    assert float(norm.std) == pytest.approx(5.0)


def test_disabled_normalizer_is_the_identity():
    norm = RunningNormalizer(2, enabled=False)
    norm.update(np.array([[100.0, -3.0], [300.0, 1.0]]))
    x = torch.tensor([[1e3, -1e3]])
    assert torch.equal(norm.normalize(x), x)


def test_inputs_normalise_the_observation_and_the_goal_each_by_its_own_statistics():
    """[norm_obs(obs), norm_goal(goal)]: a network input built from the raw observation (only
    the goal normalised) would see values ~100x off on Fetch's object positions."""
    rng = np.random.default_rng(1)
    obs, goals = rng.normal(10.0, 4.0, (64, 5)), rng.normal(-2.0, 0.1, (64, 3))
    norm = GoalObsNormalizer(5, 3)
    norm.update(obs, goals)
    o, g = torch.tensor(obs[:4], dtype=torch.float32), torch.tensor(goals[:4], dtype=torch.float32)
    x = norm.inputs(o, g)
    assert x.shape == (4, 8)
    expected_obs = np.clip((obs[:4] - obs.mean(0)) / obs.std(0), -5, 5)
    expected_goal = np.clip((goals[:4] - goals.mean(0)) / goals.std(0), -5, 5)
    np.testing.assert_allclose(x[:, :5].numpy(), expected_obs, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(x[:, 5:].numpy(), expected_goal, rtol=1e-4, atol=1e-5)


def test_state_dict_round_trip_restores_the_statistics():
    rng = np.random.default_rng(2)
    norm = GoalObsNormalizer(4, 3)
    norm.update(rng.normal(size=(20, 4)), rng.normal(size=(20, 3)))
    other = GoalObsNormalizer(4, 3)
    other.load_state_dict(norm.state_dict())
    x, g = torch.randn(6, 4), torch.randn(6, 3)
    assert torch.equal(other.inputs(x, g), norm.inputs(x, g))
    with pytest.raises(ValueError, match="size mismatch"):
        GoalObsNormalizer(5, 3).load_state_dict(norm.state_dict())

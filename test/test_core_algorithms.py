"""core/algorithms.py (and the actor's act): which task MTL trains on, what the normaliser sees,
what the acting policy computes."""
from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
import torch

from gargaml_learner.core.algorithms import MTL, SacHer
from gargaml_learner.core.config import load_config
from gargaml_learner.core.episodes import CollectedEpisodes
from gargaml_learner.core.networks import SquashedGaussianActor
from toy_env import toy_goal_reward

torch.set_num_threads(1)
OBS, G, A = 7, 3, 4
SMALL = ["hidden_sizes=[16, 16]", "buffer_size=500", "max_episode_steps=10"]


def make(cls, *extra, seed=0):
    cfg = load_config(None, [*SMALL, *extra])
    torch.manual_seed(seed)
    return cls(cfg, OBS, G, A, toy_goal_reward, np.random.default_rng(seed))


def test_mtl_draws_each_epoch_task_uniformly_from_the_train_tasks():
    tasks = ["PointReach", "PointSlow", "PointFar"]
    mtl = make(MTL, "algorithm=mtl", f"train_tasks=[{', '.join(tasks)}]")
    draws = Counter(mtl.epoch_task() for _ in range(600))
    assert set(draws) == set(tasks), draws
    assert all(150 <= n <= 250 for n in draws.values()), draws  # 200 each, +-5 sigma
    # and drawn from the run's generator: the same seed, the same sequence (exact resume)
    a, b = make(MTL, "algorithm=mtl", f"train_tasks=[{', '.join(tasks)}]", seed=3), \
        make(MTL, "algorithm=mtl", f"train_tasks=[{', '.join(tasks)}]", seed=3)
    assert [a.epoch_task() for _ in range(20)] == [b.epoch_task() for _ in range(20)]


def test_sac_her_trains_on_its_task():
    assert make(SacHer, "task=PointSlow", "train_tasks=[PointReach]").epoch_task() == "PointSlow"


def episodes(n=3, T=10, seed=0):
    rng = np.random.default_rng(seed)
    obs = rng.normal(50.0, 10.0, (n, T + 1, OBS)).astype(np.float32)   # far from 0 / 1: must be normalised
    ag = rng.normal(-4.0, 0.5, (n, T + 1, G)).astype(np.float32)
    goal = rng.normal(-4.0, 0.5, (n, G)).astype(np.float32)
    actions = rng.uniform(-1, 1, (n, T, A)).astype(np.float32)
    return CollectedEpisodes(task="PointReach", phase="train", goal_split="all", obs=obs, ag=ag, goal=goal,
                             actions=actions, rewards=np.zeros((n, T), np.float32), success=np.zeros(n, bool),
                             lengths=np.full(n, T))


def test_stored_episodes_update_the_observation_and_the_goal_statistics():
    algo = make(SacHer)
    eps = episodes()
    algo.store(algo.buffer_for("PointReach"), eps)
    obs = eps.obs.reshape(-1, OBS)
    goals = np.concatenate([eps.ag, eps.goal[:, None]], axis=1).reshape(-1, G)
    np.testing.assert_allclose(algo.normalizer.obs.mean.numpy(), obs.mean(0), rtol=1e-5)
    np.testing.assert_allclose(algo.normalizer.obs.std.numpy(), obs.std(0), rtol=1e-4)
    np.testing.assert_allclose(algo.normalizer.goal.mean.numpy(), goals.mean(0), rtol=1e-5)


def test_the_policy_acts_on_the_normalised_observation_and_goal():
    """policy(obs, goal) = tanh(mean(actor([norm_obs(obs), norm_goal(goal)]))) when deterministic."""
    algo = make(SacHer)
    algo.store(algo.buffer_for("PointReach"), episodes())
    eps = episodes(seed=1)
    obs, goal = eps.obs[:, 0], eps.goal
    a = algo.policy(deterministic=True)(obs, goal)
    o, g = torch.as_tensor(obs), torch.as_tensor(goal)
    norm = algo.normalizer
    x = torch.cat([(o - norm.obs.mean) / norm.obs.std, (g - norm.goal.mean) / norm.goal.std], -1).clamp(-5, 5)
    with torch.no_grad():
        expected = torch.tanh(algo.sac.actor(x)[0])
    np.testing.assert_allclose(a, expected.numpy(), rtol=1e-5, atol=1e-6)


def test_deterministic_action_is_the_squashed_mean():
    """act(x, deterministic=True) = tanh(mean): in (-1, 1) however large the mean (the simulator
    clips actions to [-1, 1], which would hide a missing tanh)."""
    torch.manual_seed(0)
    actor = SquashedGaussianActor(OBS + G, A, (16, 16))
    with torch.no_grad():
        actor.head.bias[:A] = torch.tensor([3.0, -2.0, 0.7, 0.0])  # means beyond [-1, 1]
    x = torch.randn(8, OBS + G, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        mean = actor(x)[0]
        a = actor.act(x, deterministic=True)
    assert float(mean.abs().max()) > 1.5
    torch.testing.assert_close(a, torch.tanh(mean))
    assert float(a.abs().max()) < 1.0
    # the stochastic action too stays in (-1, 1), and differs from the deterministic one
    with torch.no_grad():
        s = actor.act(x)
    assert float(s.abs().max()) <= 1.0 and not torch.equal(s, a)


@pytest.mark.parametrize("random_eps", [0.0, 1.0])
def test_deterministic_policy_takes_no_random_actions(random_eps):
    algo = make(SacHer, f"random_eps={random_eps}")
    eps = episodes()
    act = algo.policy(deterministic=True)
    a1, a2 = act(eps.obs[:, 0], eps.goal), act(eps.obs[:, 0], eps.goal)
    np.testing.assert_array_equal(a1, a2)

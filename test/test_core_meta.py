"""GARGAML meta-gradient of the critics' initial parameters.

second-order == central finite differences == explicit autograd loop with create_graph;
first-order == mean gradient at the adapted parameters; vmap over tasks == python loop;
the meta-update changes the critics only (no meta-step for the actor).
"""
from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from gargaml_learner.core.gargaml import TDData, inner_adapt_critic, meta_gradient, meta_objective
from gargaml_learner.core.networks import TwinQ
from gargaml_learner.core.sac import critic_td_loss

torch.set_num_threads(1)
N_TASKS, K, B, BM, IN, A, LR = 3, 4, 16, 12, 5, 2, 0.05


@pytest.fixture
def problem():
    torch.manual_seed(0)
    critic = TwinQ(IN, A, (8,)).double()
    params = {k: v.detach().clone() for k, v in critic.named_parameters()}
    g = torch.Generator().manual_seed(1)
    d = dict(dtype=torch.float64, generator=g)
    inner = TDData(torch.randn(N_TASKS, K, B, IN, **d), torch.randn(N_TASKS, K, B, A, **d),
                   torch.randn(N_TASKS, K, B, **d))
    meta = TDData(torch.randn(N_TASKS, BM, IN, **d), torch.randn(N_TASKS, BM, A, **d), torch.randn(N_TASKS, BM, **d))
    return critic, params, inner, meta


def autograd_reference(critic, params, inner, meta, second_order):
    """Explicit MAML: inner SGD loop with torch.autograd.grad(create_graph=second_order)."""
    theta = {k: v.clone().requires_grad_(True) for k, v in params.items()}
    total = 0.0
    for i in range(N_TASKS):
        p = dict(theta)
        for j in range(K):
            loss = critic_td_loss(critic, p, inner.x[i, j], inner.action[i, j], inner.y[i, j])
            grads = torch.autograd.grad(loss, list(p.values()), create_graph=second_order)
            p = {k: v - LR * gk for (k, v), gk in zip(p.items(), grads)}
        if not second_order:  # first order: gradient at the adapted params, d theta_i / d theta = I
            p = {k: theta[k] + (v - theta[k]).detach() for k, v in p.items()}
        total = total + critic_td_loss(critic, p, meta.x[i], meta.action[i], meta.y[i])
    grads = torch.autograd.grad(total / N_TASKS, list(theta.values()))
    return dict(zip(theta, grads))


def flat(g):
    return torch.cat([v.reshape(-1) for v in g.values()])


def test_second_order_equals_autograd_loop_and_finite_differences(problem):
    critic, params, inner, meta = problem
    g, loss = meta_gradient(critic, params, inner, meta, LR, second_order=True)
    ref = autograd_reference(critic, params, inner, meta, second_order=True)
    torch.testing.assert_close(flat(g), flat(ref), rtol=1e-9, atol=1e-11)
    torch.testing.assert_close(loss, meta_objective(critic, params, inner, meta, LR))
    # central finite differences along random directions
    f = lambda p: float(meta_objective(critic, p, inner, meta, LR))  # noqa: E731
    rng = torch.Generator().manual_seed(3)
    for _ in range(3):
        v = {k: torch.randn(t.shape, dtype=t.dtype, generator=rng) for k, t in params.items()}
        eps = 1e-6
        fd = (f({k: params[k] + eps * v[k] for k in params}) - f({k: params[k] - eps * v[k] for k in params})) / (2 * eps)
        assert float((flat(g) * flat(v)).sum()) == pytest.approx(fd, rel=1e-5, abs=1e-8)


def test_first_order_equals_gradient_at_adapted_params(problem):
    critic, params, inner, meta = problem
    g, _ = meta_gradient(critic, params, inner, meta, LR, second_order=False)
    ref = autograd_reference(critic, params, inner, meta, second_order=False)
    torch.testing.assert_close(flat(g), flat(ref), rtol=1e-9, atol=1e-11)
    # directly: mean over tasks of grad L(theta_i) at theta_i = inner_adapt_critic(theta)
    direct = []
    for i in range(N_TASKS):
        adapted = inner_adapt_critic(critic, params, TDData(inner.x[i], inner.action[i], inner.y[i]), LR)
        adapted = {k: v.detach().requires_grad_(True) for k, v in adapted.items()}
        loss = critic_td_loss(critic, adapted, meta.x[i], meta.action[i], meta.y[i])
        direct.append(flat(dict(zip(adapted, torch.autograd.grad(loss, list(adapted.values()))))))
    torch.testing.assert_close(flat(g), torch.stack(direct).mean(0))
    # and it differs from the second-order gradient (the inner Hessian terms matter)
    g2, _ = meta_gradient(critic, params, inner, meta, LR, second_order=True)
    assert not torch.allclose(flat(g), flat(g2))


@pytest.mark.parametrize("second_order", [False, True])
def test_vmap_over_tasks_equals_python_loop(problem, second_order):
    critic, params, inner, meta = problem
    gv, lv = meta_gradient(critic, params, inner, meta, LR, second_order, vmap_tasks=True)
    gl, ll = meta_gradient(critic, params, inner, meta, LR, second_order, vmap_tasks=False)
    torch.testing.assert_close(flat(gv), flat(gl))
    torch.testing.assert_close(lv, ll)


def test_meta_update_steps_the_critics_only():
    from gargaml_learner.core.config import load_config
    from gargaml_learner.core.gargaml import Gargaml
    from gargaml_learner.core.toy_env import toy_goal_reward
    cfg = load_config(None, ["algorithm=gargaml", "train_tasks=[PointReach, PointSlow]", "hidden_sizes=[16, 16]"])
    torch.manual_seed(0)
    algo = Gargaml(cfg, 6, 3, 4, toy_goal_reward, np.random.default_rng(0))
    actor0 = copy.deepcopy(algo.sac.actor.state_dict())
    critic0 = copy.deepcopy(algo.sac.critic.state_dict())
    target0 = copy.deepcopy(algo.sac.critic_target.state_dict())
    g = torch.Generator().manual_seed(0)
    inner = TDData(torch.randn(2, 3, 8, 9, generator=g), torch.rand(2, 3, 8, 4, generator=g),
                   torch.rand(2, 3, 8, generator=g))
    meta = TDData(torch.randn(2, 8, 9, generator=g), torch.rand(2, 8, 4, generator=g), torch.rand(2, 8, generator=g))
    stats = algo.meta_update_critic(inner, meta)
    assert float(stats["meta_grad_norm"]) > 0
    for k, v in algo.sac.actor.state_dict().items():
        assert torch.equal(v, actor0[k]), f"actor parameter {k} changed by the meta-update"
    assert any(not torch.equal(v, critic0[k]) for k, v in algo.sac.critic.state_dict().items())
    # targets Polyak-follow the meta-updated critics at the rate of inner_updates SAC steps
    rate = 1 - (1 - cfg.tau) ** cfg.inner_updates
    for k, v in algo.sac.critic_target.state_dict().items():
        torch.testing.assert_close(v, (1 - rate) * target0[k] + rate * algo.sac.critic.state_dict()[k])
    assert all(p.grad is None for p in algo.sac.actor.parameters())


def test_meta_gradient_is_clipped():
    from gargaml_learner.core.config import load_config
    from gargaml_learner.core.gargaml import Gargaml
    from gargaml_learner.core.toy_env import toy_goal_reward
    cfg = load_config(None, ["algorithm=gargaml", "train_tasks=[PointReach]", "hidden_sizes=[16]",
                             "meta_grad_clip=1e-3", "meta_lr=1.0"])
    algo = Gargaml(cfg, 6, 3, 4, toy_goal_reward, np.random.default_rng(0))
    seen = {}
    orig = algo.meta_critic_opt.step

    def spy():
        seen["norm"] = float(torch.cat([p.grad.reshape(-1) for p in algo.sac.critic.parameters()]).norm())
        orig()
    algo.meta_critic_opt.step = spy
    g = torch.Generator().manual_seed(0)
    inner = TDData(torch.randn(1, 2, 8, 9, generator=g), torch.rand(1, 2, 8, 4, generator=g),
                   100 * torch.ones(1, 2, 8))
    meta = TDData(torch.randn(1, 8, 9, generator=g), torch.rand(1, 8, 4, generator=g), 100 * torch.ones(1, 8))
    stats = algo.meta_update_critic(inner, meta)
    assert float(stats["meta_grad_norm"]) > 1.0       # reported: the norm before clipping
    assert seen["norm"] == pytest.approx(1e-3, rel=1e-3)


def test_inner_adapt_adapts_task_copies_and_leaves_the_initial_params():
    from gargaml_learner.core.config import load_config
    from gargaml_learner.core.gargaml import Gargaml
    from gargaml_learner.core.toy_env import toy_goal_reward
    cfg = load_config(None, ["algorithm=gargaml", "train_tasks=[PointReach, PointSlow]", "hidden_sizes=[16, 16]",
                             "inner_critic_lr=0.1"])
    torch.manual_seed(0)
    algo = Gargaml(cfg, 6, 3, 4, toy_goal_reward, np.random.default_rng(0))
    critic0 = {k: v.detach().clone() for k, v in algo.sac.critic.named_parameters()}
    actor0 = copy.deepcopy(algo.sac.actor.state_dict())
    g = torch.Generator().manual_seed(0)
    inner = TDData(torch.randn(2, 3, 8, 9, generator=g), torch.rand(2, 3, 8, 4, generator=g),
                   torch.rand(2, 3, 8, generator=g))
    adapted, actors, stats = algo.inner_adapt(inner)
    assert len(adapted) == len(actors) == 2 and len(stats) == 2 * 3
    for i in range(2):
        expected = inner_adapt_critic(algo.sac.critic, critic0, TDData(inner.x[i], inner.action[i], inner.y[i]), 0.1)
        for k in critic0:
            torch.testing.assert_close(adapted[i][k], expected[k])
            assert not torch.equal(adapted[i][k], critic0[k]) or k.startswith("bias")
        assert any(not torch.equal(v, actor0[k]) for k, v in actors[i].state_dict().items())
    # the initial critics and actor are untouched by the inner loop
    for k, v in algo.sac.critic.named_parameters():
        assert torch.equal(v, critic0[k])
    for k, v in algo.sac.actor.state_dict().items():
        assert torch.equal(v, actor0[k])
    algo.transfer_actor(actors)
    for k, v in algo.sac.actor.state_dict().items():
        torch.testing.assert_close(v, (actors[0].state_dict()[k] + actors[1].state_dict()[k]) / 2)

"""GARGAML meta-gradient of the critics' initial parameters.

second-order == central finite differences == explicit autograd loop with create_graph;
first-order == mean gradient at the adapted parameters; vmap over tasks == python loop;
the meta-update changes the critics only (no meta-step for the actor); every parameter
has at most one optimiser.
"""
from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from gargaml_learner.core.gargaml import (TDData, adapt_critics, first_order_meta_gradient, inner_adapt_critic,
                                          meta_objective, second_order_meta_gradient)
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
    g, loss = second_order_meta_gradient(critic, params, inner, meta, LR)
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
    g, _ = first_order_meta_gradient(critic, adapt_critics(critic, params, inner, LR), meta)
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
    g2, _ = second_order_meta_gradient(critic, params, inner, meta, LR)
    assert not torch.allclose(flat(g), flat(g2))


def test_adapt_critics_vmapped_over_tasks_equals_a_python_loop(problem):
    critic, params, inner, _ = problem
    stacked = adapt_critics(critic, params, inner, LR)
    for i in range(N_TASKS):
        one = inner_adapt_critic(critic, params, TDData(inner.x[i], inner.action[i], inner.y[i]), LR)
        for k in params:
            torch.testing.assert_close(stacked[k][i], one[k])


def adapted_critics(algo, inner):
    """The inner loop's critic copies at the algorithm's current critics (stacked [n_tasks, ...])."""
    params = {k: v.detach() for k, v in algo.sac.critic.named_parameters()}
    return adapt_critics(algo.sac.critic, params, inner, algo.cfg.inner_critic_lr)


def test_meta_update_steps_the_critics_only():
    from gargaml_learner.core.config import load_config
    from gargaml_learner.core.gargaml import Gargaml
    from toy_env import toy_goal_reward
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
    stats = algo.meta_update_critic(inner, meta, adapted_critics(algo, inner))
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
    from toy_env import toy_goal_reward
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
    stats = algo.meta_update_critic(inner, meta, adapted_critics(algo, inner))
    assert float(stats["meta_grad_norm"]) > 1.0       # reported: the norm before clipping
    assert seen["norm"] == pytest.approx(1e-3, rel=1e-3)


def test_inner_adapt_adapts_task_copies_and_leaves_the_initial_params():
    from gargaml_learner.core.config import load_config
    from gargaml_learner.core.gargaml import Gargaml
    from toy_env import toy_goal_reward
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
    assert all(v.shape[0] == 2 for v in adapted.values()) and len(actors) == 2 and len(stats) == 2 * 3
    for i in range(2):
        expected = inner_adapt_critic(algo.sac.critic, critic0, TDData(inner.x[i], inner.action[i], inner.y[i]), 0.1)
        for k in critic0:
            torch.testing.assert_close(adapted[k][i], expected[k])
            assert not torch.equal(adapted[k][i], critic0[k]) or k.startswith("bias")
        assert any(not torch.equal(v, actor0[k]) for k, v in actors[i].state_dict().items())
    # the initial critics and actor are untouched by the inner loop
    for k, v in algo.sac.critic.named_parameters():
        assert torch.equal(v, critic0[k])
    for k, v in algo.sac.actor.state_dict().items():
        assert torch.equal(v, actor0[k])
    algo.transfer_actor(actors)
    for k, v in algo.sac.actor.state_dict().items():
        torch.testing.assert_close(v, (actors[0].state_dict()[k] + actors[1].state_dict()[k]) / 2)


def make_gargaml(*extra, obs_dim=9):
    from gargaml_learner.core.config import load_config
    from gargaml_learner.core.gargaml import Gargaml
    from toy_env import toy_goal_reward
    cfg = load_config(None, ["algorithm=gargaml", "train_tasks=[PointReach, PointSlow]", "hidden_sizes=[16, 16]",
                             *extra])
    torch.manual_seed(0)
    return Gargaml(cfg, obs_dim, 3, 4, toy_goal_reward, np.random.default_rng(0))


@pytest.mark.parametrize("second_order", [False, True])
def test_meta_step_lowers_the_post_adaptation_td_loss(second_order):
    """The meta-update is a descent step: with a small meta_lr, the post-adaptation TD loss
    mean_i L(theta_i(theta), meta_i) of the updated initial critics is lower on the same data."""
    algo = make_gargaml("meta_lr=1e-4", "inner_critic_lr=0.01", f"second_order={str(second_order).lower()}")
    assert algo.cfg.second_order is second_order
    critic, lr = algo.sac.critic, algo.cfg.inner_critic_lr
    g = torch.Generator().manual_seed(0)
    inner = TDData(torch.randn(2, 3, 32, 12, generator=g), torch.rand(2, 3, 32, 4, generator=g) * 2 - 1,
                   3 * torch.rand(2, 3, 32, generator=g))
    meta = TDData(torch.randn(2, 32, 12, generator=g), torch.rand(2, 32, 4, generator=g) * 2 - 1,
                  3 * torch.rand(2, 32, generator=g))

    def objective():
        with torch.no_grad():
            return float(meta_objective(critic, {k: v.detach() for k, v in critic.named_parameters()},
                                        inner, meta, lr))

    before = objective()
    stats = algo.meta_update_critic(inner, meta, adapted_critics(algo, inner))
    assert float(stats["meta_loss"]) == pytest.approx(before, rel=1e-5)
    after = objective()
    assert after < before
    # a second step keeps descending
    algo.meta_update_critic(inner, meta, adapted_critics(algo, inner))
    assert objective() < after


def fill_tagged(buffer, tag, task_code, n=3, T=50):
    """Episodes whose obs[..., 0] is the buffer tag and obs[..., 1] the task code."""
    obs = np.zeros((n, T + 1, 9), np.float32)
    obs[..., 0], obs[..., 1] = tag, task_code
    ag = np.random.default_rng(0).uniform(-0.1, 0.1, (n, T + 1, 3)).astype(np.float32)
    buffer.add_episodes(obs, ag, ag[:, -1], np.zeros((n, T, 4), np.float32))


def test_meta_batch_is_drawn_from_the_post_adaptation_buffers():
    """Algorithm 1: the inner loop adapts on R_i, the meta-update evaluates the adapted critics on
    R_meta_i (the post-adaptation episodes), falling back to R_i only where R_meta_i is empty."""
    algo = make_gargaml("inner_updates=2", "batch_size=16", "meta_batch_size=8")
    assert algo.cfg.max_episode_steps == 50
    codes = {"PointReach": 0.5, "PointSlow": -0.5}
    for task, code in codes.items():
        fill_tagged(algo.buffer_for(task), 1.0, code)          # R_i: tag +1
        fill_tagged(algo.meta_buffer_for(task), -1.0, code)    # R_meta_i: tag -1
    seen, orig = [], algo.meta_update_critic

    def spy(inner, meta, adapted):  # records the data of each meta-update
        seen.append((inner, meta))
        return orig(inner, meta, adapted)
    algo.meta_update_critic = spy
    tasks = ["PointReach", "PointSlow"]
    algo.meta_iteration(tasks)
    inner, meta = seen[-1]
    assert inner.x.shape[:3] == (2, 2, 16) and meta.x.shape[:2] == (2, 8)
    for i, task in enumerate(tasks):  # unnormalised inputs (normaliser never updated): x[..., :2] = obs[:2]
        assert torch.all(inner.x[i, ..., 0] == 1.0) and torch.all(inner.x[i, ..., 1] == codes[task])
        assert torch.all(meta.x[i, :, 0] == -1.0) and torch.all(meta.x[i, :, 1] == codes[task])
    # a task without post-adaptation data: its meta batch comes from R_i
    algo.buffers["meta/PointSlow"] = algo.make_buffer()
    algo.meta_iteration(tasks)
    _, meta = seen[-1]
    assert torch.all(meta.x[0, :, 0] == -1.0) and torch.all(meta.x[1, :, 0] == 1.0)


def test_post_adaptation_rollouts_act_with_the_adapted_actors(tmp_path):
    """train_epoch: episodes of phase 'meta' (stored in R_meta_i) are collected with pi_phi_i, the
    actor adapted to task i, not with the meta actor pi_phi; phase 'train' episodes use pi_phi."""
    from gargaml_learner.core import Trainer, load_config
    from toy_env import PointMassVecEnv, toy_goal_reward
    cfg = load_config("fast", ["algorithm=gargaml", "task=PointReach", "train_tasks=[PointReach, PointSlow]",
                               "eval_task=PointReach", "max_episode_steps=5", "episodes_per_epoch=4",
                               "batch_size=16", "meta_batch_size=8", "inner_updates=2", "hidden_sizes=[16, 16]",
                               "inner_actor_lr=0.05", "eval_episodes=0", "progress=false", "buffer_size=500"])
    t = Trainer(cfg, PointMassVecEnv(2, max_episode_steps=5), run_dir=None, reward_fn=toy_goal_reward)
    algo = t.algo
    g = np.random.default_rng(0)
    probe_obs, probe_goal = g.normal(size=(8, t.obs_dim)), g.normal(size=(8, 3)) * 0.1

    def act(policy):  # the policy's (stochastic) actions on a probe batch, with a fixed noise draw
        rng_state = algo.rng.bit_generator.state  # (any exploration noise drawn from algo.rng)
        with torch.random.fork_rng():
            torch.manual_seed(123)
            a = policy(probe_obs, probe_goal)
        algo.rng.bit_generator.state = rng_state
        return a

    state = {}
    orig_sample_tasks, orig_inner_adapt, orig_collect = algo.sample_tasks, algo.inner_adapt, t.collector.collect

    def sample_tasks():
        state["tasks"] = orig_sample_tasks()
        return state["tasks"]

    def inner_adapt(inner, tasks=None):
        out = orig_inner_adapt(inner, tasks)
        state["actors"] = out[1]
        return out

    checked = []

    def collect(task, goal_split, n, policy, phase="train"):
        got = act(policy)
        meta_actor = act(algo.policy())
        if phase == "meta":
            adapted = act(algo.policy(state["actors"][state["tasks"].index(task)]))
            assert not np.allclose(adapted, meta_actor)  # the adaptation changed the policy
            np.testing.assert_array_equal(got, adapted)
        else:
            np.testing.assert_array_equal(got, meta_actor)
        checked.append(phase)
        return orig_collect(task, goal_split, n, policy, phase)

    algo.sample_tasks, algo.inner_adapt, t.collector.collect = sample_tasks, inner_adapt, collect
    row = algo.train_epoch(t.collector)
    assert checked.count("meta") == 2 * cfg.cycles and checked.count("train") == 2 * cfg.cycles
    assert np.isfinite(row["post_adapt_success"])
    assert all(len(algo.meta_buffer_for(task)) > 0 for task in cfg.train_tasks)


def optimised_parameters(algo) -> dict[int, list[str]]:
    """id(parameter) -> names of the optimisers that step it (SAC's and the algorithm's own)."""
    owners: dict[int, list[str]] = {}
    for holder in (algo, algo.sac):
        for name, opt in vars(holder).items():
            if isinstance(opt, torch.optim.Optimizer):
                for group in opt.param_groups:
                    for p in group["params"]:
                        owners.setdefault(id(p), []).append(name)
    return owners


@pytest.mark.parametrize("algorithm", ["sac_her", "gargaml"])
def test_each_parameter_has_one_optimiser(algorithm):
    """SAC+HER: SAC's optimisers step actor, critics and temperature. GARGAML: the meta-update
    steps the critics, alpha_opt the temperature, nothing the initial actor (it is the mean of
    the adapted copies, appendix F); SAC's own optimisers do not exist (not checkpointed either)."""
    from gargaml_learner.core import load_config, make_algorithm
    from toy_env import toy_goal_reward
    cfg = load_config(None, [f"algorithm={algorithm}", "train_tasks=[PointReach, PointSlow]", "hidden_sizes=[16]"])
    algo = make_algorithm(cfg, 6, 3, 4, toy_goal_reward, np.random.default_rng(0))
    owners = optimised_parameters(algo)
    assert all(len(names) == 1 for names in owners.values()), owners
    critic = [owners.get(id(p)) for p in algo.sac.critic.parameters()]
    actor = [owners.get(id(p)) for p in algo.sac.actor.parameters()]
    if algorithm == "sac_her":
        assert critic == [["critic_opt"]] * len(critic) and actor == [["actor_opt"]] * len(actor)
        assert owners[id(algo.sac.log_alpha)] == ["actor_opt"]
        assert "actor_opt" in algo.state_dict()["sac"]
    else:
        assert critic == [["meta_critic_opt"]] * len(critic) and actor == [None] * len(actor)
        assert owners[id(algo.sac.log_alpha)] == ["alpha_opt"]
        assert not {"actor_opt", "critic_opt"} & set(algo.state_dict()["sac"])
        with pytest.raises(RuntimeError, match="optimisers=False"):
            algo.sac.update({})


def test_task_and_meta_source_draws_half_of_the_meta_batch_from_each_buffer():
    """meta_batch_source=task_and_meta: the first half of each task's meta batch from R_meta_i,
    the second from R_i, every row of the task's own buffers."""
    algo = make_gargaml("inner_updates=1", "batch_size=16", "meta_batch_size=10", "meta_batch_source=task_and_meta")
    codes = {"PointReach": 0.5, "PointSlow": -0.5}
    for task, code in codes.items():
        fill_tagged(algo.buffer_for(task), 1.0, code)
        fill_tagged(algo.meta_buffer_for(task), -1.0, code)
    tasks = list(codes)
    meta = algo.meta_td_data(tasks, [algo.sac.actor] * 2)
    assert meta.x.shape[:2] == (2, 10) and meta.y.shape == (2, 10)
    for i, task in enumerate(tasks):
        assert torch.all(meta.x[i, :5, 0] == -1.0) and torch.all(meta.x[i, 5:, 0] == 1.0)
        assert torch.all(meta.x[i, :, 1] == codes[task])
    with pytest.raises(Exception, match="meta_batch_source"):
        make_gargaml("meta_batch_source=R_i")


def test_inner_grad_clip_bounds_each_inner_step():
    """inner_grad_clip: every inner SGD step moves theta by at most lr * max_norm; below the
    norm the step is the plain one."""
    from gargaml_learner.core.gargaml import inner_adapt_critic
    from gargaml_learner.core.networks import TwinQ
    torch.manual_seed(0)
    critic = TwinQ(8, 4, (16, 16))
    params = {k: v.detach() for k, v in critic.named_parameters()}
    g = torch.Generator().manual_seed(1)
    data = TDData(torch.randn(1, 32, 8, generator=g), torch.rand(1, 32, 4, generator=g), 100 * torch.ones(1, 32))

    def step_norm(max_norm):
        new = inner_adapt_critic(critic, params, data, 0.1, max_norm)
        return float(torch.sqrt(sum(((new[k] - params[k]) ** 2).sum() for k in params)))
    plain = step_norm(None)
    assert plain > 0.1 * 5.0                         # a TD error of ~100: a large plain step
    assert step_norm(5.0) == pytest.approx(0.1 * 5.0, rel=1e-4)
    assert step_norm(1e6) == pytest.approx(plain, rel=1e-6)
    with pytest.raises(Exception, match="inner_grad_clip"):
        make_gargaml("inner_grad_clip=0")


def test_actor_copies_restart_from_phi_and_keep_their_adam_moments():
    """Each meta-iteration's phi_i starts at the current initial actor phi (not where the task's
    copy ended last time); its inner Adam's moments carry over from one meta-iteration to the next."""
    algo = make_gargaml()
    g = torch.Generator().manual_seed(0)
    inner = TDData(torch.randn(2, 3, 8, 12, generator=g), torch.rand(2, 3, 8, 4, generator=g),
                   torch.rand(2, 3, 8, generator=g))
    _, actors, _ = algo.inner_adapt(inner, ["PointReach", "PointSlow"])
    algo.transfer_actor(actors)
    with torch.no_grad():
        for p in algo.sac.actor.parameters():
            p.add_(0.5)
    phi = copy.deepcopy(algo.sac.actor.state_dict())
    actor_i, opt = algo._actor_copy("PointSlow")
    for k, v in actor_i.state_dict().items():
        assert torch.equal(v, phi[k]), k
    assert actor_i is not algo.sac.actor
    steps = {float(s["step"]) for s in opt.state.values()}
    assert steps == {3.0}, steps                       # the 3 inner steps of the first meta-iteration
    # and a checkpoint round trip keeps them
    other = make_gargaml()
    other.load_state_dict(algo.state_dict(include_buffers=False))
    assert {float(s["step"]) for s in other._actor_copy("PointSlow")[1].state.values()} == {3.0}


def test_bfloat16_meta_iteration_agrees_with_float32():
    """precision: bfloat16 runs the GARGAML matmuls under autocast (not bitwise the float32
    result), and its inner adaptation and meta-gradient agree with float32's to bf16 accuracy."""
    runs = {}
    for precision in ("float32", "bfloat16"):
        algo = make_gargaml(f"precision={precision}", "hidden_sizes=[64, 64]", "inner_critic_lr=0.05")
        g = torch.Generator().manual_seed(0)
        inner = TDData(torch.randn(2, 1, 256, 12, generator=g), torch.rand(2, 1, 256, 4, generator=g) * 2 - 1,
                       -3 * torch.rand(2, 1, 256, generator=g))
        meta = TDData(torch.randn(2, 256, 12, generator=g), torch.rand(2, 256, 4, generator=g) * 2 - 1,
                      -3 * torch.rand(2, 256, generator=g))
        adapted, actors, _ = algo.inner_adapt(inner, ["PointReach", "PointSlow"])
        with algo.autocast():
            grads, loss = first_order_meta_gradient(algo.sac.critic, adapted, meta)
        runs[precision] = (adapted, grads, float(loss), actors[0].state_dict())
    (a32, g32, l32, act32), (a16, g16, l16, act16) = runs["float32"], runs["bfloat16"]
    assert not all(torch.equal(g32[k], g16[k]) for k in g32)        # autocast did run in bf16
    assert all(a.dtype == torch.float32 for a in a16.values()) and all(v.dtype == torch.float32 for v in g16.values())
    assert abs(l16 - l32) <= 0.02 * abs(l32)
    for k in g32:
        cos = torch.nn.functional.cosine_similarity(g32[k].flatten(), g16[k].flatten(), dim=0)
        assert cos > 0.99, (k, float(cos))
        torch.testing.assert_close(a16[k], a32[k], rtol=0.0, atol=2e-3)
    for k in act32:
        torch.testing.assert_close(act16[k], act32[k], rtol=0.0, atol=2e-3)


def _gargaml_epoch(update: str, *extra: str):
    """One GARGAML epoch on the toy tasks with the given SAC update path; the trainer after it."""
    from gargaml_learner.core import Trainer, load_config
    from toy_env import PointMassVecEnv, toy_goal_reward
    cfg = load_config("fast", ["algorithm=gargaml", "task=PointReach", "train_tasks=[PointReach, PointSlow]",
                               "eval_task=PointReach", "max_episode_steps=5", "episodes_per_epoch=4",
                               "batch_size=16", "meta_batch_size=8", "inner_updates=2", "meta_iterations=3",
                               "hidden_sizes=[16, 16]", "inner_critic_lr=0.05", "inner_grad_clip=0.5",
                               "eval_episodes=0", "progress=false", "buffer_size=500", "epochs=1",
                               "meta_batch_source=task_and_meta", "clip_return=true", f"sac_update={update}",
                               *extra])
    torch.manual_seed(0)
    t = Trainer(cfg, PointMassVecEnv(2, max_episode_steps=5), run_dir=None, reward_fn=toy_goal_reward)
    t.train_epoch()
    return t


@pytest.mark.parametrize("extra", [(), ("second_order=true",), ("learn_alpha=false",)])
def test_manual_gargaml_steps_equal_autograd_in_float32(extra):
    """sac_update manual: GARGAML's TD targets, inner critic SGD steps (clipped), inner actor and
    temperature Adam steps and first-order meta-gradient go through SAC+HER's hand-derived
    gradients (sac_manual.py), and give the autograd / torch.func path's parameters to rounding."""
    ref, manual = _gargaml_epoch("autograd", *extra), _gargaml_epoch("manual", *extra)
    assert manual.algo.manual and not ref.algo.manual
    for (name, p_ref), p_manual in zip(ref.algo.sac.critic.named_parameters(), manual.algo.sac.critic.parameters()):
        assert not torch.equal(p_ref, ref.algo.sac.critic_target.state_dict()[name])  # the critics did move
        torch.testing.assert_close(p_manual, p_ref, rtol=1e-4, atol=1e-5)
    for p_ref, p_manual in zip(ref.algo.sac.actor.parameters(), manual.algo.sac.actor.parameters()):
        torch.testing.assert_close(p_manual, p_ref, rtol=1e-4, atol=1e-5)
    torch.testing.assert_close(manual.algo.sac.log_alpha, ref.algo.sac.log_alpha, rtol=1e-5, atol=1e-6)
    row_ref, row_manual = ref.history[-1], manual.history[-1]
    for key in ("critic_loss", "actor_loss", "meta_loss", "meta_grad_norm", "entropy"):
        assert row_manual[key] == pytest.approx(row_ref[key], rel=1e-4, abs=1e-5), key


def test_execution_records_the_update_path_and_resolved_precision():
    """What ran, for run.yaml: the precision `auto` resolved to on this CPU and the update path,
    the same keys for every algorithm (GARGAML adds its meta-gradient)."""
    from gargaml_learner.core.sac import resolve_precision
    algo = make_gargaml("precision=auto", "sac_update=manual")
    assert algo.execution() == {"precision": resolve_precision("auto"), "sac_update": "manual",
                                "meta_gradient": "first-order"}


@pytest.mark.slow
def test_compiled_gargaml_steps_equal_autograd_in_float32():
    """sac_update compiled: the same gradient functions through torch.compile (inductor reorders
    float sums: a looser tolerance than eager)."""
    ref, compiled = _gargaml_epoch("autograd"), _gargaml_epoch("compiled")
    for p_ref, p_compiled in zip(ref.algo.sac.critic.parameters(), compiled.algo.sac.critic.parameters()):
        torch.testing.assert_close(p_compiled, p_ref, rtol=1e-4, atol=1e-5)
    for p_ref, p_compiled in zip(ref.algo.sac.actor.parameters(), compiled.algo.sac.actor.parameters()):
        torch.testing.assert_close(p_compiled, p_ref, rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("update", ["autograd", "manual"])
def test_inner_step_off_makes_the_meta_gradient_the_plain_td_gradient(update):
    """inner_critic_lr=0 (the meta-step ablation): every theta_i is theta, so the first-order
    meta-gradient is the TD-loss gradient of the initial critics on the meta batch; a negative
    rate is refused."""
    from gargaml_learner.core.config import ConfigError, load_config
    algo = make_gargaml("inner_critic_lr=0", f"sac_update={update}")
    g = torch.Generator().manual_seed(0)
    inner = TDData(torch.randn(2, 1, 16, 12, generator=g), torch.rand(2, 1, 16, 4, generator=g),
                   torch.rand(2, 1, 16, generator=g))
    meta = TDData(torch.randn(2, 16, 12, generator=g), torch.rand(2, 16, 4, generator=g), torch.rand(2, 16, generator=g))
    adapted, _, _ = algo.inner_adapt(inner, ["PointReach", "PointSlow"])
    params = {k: v.detach() for k, v in algo.sac.critic.named_parameters()}
    for k, v in adapted.items():
        assert torch.equal(v[0], params[k]) and torch.equal(v[1], params[k])
    grads, _ = first_order_meta_gradient(algo.sac.critic, adapted, meta)
    plain = torch.func.grad(lambda p: torch.stack([critic_td_loss(algo.sac.critic, p, meta.x[i], meta.action[i],
                                                                  meta.y[i]) for i in range(2)]).mean())(params)
    for k in params:
        torch.testing.assert_close(grads[k], plain[k])
    with pytest.raises(ConfigError, match="inner_critic_lr must be >= 0"):
        load_config(None, ["algorithm=gargaml", "inner_critic_lr=-0.001"])


def test_meta_iteration_transfers_the_mean_of_the_adapted_actors():
    """Appendix F: after a meta-iteration the initial actor phi is the mean of the task copies
    phi_i it adapted (no meta-gradient on the actor: a first-order MAML step on phi, or keeping
    phi, leaves it elsewhere)."""
    algo = make_gargaml("inner_updates=3", "batch_size=16", "meta_batch_size=8", "inner_actor_lr=0.01")
    tasks = ["PointReach", "PointSlow"]
    for task, code in zip(tasks, (0.5, -0.5)):
        fill_tagged(algo.buffer_for(task), 1.0, code)
        fill_tagged(algo.meta_buffer_for(task), -1.0, code)
    phi0 = copy.deepcopy(algo.sac.actor.state_dict())
    algo.meta_iteration(tasks)
    copies = [algo.actor_copies[t][0].state_dict() for t in tasks]  # phi_i as the inner loop left them
    for k, v in algo.sac.actor.state_dict().items():
        assert not torch.equal(copies[0][k], copies[1][k]) or k.endswith("bias")  # the tasks adapted apart
        torch.testing.assert_close(v, (copies[0][k] + copies[1][k]) / 2, rtol=0, atol=1e-7)
    assert any(not torch.equal(v, phi0[k]) for k, v in algo.sac.actor.state_dict().items())

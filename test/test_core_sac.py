"""SAC updates: critic regression, temperature, Polyak targets, fused twin critics."""
from __future__ import annotations

import pytest
import torch

from gargaml_learner.core.networks import TwinQ
from gargaml_learner.core.normalizer import GoalObsNormalizer
from gargaml_learner.core import sac as sac_module
from gargaml_learner.core.sac import SAC, critic_td_loss, resolve_precision, td_target

torch.set_num_threads(1)
B, OBS, G, A = 128, 6, 3, 4


def make_sac(**kw):
    torch.manual_seed(0)
    return SAC(obs_dim=OBS, goal_dim=G, action_dim=A, normalizer=GoalObsNormalizer(OBS, G), hidden_sizes=(64, 64),
               **kw)


def fixed_batch(seed=0):
    g = torch.Generator().manual_seed(seed)
    return {"obs": torch.randn(B, OBS, generator=g), "goal": torch.randn(B, G, generator=g),
            "next_obs": torch.randn(B, OBS, generator=g), "action": torch.rand(B, A, generator=g) * 2 - 1,
            "reward": (torch.rand(B, generator=g) < 0.3).float()}


def test_updates_on_a_fixed_batch_lower_the_critic_loss():
    sac = make_sac(tau=0.005)
    batch = fixed_batch()
    losses = [float(sac.update(batch)["critic_loss"]) for _ in range(300)]
    assert sum(losses[-20:]) / 20 < 0.5 * sum(losses[:20]) / 20


def test_temperature_moves_towards_target_entropy():
    # high entropy policy at init (entropy >> -|A|): alpha must decrease ...
    sac = make_sac(init_alpha=1.0, alpha_lr=1e-2)
    batch = fixed_batch()
    stats = sac.update(batch)
    assert float(stats["entropy"]) > sac.target_entropy
    a0 = float(sac.alpha)
    for _ in range(20):
        sac.update(batch)
    assert float(sac.alpha) < a0
    # ... and increase when the target entropy is above the current entropy
    sac = make_sac(init_alpha=1.0, alpha_lr=1e-2, target_entropy=50.0)
    for _ in range(20):
        sac.update(batch)
    assert float(sac.alpha) > 1.0


def test_targets_move_by_tau_exactly():
    tau = 0.1
    sac = make_sac(tau=tau)
    target_before = {k: v.clone() for k, v in sac.critic_target.state_dict().items()}
    sac.update(fixed_batch())
    online = sac.critic.state_dict()
    for k, v in sac.critic_target.state_dict().items():
        torch.testing.assert_close(v, (1 - tau) * target_before[k] + tau * online[k], rtol=1e-6, atol=1e-7)
    # the actor does not touch the target; gradient-free
    assert not any(p.requires_grad for p in sac.critic_target.parameters())


def test_fused_twin_critic_matches_two_separate_mlps_and_functional_loss():
    torch.manual_seed(1)
    q = TwinQ(OBS + G, A, (32, 32))
    x, a = torch.randn(B, OBS + G), torch.rand(B, A)
    out = q(x, a)
    assert out.shape == (2, B)
    for j in range(2):
        h = torch.cat([x, a], -1)
        for i in range(3):
            h = h @ getattr(q, f"weight_{i}")[j] + getattr(q, f"bias_{i}")[j, 0]
            h = torch.relu(h) if i < 2 else h
        torch.testing.assert_close(out[j], h.squeeze(-1))
    y = torch.randn(B)
    loss = critic_td_loss(q, dict(q.named_parameters()), x, a, y)
    torch.testing.assert_close(loss, 0.5 * ((out - y) ** 2).mean(1).sum())


@pytest.mark.parametrize("update", ["autograd", "manual", pytest.param("compiled", marks=pytest.mark.slow)])
def test_update_bootstraps_with_the_batch_discount(update):
    """The per-sample discount [B] (gamma^n' of n-step returns) replaces gamma in the TD target:
    at discount 0 the target is the reward alone; without one, gamma bootstraps."""
    batch = fixed_batch()
    with_discount = make_sac(update=update).update({**batch, "discount": torch.zeros(B)})
    assert torch.equal(with_discount["td_target"], batch["reward"].mean())
    without = make_sac(update=update).update(batch)
    assert abs(float(without["td_target"]) - float(batch["reward"].mean())) > 1e-3


def test_td_target_has_no_grad_and_is_clipped():
    sac = make_sac()
    b = fixed_batch()
    x = sac.inputs(b["next_obs"], b["goal"])
    y = td_target(sac.actor, sac.critic_target, x, b["reward"], sac.alpha, 0.98, clip_return=1 / (1 - 0.98))
    assert not y.requires_grad and y.shape == (B,)
    assert float(y.min()) >= 0.0 and float(y.max()) <= 50.0


class StubActor:
    """Policy stub: sample(x) returns fixed next actions and fixed log-probs."""

    def __init__(self, action, logp):
        self.action, self.logp, self.seen = action, logp, []

    def sample(self, x):
        self.seen.append(x)
        return self.action, self.logp


class StubTwinQ(torch.nn.Module):
    """Critic stub: returns fixed twin values [2, B] and records the (x, a) it was queried with."""

    def __init__(self, q):
        super().__init__()
        self.q, self.seen = q, []

    def forward(self, x, a):
        self.seen.append((x, a))
        return self.q


def stub_td_problem():
    # twin critics that disagree, with the smaller one alternating between Q_1 and Q_2,
    # non-zero log-probs of both signs, alpha != 0 and gamma != 1
    x_next = torch.randn(4, OBS + G, generator=torch.Generator().manual_seed(0))
    action = torch.tensor([[0.1] * A, [-0.2] * A, [0.3] * A, [0.0] * A])
    q = torch.tensor([[2.0, -1.0, 10.0, 0.5],
                      [3.0, -4.0, 6.0, 0.5]])
    logp = torch.tensor([0.5, -1.5, 2.0, -0.25])
    reward = torch.tensor([0.0, 1.0, 1.0, 0.0])
    return x_next, action, q, logp, reward


def test_td_target_is_reward_plus_discounted_min_q_minus_entropy_term():
    """y = r + gamma * (min_j Qbar_j(s', a') - alpha * log pi(a'|s')) with a' and log pi from the actor."""
    x_next, action, q, logp, reward = stub_td_problem()
    actor, critic = StubActor(action, logp), StubTwinQ(q)
    alpha, gamma = torch.tensor(0.3), 0.9
    y = td_target(actor, critic, x_next, reward, alpha, gamma)
    expected = torch.tensor([r + gamma * (min(q1, q2) - 0.3 * lp) for r, q1, q2, lp
                             in zip(reward.tolist(), q[0].tolist(), q[1].tolist(), logp.tolist())])
    torch.testing.assert_close(y, expected)
    # the actor and the target critics are evaluated at s' and the sampled a'
    assert actor.seen[0] is x_next and critic.seen[0][0] is x_next and critic.seen[0][1] is action
    # no clipping unless asked
    assert float(y.max()) > 1.0 and float(y.min()) < 0.0


def test_td_target_clip_return_positive_and_negative():
    """clip_return > 0 clips y to [0, clip_return]; clip_return < 0 clips y to [clip_return, 0]."""
    x_next, action, q, logp, reward = stub_td_problem()
    alpha, gamma = torch.tensor(0.3), 0.9
    raw = reward + gamma * (q.min(0).values - alpha * logp)
    assert float(raw.min()) < -2.0 and float(raw.max()) > 4.0  # both bounds are hit below
    for clip, lo, hi in ((4.0, 0.0, 4.0), (-2.0, -2.0, 0.0)):
        y = td_target(StubActor(action, logp), StubTwinQ(q), x_next, reward, alpha, gamma, clip_return=clip)
        torch.testing.assert_close(y, raw.clamp(lo, hi))
        assert float(y.min()) == lo and float(y.max()) == hi


def test_bfloat16_updates_agree_with_float32():
    """Mixed bf16 (AMX matmuls) must follow the float32 update: same Q-values within bf16
    resolution after one step, and the same trend of the critic loss over 100 steps."""
    f32, b16 = make_sac(precision="float32"), make_sac(precision="bfloat16")
    b16.actor.load_state_dict(f32.actor.state_dict())
    b16.critic.load_state_dict(f32.critic.state_dict())
    b16.critic_target.load_state_dict(f32.critic_target.state_dict())
    batch = fixed_batch()
    x = f32.inputs(batch["obs"], batch["goal"])
    with torch.no_grad():
        q32 = f32.critic(x, batch["action"])
        with torch.autocast("cpu", torch.bfloat16):
            q16 = b16.critic(x, batch["action"])
    assert q16.dtype == torch.float32  # output layers stay float32
    torch.testing.assert_close(q16, q32, rtol=0.05, atol=0.02)
    torch.manual_seed(3)
    s32 = [f32.update(batch) for _ in range(100)]
    torch.manual_seed(3)
    s16 = [b16.update(batch) for _ in range(100)]
    l32 = torch.stack([s["critic_loss"] for s in s32])
    l16 = torch.stack([s["critic_loss"] for s in s16])
    assert float(l16[-10:].mean()) < 0.5 * float(l16[:10].mean())
    assert abs(float(l16[-10:].mean()) - float(l32[-10:].mean())) <= 0.25 * float(l32[-10:].mean()) + 1e-3
    with torch.no_grad():
        q32, q16 = f32.critic(x, batch["action"]), b16.critic(x, batch["action"])
    assert float((q16 - q32).abs().mean()) <= 0.1 * float(q32.abs().mean()) + 0.02


def test_constructor_arguments_are_keyword_only():
    """Adjacent floats (learning rates, gamma, tau) must not be passable by position."""
    with pytest.raises(TypeError):
        SAC(OBS, G, A, GoalObsNormalizer(OBS, G))
    with pytest.raises(TypeError):
        GoalObsNormalizer(OBS, G, 1e-2, 5.0)
    sac = make_sac(actor_lr=1e-4, critic_lr=2e-4, alpha_lr=3e-4, gamma=0.9, tau=0.01)
    assert [g["lr"] for g in sac.actor_opt.param_groups] == [1e-4, 3e-4]
    assert sac.critic_opt.param_groups[0]["lr"] == 2e-4 and (sac.gamma, sac.tau) == (0.9, 0.01)


@pytest.mark.parametrize("native", [True, False])
def test_auto_precision_follows_the_cpu(monkeypatch, native):
    """``auto`` runs bf16 only where the CPU has native bf16 matmuls; elsewhere bf16 is emulated
    (20x slower than float32 on an AVX2 CPU), so auto must pick float32 there. An explicit
    bfloat16 is kept, with a warning where it is emulated."""
    monkeypatch.setattr(sac_module, "native_bf16_matmul", lambda: native)
    assert resolve_precision("auto") == ("bfloat16" if native else "float32")
    sac = make_sac(precision="auto")
    assert sac.precision == ("bfloat16" if native else "float32") and sac.autocast is native
    assert resolve_precision("float32") == "float32"
    if native:
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert resolve_precision("bfloat16") == "bfloat16"
    else:
        with pytest.warns(RuntimeWarning, match="without native bf16"):
            assert resolve_precision("bfloat16") == "bfloat16"
    with pytest.raises(ValueError, match="precision must be one of"):
        resolve_precision("bf16")


def test_actor_loss_is_mean_of_alpha_log_prob_minus_min_q():
    """L_pi = mean_b [alpha log pi(a|s) - min_j Q_j(s, a)] at the actor's sampled a, by value."""
    from gargaml_learner.core.sac import actor_loss
    x, action, q, logp, _ = stub_td_problem()
    actor, critic = StubActor(action, logp), StubTwinQ(q)
    loss, returned_logp = actor_loss(actor, critic, {}, x, torch.tensor(0.3))
    expected = sum(0.3 * lp - min(q1, q2) for q1, q2, lp in zip(q[0].tolist(), q[1].tolist(), logp.tolist())) / 4
    assert float(loss) == pytest.approx(expected, rel=1e-6)
    assert returned_logp is logp
    assert critic.seen[0][0] is x and critic.seen[0][1] is action  # Q at the sampled action


class QuadraticTwinQ(torch.nn.Module):
    """Q_j(s, a) = -|a - target|^2 + j: highest at `target` (no parameters: functional_call({}) works)."""

    def __init__(self, target):
        super().__init__()
        self.target = target

    def forward(self, x, a):
        q = -((a - self.target) ** 2).sum(-1)
        return torch.stack([q, q + 1.0])


def test_minimising_the_actor_loss_moves_the_policy_towards_higher_q():
    """The sign: gradient steps on actor_loss (alpha 0) bring the deterministic action to the
    critic's argmax; a loss of min Q - alpha log pi would push it away, to the bounds."""
    from gargaml_learner.core.networks import SquashedGaussianActor
    from gargaml_learner.core.sac import actor_loss
    torch.manual_seed(0)
    actor = SquashedGaussianActor(OBS + G, A, (32, 32))
    target = torch.tensor([0.5, -0.3, 0.2, -0.6])
    critic = QuadraticTwinQ(target)
    x = torch.randn(64, OBS + G, generator=torch.Generator().manual_seed(1))
    opt = torch.optim.Adam(actor.parameters(), lr=3e-3)

    def distance() -> float:
        with torch.no_grad():
            return float(((actor.act(x, deterministic=True) - target) ** 2).sum(-1).mean())
    before = distance()
    for _ in range(200):
        loss, _ = actor_loss(actor, critic, {}, x, torch.tensor(0.0))
        opt.zero_grad()
        loss.backward()
        opt.step()
    after = distance()
    assert after < 0.05 < before, (before, after)

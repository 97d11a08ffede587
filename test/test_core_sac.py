"""SAC updates: critic regression, temperature, Polyak targets, fused twin critics."""
from __future__ import annotations

import torch

from gargaml_learner.core.networks import TwinQ
from gargaml_learner.core.normalizer import GoalObsNormalizer
from gargaml_learner.core.sac import SAC, critic_td_loss, td_target

torch.set_num_threads(1)
B, OBS, G, A = 128, 6, 3, 4


def make_sac(**kw):
    torch.manual_seed(0)
    return SAC(OBS, G, A, GoalObsNormalizer(OBS, G), hidden_sizes=(64, 64), **kw)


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


def test_td_target_has_no_grad_and_is_clipped():
    sac = make_sac()
    b = fixed_batch()
    x = sac.inputs(b["next_obs"], b["goal"])
    y = td_target(sac.actor, sac.critic_target, x, b["reward"], sac.alpha, 0.98, clip_return=1 / (1 - 0.98))
    assert not y.requires_grad and y.shape == (B,)
    assert float(y.min()) >= 0.0 and float(y.max()) <= 50.0

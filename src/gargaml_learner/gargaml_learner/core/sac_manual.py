"""The SAC update with a hand-derived backward pass (``sac_update: manual``).

Same mathematics as :meth:`SAC.update` (``sac_update: autograd``): one critic Adam step
on the soft TD loss, one actor + temperature Adam step, Polyak targets. What differs is
how the gradients are computed. The networks are fixed ReLU MLPs, so their backward is
a handful of matmuls written out here, with no autograd graph, no autocast and one cast
of each weight per use. In float32 it gives the autograd path's parameters to rounding
(``test/test_core_sac_manual.py``); in bfloat16 the hidden-layer matmuls, ReLUs and their
masks run in bf16 on AMX, with float32 output layers, losses, gradients and Adam states,
as under autocast. Why: at batch 256 the autocast path spends most of an update on
casts (106 per update), element-wise kernels and autograd bookkeeping around ~0.8 ms of
bf16 matmuls (docs/LEARNER.md, "Update throughput").

Shapes: B batch, A action dim, x [B, in_dim] normalised [obs, goal]; twin critic weights
``weight_l`` [2, fan_in, fan_out], ``bias_l`` [2, 1, fan_out]; actor ``nn.Linear`` layers
(weight [out, in]).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import torch
import torch.nn.functional as F
from torch import Tensor

from .networks import LOG_2, SquashedGaussianActor, TwinQ

if TYPE_CHECKING:
    from .sac import SAC

_HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)
relu_backward = torch.ops.aten.threshold_backward  # grad * (out > 0), one kernel


class CriticWeights:
    """The twin critic's layers in the compute dtype (hidden layers) / float32 (output layer)."""

    def __init__(self, critic: TwinQ, dtype: torch.dtype) -> None:
        n = critic.n_layers
        self.w = [getattr(critic, f"weight_{i}").detach() for i in range(n)]
        self.b = [getattr(critic, f"bias_{i}").detach() for i in range(n)]
        self.w_c = [w.to(dtype) for w in self.w[:-1]]
        self.b_c = [b.to(dtype) for b in self.b[:-1]]
        self.w_last_t = self.w[-1].transpose(1, 2).to(dtype)   # [2, 1, fan_in]
        self.dtype = dtype

    def forward(self, x: Tensor, a: Tensor) -> tuple[Tensor, list[Tensor]]:
        """q [2, B] and the layer inputs [h_0 = [x, a] expanded, relu(z_1), ..., relu(z_L)] (compute
        dtype), then relu(z_L) again in float32 (the output layer's input)."""
        h = torch.cat([x, a], -1).to(self.dtype).unsqueeze(0).expand(len(self.w[0]), -1, -1)
        hs = [h]
        for w, b in zip(self.w_c, self.b_c):
            h = torch.baddbmm(b, h, w).relu_()
            hs.append(h)
        h_last = h.float()
        hs.append(h_last)  # the output layer's input in float32, kept for its weight gradient
        q = torch.baddbmm(self.b[-1], h_last, self.w[-1])
        return q.squeeze(-1), hs

    def backward(self, dq: Tensor, hs: list[Tensor], weight_grads: bool = True
                 ) -> tuple[list[Tensor] | None, list[Tensor] | None, Tensor]:
        """From dL/dq [2, B]: (dL/dweights, dL/dbiases) in float32 (None without weight_grads),
        and dL/dh_0 [2, B, in] (float32)."""
        g = dq.unsqueeze(-1)                                     # [2, B, 1] float32
        dw, db = [], []
        if weight_grads:
            dw.append(torch.bmm(hs[-1].transpose(1, 2), g))
            db.append(g.sum(1, keepdim=True))
        # an outer product (fan-in 1): a broadcast multiply, not a matmul with K = 1
        dh = g.to(self.dtype) * self.w_last_t
        for i in range(len(self.w_c) - 1, -1, -1):
            dz = relu_backward(dh, hs[i + 1], 0)
            if weight_grads:
                dw.append(torch.bmm(hs[i].transpose(1, 2), dz).float())
                db.append(dz.sum(1, keepdim=True, dtype=torch.float32))
            dh = torch.bmm(dz, self.w_c[i].transpose(1, 2))
        if not weight_grads:
            return None, None, dh.float()
        return dw[::-1], db[::-1], dh.float()


class ActorWeights:
    """The actor's body layers in the compute dtype, its head in float32."""

    def __init__(self, actor: SquashedGaussianActor, dtype: torch.dtype) -> None:
        self.layers = [m for m in actor.body if isinstance(m, torch.nn.Linear)]
        self.w_c = [m.weight.detach().to(dtype) for m in self.layers]
        self.b_c = [m.bias.detach().to(dtype) for m in self.layers]
        self.head_w, self.head_b = actor.head.weight.detach(), actor.head.bias.detach()
        self.lo, self.hi = actor.log_std_min, actor.log_std_max
        self.dtype = dtype

    def forward(self, x: Tensor) -> tuple[Tensor, Tensor, Tensor, list[Tensor]]:
        """(mean [B, A], log_std [B, A], tanh of the raw log_std [B, A], layer inputs)."""
        h = x.to(self.dtype)
        hs = [h]
        for w, b in zip(self.w_c, self.b_c):
            h = F.linear(h, w, b).relu_()
            hs.append(h)
        mean, raw = F.linear(h.float(), self.head_w, self.head_b).chunk(2, -1)
        tanh_raw = torch.tanh(raw)
        log_std = self.lo + 0.5 * (self.hi - self.lo) * (tanh_raw + 1.0)
        return mean, log_std, tanh_raw, hs

    def backward(self, dout: Tensor, hs: list[Tensor]) -> tuple[list[Tensor], list[Tensor]]:
        """From dL/d[mean, raw log_std] [B, 2A] (float32): float32 (dweights, dbiases) of
        [body layers..., head]."""
        dw = [dout.t() @ hs[-1].float()]
        db = [dout.sum(0)]
        dh = (dout @ self.head_w).to(self.dtype)
        for i in range(len(self.w_c) - 1, -1, -1):
            dz = relu_backward(dh, hs[i + 1], 0)
            dw.append((dz.t() @ hs[i]).float())
            db.append(dz.sum(0, dtype=torch.float32))
            if i > 0:
                dh = dz @ self.w_c[i]
        return dw[::-1], db[::-1]


def squashed_sample(mean: Tensor, log_std: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """(action = tanh(u) [B, A], log_prob [B], eps [B, A], std [B, A]) with u = mean + std * eps;
    the same draws and formula as ``SquashedGaussianActor.sample``."""
    std = log_std.exp()
    eps = torch.randn_like(mean)
    u = mean + std * eps
    log_prob = (-0.5 * eps ** 2 - log_std - _HALF_LOG_2PI).sum(-1)
    log_prob = log_prob - (2.0 * (LOG_2 - u - F.softplus(-2.0 * u))).sum(-1)
    return torch.tanh(u), log_prob, eps, std


def _set_grads(params: list[Tensor], grads: list[Tensor]) -> None:
    for p, g in zip(params, grads):
        p.grad = g.view_as(p)


@torch.no_grad()
def manual_update(sac: "SAC", batch: dict[str, Tensor], dtype: torch.dtype) -> dict[str, Tensor]:
    """One SAC update of ``sac`` (what :meth:`SAC.update` does) with hand-derived gradients."""
    x = sac.inputs(batch["obs"], batch["goal"])
    x_next = sac.inputs(batch["next_obs"], batch["goal"])
    action, reward = batch["action"], batch["reward"]
    n = x.shape[0]
    alpha = sac.alpha
    actor_w = ActorWeights(sac.actor, dtype)

    # TD target: r + gamma (min_j Qbar_j(s', a') - alpha log pi(a'|s')), a' ~ pi(.|s')
    mean, log_std, _, _ = actor_w.forward(x_next)
    next_action, next_logp, _, _ = squashed_sample(mean, log_std)
    q_next = CriticWeights(sac.critic_target, dtype).forward(x_next, next_action)[0].min(0).values
    y = reward + batch.get("discount", sac.gamma) * (q_next - alpha * next_logp)
    if sac.clip_return is not None:
        y = y.clamp(0.0, sac.clip_return) if sac.clip_return > 0 else y.clamp(sac.clip_return, 0.0)

    # critic: L = sum_j 0.5 mean_b (Q_j - y)^2, dL/dQ_j = (Q_j - y) / B
    critic = sac.critic
    critic_w = CriticWeights(critic, dtype)
    q, hs = critic_w.forward(x, action)
    err = q - y
    q_loss = 0.5 * (err ** 2).mean(-1).sum()
    dw, db, _ = critic_w.backward(err / n, hs)
    _set_grads([getattr(critic, f"weight_{i}") for i in range(critic.n_layers)], dw)
    _set_grads([getattr(critic, f"bias_{i}") for i in range(critic.n_layers)], db)
    sac.critic_opt.step()

    # actor: L = mean_b [alpha log pi(a|s) - min_j Q_j(s, a)] against the updated critics
    mean, log_std, tanh_raw, actor_hs = actor_w.forward(x)
    pi_action, logp, eps, std = squashed_sample(mean, log_std)
    critic_w = CriticWeights(critic, dtype)
    q_pi, hs = critic_w.forward(x, pi_action)
    q_min, j_min = q_pi.min(0)
    pi_loss = (alpha * logp - q_min).mean()
    dq = torch.zeros_like(q_pi).scatter_(0, j_min.unsqueeze(0), -1.0 / n)
    d_action = critic_w.backward(dq, hs, weight_grads=False)[2][..., x.shape[1]:].sum(0)
    # a = tanh(u): da/du = 1 - a^2; d log pi / du = 2 tanh(u) (the squash correction); the
    # Gaussian term depends on log_std only (u - mean = std * eps is fixed by eps)
    d_u = d_action * (1.0 - pi_action ** 2) + (alpha / n) * 2.0 * pi_action
    d_log_std = d_u * std * eps - alpha / n
    d_raw = d_log_std * 0.5 * (actor_w.hi - actor_w.lo) * (1.0 - tanh_raw ** 2)
    dw, db = actor_w.backward(torch.cat([d_u, d_raw], -1), actor_hs)
    layers = actor_w.layers + [sac.actor.head]
    _set_grads([m.weight for m in layers], dw)
    _set_grads([m.bias for m in layers], db)
    if sac.learn_alpha:
        # temperature loss -mean(log_alpha (log pi + target_entropy))
        sac.log_alpha.grad = -(logp + sac.target_entropy).mean()
    sac.actor_opt.step()

    torch._foreach_lerp_(list(sac.critic_target.parameters()), list(critic.parameters()), sac.tau)
    return {"critic_loss": q_loss, "actor_loss": pi_loss, "alpha": alpha,
            "entropy": -logp.mean(), "td_target": y.mean()}

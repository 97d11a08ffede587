"""The SAC gradients derived by hand: the maths of ``sac_update: manual`` / ``compiled``.

They compute the gradients of the reference update's losses (sac.py's :func:`reference_update`:
the critics' soft TD loss, the actor's loss, the temperature's loss) without autograd. The
networks are fixed ReLU MLPs, so their backward is a handful of matmuls, written out here as
pure functions of tensors: :func:`critic_gradients` and :func:`actor_gradients` for SAC's update
(sac_fast.py steps the optimisers with them), :func:`td_targets`,
:func:`td_regression_gradients` and :func:`actor_step_gradients` for GARGAML's inner and meta
steps. No autograd graph, no autocast. In float32 the updates they drive equal the reference
to rounding (``test/test_core_sac_manual.py``); in bfloat16 the critics' matmuls (output layer
included), the actor's hidden layers, the ReLUs and their masks run in bf16 on AMX (float32
accumulation), with the actor's head, the losses and the gradients in float32. The actor's
forwards at s' (TD target) and at s (actor step) run as one batch of 2B rows, since the actor
does not change between them.
Why: at batch 256 the autocast path spends most of an update on casts, element-wise
kernels and per-op dispatch around ~1 ms of bf16 matmuls (results/performance/NOTES.md, "Update
throughput").

Shapes: B batch, A action dim, x [B, in_dim] normalised [obs, goal]; twin critic weights
``weight_l`` [2, fan_in, fan_out], ``bias_l`` [2, 1, fan_out]; actor layers as
``nn.Linear`` (weight [out, in], bias [out]); the Gaussian noise eps [B, A] is drawn
outside (``torch.randn``, the draws ``SquashedGaussianActor.sample`` makes).
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from .networks import bounded_log_std, clip_to_return_range, squashed_gaussian_sample

relu_backward = torch.ops.aten.threshold_backward  # grad * (out > 0), one kernel
Layers = list[tuple[Tensor, Tensor]]               # [(weight, bias), ...], float32


def critic_forward(layers: Layers, x: Tensor, a: Tensor, dtype: torch.dtype) -> tuple[Tensor, list[Tensor]]:
    """q [2, B] (float32) and the layer inputs [h_0 = [x, a] expanded, relu(z_1), ..., relu(z_L)]
    (``dtype``). The output layer runs in ``dtype`` too: in float32 it cost a tenth of a compiled
    bf16 update (the cast of relu(z_L) and an fp32 matmul), for Q-values that bf16 resolves to
    2^-9 of their size (~0.02 at |Q| = 10, well under the TD errors)."""
    h = torch.cat([x, a], -1).to(dtype).unsqueeze(0).expand(layers[0][0].shape[0], -1, -1)
    hs = [h]
    for w, b in layers[:-1]:
        # bias and ReLU after the matmul, not baddbmm: compiled, they fuse into one kernel
        h = (torch.bmm(h, w.to(dtype)) + b.to(dtype)).relu_()
        hs.append(h)
    w, b = layers[-1]
    # fan-out 1: a dot product per row (a reduction that fuses with the ReLU before it),
    # not an N = 1 matmul call
    return ((h * w.transpose(1, 2).to(dtype)).sum(-1, dtype=torch.float32) + b.squeeze(-1)), hs


def critic_backward(layers: Layers, dq: Tensor, hs: list[Tensor], dtype: torch.dtype, weight_grads: bool = True
                    ) -> tuple[list[Tensor], list[Tensor], Tensor]:
    """From dL/dq [2, B] (float32): float32 (dL/dweights, dL/dbiases) ([] without weight_grads)
    and dL/dh_0 [2, B, in] in ``dtype``."""
    g = dq.unsqueeze(-1)                                          # [2, B, 1]
    dw, db = [], []
    if weight_grads:
        dw.append((hs[-1] * g.to(dtype)).sum(1, keepdim=True, dtype=torch.float32).transpose(1, 2))
        db.append(g.sum(1, keepdim=True))
    # the output layer's fan-out is 1: its input gradient is a broadcast product, not a K = 1 matmul
    dh = g.to(dtype) * layers[-1][0].transpose(1, 2).to(dtype)
    for i in range(len(layers) - 2, -1, -1):
        dz = relu_backward(dh, hs[i + 1], 0)
        if weight_grads:
            dw.append(torch.bmm(hs[i].transpose(1, 2), dz).float())
            db.append(dz.sum(1, keepdim=True, dtype=torch.float32))
        dh = torch.bmm(dz, layers[i][0].transpose(1, 2).to(dtype))
    return dw[::-1], db[::-1], dh


def actor_forward(layers: Layers, x: Tensor, log_std_bounds: tuple[float, float], dtype: torch.dtype
                  ) -> tuple[Tensor, Tensor, Tensor, list[Tensor]]:
    """(mean [B, A], log_std [B, A], tanh of the raw log_std [B, A], layer inputs); the body in
    ``dtype``, the head (the last layer) in float32."""
    lo, hi = log_std_bounds
    h = x.to(dtype)
    hs = [h]
    for w, b in layers[:-1]:
        h = (h @ w.t().to(dtype) + b.to(dtype)).relu_()
        hs.append(h)
    hs.append(h.float())
    mean, raw = F.linear(hs[-1], *layers[-1]).chunk(2, -1)
    tanh_raw = torch.tanh(raw)
    return mean, bounded_log_std(tanh_raw, lo, hi), tanh_raw, hs


def actor_backward(layers: Layers, dout: Tensor, hs: list[Tensor], dtype: torch.dtype
                   ) -> tuple[list[Tensor], list[Tensor]]:
    """From dL/d[mean, raw log_std] [B, 2A] (float32): float32 (dweights, dbiases) of every layer."""
    dw, db = [dout.t() @ hs[-1]], [dout.sum(0)]
    dh = (dout @ layers[-1][0]).to(dtype)
    for i in range(len(layers) - 2, -1, -1):
        dz = relu_backward(dh, hs[i + 1], 0)
        dw.append((dz.t() @ hs[i]).float())
        db.append(dz.sum(0, dtype=torch.float32))
        if i > 0:
            dh = dz @ layers[i][0].to(dtype)
    return dw[::-1], db[::-1]


Policy = tuple[Tensor, Tensor, Tensor, list[Tensor]]  # actor_forward's (mean, log_std, tanh(raw), inputs)


def critic_gradients(actor: Layers, target: Layers, critic: Layers, x: Tensor, x_next: Tensor, action: Tensor,
                     reward: Tensor, discount: Tensor | float, alpha: Tensor, eps_next: Tensor,
                     log_std_bounds: tuple[float, float], clip_return: float | None, dtype: torch.dtype
                     ) -> tuple[list[Tensor], list[Tensor], Tensor, Tensor, Policy]:
    """Gradients of L = sum_j 0.5 mean_b (Q_j(s, a) - y)^2 towards the soft TD target
    y = r + discount (min_j Qbar_j(s', a') - alpha log pi(a'|s')): (dweights, dbiases, L, y [B],
    the actor's forward at s for :func:`actor_gradients`).

    The actor does not change between the two steps, so its forwards at s' (here) and at s
    (the actor step's) run as one of 2B rows: 3 matmul calls fewer, each at a batch where AMX
    runs faster."""
    n = x.shape[0]
    mean, log_std, tanh_raw, hs = actor_forward(actor, torch.cat([x_next, x]), log_std_bounds, dtype)
    y = soft_target(target, x_next, mean[:n], log_std[:n], eps_next, reward, discount, alpha, clip_return, dtype)
    dw, db, loss = td_regression_gradients(critic, x, action, y, dtype)
    policy = (mean[n:], log_std[n:], tanh_raw[n:], [h[n:] for h in hs])
    return dw, db, loss, y, policy


def soft_target(target: Layers, x_next: Tensor, next_mean: Tensor, next_log_std: Tensor, eps_next: Tensor,
                reward: Tensor, discount: Tensor | float, alpha: Tensor, clip_return: float | None,
                dtype: torch.dtype) -> Tensor:
    """y [B] = r + discount (min_j Qbar_j(s', a') - alpha log pi(a'|s')), a' from the actor's
    (mean, log_std) at s' [B, A] and the noise eps_next [B, A]; clipped to the return range."""
    next_action, next_logp, _ = squashed_gaussian_sample(next_mean, next_log_std, eps_next)
    q_next = critic_forward(target, x_next, next_action, dtype)[0].min(0).values
    return clip_to_return_range(reward + discount * (q_next - alpha * next_logp), clip_return)


def td_targets(actor: Layers, target: Layers, x_next: Tensor, reward: Tensor, discount: Tensor | float,
               alpha: Tensor, eps_next: Tensor, log_std_bounds: tuple[float, float], clip_return: float | None,
               dtype: torch.dtype) -> Tensor:
    """:func:`soft_target` with the actor's forward at s' [B, in_dim] (GARGAML's precomputed targets,
    computed as SAC+HER's update computes its own)."""
    mean, log_std, _, _ = actor_forward(actor, x_next, log_std_bounds, dtype)
    return soft_target(target, x_next, mean, log_std, eps_next, reward, discount, alpha, clip_return, dtype)


def actor_step_gradients(actor: Layers, critic: Layers, x: Tensor, alpha: Tensor, eps: Tensor,
                         target_entropy: float, log_std_bounds: tuple[float, float], dtype: torch.dtype
                         ) -> tuple[list[Tensor], list[Tensor], Tensor, Tensor, Tensor]:
    """:func:`actor_gradients` with the actor's own forward at s (GARGAML's inner actor steps,
    whose critics are the adapted copies theta_i)."""
    policy = actor_forward(actor, x, log_std_bounds, dtype)
    return actor_gradients(actor, critic, x, policy, alpha, eps, target_entropy, log_std_bounds, dtype)


def td_regression_gradients(critic: Layers, x: Tensor, action: Tensor, y: Tensor, dtype: torch.dtype
                            ) -> tuple[list[Tensor], list[Tensor], Tensor]:
    """Gradients of L = sum_j 0.5 mean_b (Q_j(x, a) - y)^2 towards given targets y [B]:
    (dweights, dbiases, L). The critic step of :func:`critic_gradients`, and GARGAML's inner
    and first-order meta steps (their targets are precomputed)."""
    q, hs_critic = critic_forward(critic, x, action, dtype)
    err = q - y
    dw, db, _ = critic_backward(critic, err / x.shape[0], hs_critic, dtype)  # dL/dQ_j = (Q_j - y) / B
    return dw, db, 0.5 * (err ** 2).mean(-1).sum()


def actor_gradients(actor: Layers, critic: Layers, x: Tensor, policy: Policy, alpha: Tensor, eps: Tensor,
                    target_entropy: float, log_std_bounds: tuple[float, float], dtype: torch.dtype
                    ) -> tuple[list[Tensor], list[Tensor], Tensor, Tensor, Tensor]:
    """Gradients of L = mean_b [alpha log pi(a|s) - min_j Q_j(s, a)], a = tanh(mean + std eps),
    critics fixed, from the actor's forward at s (``policy``): (dweights, dbiases, d log_alpha of
    the temperature loss, L, log pi [B])."""
    lo, hi = log_std_bounds
    n = x.shape[0]
    mean, log_std, tanh_raw, hs_actor = policy
    pi_action, logp, std = squashed_gaussian_sample(mean, log_std, eps)
    q, hs = critic_forward(critic, x, pi_action, dtype)
    q_min, j_min = q.min(0)
    dq = torch.zeros_like(q).scatter_(0, j_min.unsqueeze(0), -1.0 / n)
    d_action = critic_backward(critic, dq, hs, dtype, weight_grads=False)[2][..., x.shape[1]:].float().sum(0)
    # a = tanh(u): da/du = 1 - a^2; d log pi / du = 2 tanh(u) (the squash correction); the
    # Gaussian term depends on log_std only (u - mean = std * eps is fixed by eps)
    d_u = d_action * (1.0 - pi_action ** 2) + (alpha / n) * 2.0 * pi_action
    d_log_std = d_u * std * eps - alpha / n
    d_raw = d_log_std * 0.5 * (hi - lo) * (1.0 - tanh_raw ** 2)
    dw, db = actor_backward(actor, torch.cat([d_u, d_raw], -1), hs_actor, dtype)
    d_log_alpha = -(logp + target_entropy).mean()    # temperature loss -mean(log_alpha (log pi + H*))
    return dw, db, d_log_alpha, (alpha * logp - q_min).mean(), logp


def critic_layers(critic: torch.nn.Module) -> Layers:
    return [(getattr(critic, f"weight_{i}").detach(), getattr(critic, f"bias_{i}").detach())
            for i in range(critic.n_layers)]


def layers_of(params: dict[str, Tensor], n_layers: int) -> Layers:
    """A TwinQ's parameter dict ({'weight_0': ..., 'bias_0': ...}, e.g. adapted copies) as Layers."""
    return [(params[f"weight_{i}"], params[f"bias_{i}"]) for i in range(n_layers)]


def params_of(dw: list[Tensor], db: list[Tensor]) -> dict[str, Tensor]:
    """:func:`td_regression_gradients`' (dweights, dbiases) as a TwinQ parameter dict."""
    return {**{f"weight_{i}": g for i, g in enumerate(dw)}, **{f"bias_{i}": g for i, g in enumerate(db)}}


def actor_layers(actor: torch.nn.Module) -> list[torch.nn.Linear]:
    return [m for m in actor.body if isinstance(m, torch.nn.Linear)] + [actor.head]


def actor_weights(linears: list[torch.nn.Linear]) -> Layers:
    """The detached (weight, bias) of :func:`actor_layers`."""
    return [(m.weight.detach(), m.bias.detach()) for m in linears]

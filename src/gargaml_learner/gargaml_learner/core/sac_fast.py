"""The fast SAC update paths, ``sac_update: manual`` and ``compiled``.

Each computes the same update as sac.py's :func:`reference_update` (``sac_update: autograd``):
one critic Adam step on the soft TD loss, one actor + temperature Adam step, Polyak targets,
with the same random draws in the same order, and returns the same statistics. They differ only
in how the gradients are computed: by the hand-derived backward of sac_manual.py, eagerly
(:func:`manual_update`) or through ``torch.compile`` (:func:`compiled_update`: inductor fuses
the element-wise work and the casts between the matmuls). The Adam steps and the Polyak
averaging stay eager, on the agent's own ``torch.optim.Adam`` states (:func:`adam_step`), so
checkpoints are interchangeable between the paths. ``test/test_core_sac_manual.py`` checks both
against the reference in float32 (losses, temperature, parameters, optimiser states).

Both have the signature of sac.py's ``SacUpdate``: ``(agent, batch) -> stats``; ``SAC`` picks one
once, at construction, by its ``update`` argument. GARGAML's hand-derived inner and meta steps
use :func:`gradient_fns`, :func:`adam_step` and :func:`set_grads` from here too.
"""
from __future__ import annotations

from typing import Callable, Protocol

import torch
from torch import Tensor

from .networks import SquashedGaussianActor, TwinQ, polyak_update
from .sac_manual import (actor_gradients, actor_layers, actor_step_gradients, actor_weights, critic_gradients,
                         critic_layers, td_regression_gradients, td_targets)


class SacAgent(Protocol):
    """What an update reads and steps of a ``sac.SAC`` (structural: sac.py imports this module,
    so this module cannot import sac.py)."""

    actor: SquashedGaussianActor
    critic: TwinQ
    critic_target: TwinQ
    log_alpha: Tensor
    actor_opt: torch.optim.Optimizer | None  # None: built without optimisers (the update is not called)
    critic_opt: torch.optim.Optimizer | None
    action_dim: int
    gamma: float
    tau: float
    clip_return: float | None
    learn_alpha: bool
    target_entropy: float
    autocast: bool  # precision bfloat16

    @property
    def alpha(self) -> Tensor: ...

    def inputs(self, obs: Tensor, goal: Tensor) -> Tensor: ...


_compiled: dict[str, Callable] = {}


def gradient_fns(compiled: bool) -> dict[str, Callable]:
    """The gradient functions by name (critic, actor: SAC's update; td, target, actor_step: GARGAML's), eager
    or through torch.compile (compiled once per process; inductor also caches its kernels on disk,
    so later processes start faster)."""
    eager = {"critic": critic_gradients, "actor": actor_gradients, "td": td_regression_gradients,
             "target": td_targets, "actor_step": actor_step_gradients}
    if not compiled:
        return eager
    if not _compiled:
        for name, fn in eager.items():
            _compiled[name] = _explain_compile_errors(torch.compile(fn, fullgraph=True, dynamic=False))
    return _compiled


def _explain_compile_errors(fn: Callable) -> Callable:
    def call(*args):
        try:
            return fn(*args)
        except Exception as e:  # inductor: no C++ compiler, a failed build, an unsupported op
            raise RuntimeError(f"sac_update=compiled: torch.compile failed ({type(e).__name__}: {e}); it needs "
                               "a C++ compiler (g++ or clang++). sac_update=manual runs the same update "
                               "without compiling") from e
    return call


def manual_update(sac: SacAgent, batch: dict[str, Tensor]) -> dict[str, Tensor]:
    """:func:`sac.reference_update` with the hand-derived gradients, eager (``sac_update: manual``)."""
    return hand_derived_update(sac, batch, gradient_fns(compiled=False))


def compiled_update(sac: SacAgent, batch: dict[str, Tensor]) -> dict[str, Tensor]:
    """:func:`sac.reference_update` with the hand-derived gradients through torch.compile
    (``sac_update: compiled``; the first call compiles, ~20 s without inductor's disk cache)."""
    return hand_derived_update(sac, batch, gradient_fns(compiled=True))


@torch.no_grad()
def hand_derived_update(sac: SacAgent, batch: dict[str, Tensor], fns: dict[str, Callable]) -> dict[str, Tensor]:
    """One SAC update of ``sac`` on ``batch`` (as :func:`sac.reference_update`) with the gradients
    of ``fns`` (:func:`gradient_fns`' "critic" and "actor"): critic Adam step, actor + temperature
    Adam step, Polyak targets. Returns the reference's statistics."""
    dtype = torch.bfloat16 if sac.autocast else torch.float32
    x = sac.inputs(batch["obs"], batch["goal"])
    x_next = sac.inputs(batch["next_obs"], batch["goal"])
    alpha = sac.alpha
    bounds = (sac.actor.log_std_min, sac.actor.log_std_max)
    linears = actor_layers(sac.actor)
    actor = actor_weights(linears)
    shape = (x.shape[0], sac.action_dim)
    eps_next, eps = torch.randn(shape), torch.randn(shape)  # the reference's draws, in its order

    critic = sac.critic
    dw, db, q_loss, y, policy = fns["critic"](actor, critic_layers(sac.critic_target), critic_layers(critic), x,
                                              x_next, batch["action"], batch["reward"],
                                              batch.get("discount", sac.gamma), alpha, eps_next, bounds,
                                              sac.clip_return, dtype)
    set_grads([getattr(critic, f"weight_{i}") for i in range(critic.n_layers)], dw)
    set_grads([getattr(critic, f"bias_{i}") for i in range(critic.n_layers)], db)
    adam_step(sac.critic_opt)

    dw, db, d_log_alpha, pi_loss, logp = fns["actor"](actor, critic_layers(critic), x, policy, alpha, eps,
                                                      sac.target_entropy, bounds, dtype)
    set_grads([m.weight for m in linears], dw)
    set_grads([m.bias for m in linears], db)
    if sac.learn_alpha:
        sac.log_alpha.grad = d_log_alpha
    adam_step(sac.actor_opt)
    polyak_update(sac.critic_target, critic, sac.tau)
    return {"critic_loss": q_loss, "actor_loss": pi_loss, "alpha": alpha,
            "entropy": -logp.mean(), "td_target": y.mean()}


def adam_step(opt: torch.optim.Optimizer) -> None:
    """``opt.step()`` for a fused, plain Adam (no amsgrad, weight decay or maximize) as one
    ``torch._fused_adam_`` call per set of equal hyper-parameters (the actor's and the
    temperature's groups share one at equal learning rates) on the optimiser's own state,
    without ``Optimizer.step``'s per-call Python work (~0.2 ms, a twentieth of a compiled
    update). The first step (empty state) and any other Adam go through ``opt.step()``, which
    also creates the state exactly as torch does."""
    groups = opt.param_groups
    plain = all(g["fused"] and not (g["amsgrad"] or g["maximize"] or g["weight_decay"] or g["capturable"])
                for g in groups)
    if not plain or any(p not in opt.state for g in groups for p in g["params"]):
        opt.step()
        return
    calls: dict[tuple, list[Tensor]] = {}
    for g in groups:
        calls.setdefault((g["lr"], *g["betas"], g["eps"]), []).extend(p for p in g["params"] if p.grad is not None)
    for (lr, beta1, beta2, eps), params in calls.items():
        state = [opt.state[p] for p in params]
        steps = [s["step"] for s in state]
        torch._foreach_add_(steps, 1)
        torch._fused_adam_(params, [p.grad for p in params], [s["exp_avg"] for s in state],
                           [s["exp_avg_sq"] for s in state], [], steps, amsgrad=False, lr=lr,
                           beta1=beta1, beta2=beta2, weight_decay=0.0, eps=eps,
                           maximize=False, grad_scale=None, found_inf=None)


def set_grads(params: list[Tensor], grads: list[Tensor]) -> None:
    """p.grad <- g (viewed as p: the gradient functions' shapes match the parameters' element counts)."""
    for p, g in zip(params, grads):
        p.grad = g.view_as(p)

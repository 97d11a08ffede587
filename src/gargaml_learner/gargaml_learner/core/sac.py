"""Goal-conditioned Soft Actor-Critic (Haarnoja et al. 2018) with twin Q and learned temperature.

The reference update reads top to bottom below: :func:`td_target`, :func:`critic_td_loss`,
:func:`actor_loss`, :func:`temperature_loss`, then :func:`reference_update` (plain autograd,
``sac_update: autograd``). The fast paths (sac_fast.py: ``manual``, ``compiled``) compute the
same update with hand-derived gradients; :class:`SAC` picks one path once, at construction, from
:data:`SAC_UPDATE_PATHS` (all of them :class:`SacUpdate`), so no update branches on the path.

Shapes (B = batch, A = action dim, in_dim = obs_dim + goal_dim): x = normalised [obs, goal]
[B, in_dim], action [B, A], reward [B], discount [B], q [2, B] (the twin critics), log pi [B].

The critic loss is a pure function of the critic parameters (:func:`critic_td_loss`, via
``torch.func.functional_call``) so GARGAML can differentiate the post-adaptation TD loss through
inner updates. TD targets are always computed under ``no_grad`` (:func:`td_target`), outside any
differentiated path.
"""
from __future__ import annotations

import copy
import warnings
from typing import Mapping, Protocol

import torch
from torch import Tensor
from torch.func import functional_call

from .config import PRECISIONS, SAC_UPDATES
from .networks import SquashedGaussianActor, TwinQ, clip_to_return_range, polyak_update
from .normalizer import GoalObsNormalizer
from .sac_fast import compiled_update, manual_update

Params = Mapping[str, Tensor]
Batch = dict[str, Tensor]  # obs, next_obs [B, obs_dim], goal [B, goal_dim], action [B, A], reward [B], discount [B]?
Stats = dict[str, Tensor]  # detached scalars: critic_loss, actor_loss, alpha, entropy, td_target

__all__ = ["SAC", "SAC_UPDATE_PATHS", "SacUpdate", "actor_loss", "critic_td_loss", "native_bf16_matmul",
           "polyak_update", "reference_update", "resolve_precision", "td_target", "temperature_loss"]


# --- the reference update ---------------------------------------------------------------

@torch.no_grad()
def td_target(actor: SquashedGaussianActor, critic_target: TwinQ, x_next: Tensor, reward: Tensor,
              alpha: Tensor, gamma: float | Tensor, clip_return: float | None = None) -> Tensor:
    """Soft TD target y [B] = r + gamma * (min_j Qbar_j(s', a') - alpha log pi(a'|s')), a' ~ pi(.|s').

    ``gamma`` is a float or a per-sample discount [B] (n-step returns: gamma^n'). No terminal
    mask (time-limit-only episodes). ``clip_return`` clips y to [0, clip_return]
    (rewards in {0, 1}: 1/(1-gamma)) or [clip_return, 0] when negative.
    """
    next_action, next_logp = actor.sample(x_next)
    q_next = critic_target(x_next, next_action).min(0).values
    return clip_to_return_range(reward + gamma * (q_next - alpha * next_logp), clip_return)


def critic_td_loss(critic: TwinQ, params: Params, x: Tensor, action: Tensor, y: Tensor) -> Tensor:
    """Pure TD loss: sum over the twin critics of 0.5 * mean_b (Q_j(x, a) - y)^2 (scalar).

    ``params`` is a dict name -> tensor for ``critic`` (e.g. ``dict(critic.named_parameters())``
    or adapted parameters); usable under torch.func.grad / vmap.
    """
    q = functional_call(critic, dict(params), (x, action))
    return 0.5 * ((q - y) ** 2).mean(-1).sum()


def actor_loss(actor: SquashedGaussianActor, critic: TwinQ, critic_params: Params, x: Tensor,
               alpha: Tensor) -> tuple[Tensor, Tensor]:
    """(mean_b [alpha log pi(a|s) - min_j Q_j(s, a)], log_prob [B]) with a ~ pi reparameterised.

    ``critic_params`` should be detached: no gradient flows into the critic.
    """
    action, logp = actor.sample(x)
    q = functional_call(critic, dict(critic_params), (x, action)).min(0).values
    return (alpha * logp - q).mean(), logp


def temperature_loss(log_alpha: Tensor, logp: Tensor, target_entropy: float) -> Tensor:
    """-mean_b log_alpha (log pi(a|s) + target_entropy): its gradient moves the entropy -log pi
    towards ``target_entropy`` (alpha grows while the entropy is below it); logp [B] detached."""
    return -(log_alpha * (logp.detach() + target_entropy)).mean()


def reference_update(sac: SAC, batch: Batch) -> Stats:
    """One SAC update, plain autograd: the update every path computes (``sac_update: autograd``).

    batch: obs, next_obs [B, obs_dim], goal [B, goal_dim] (possibly relabelled), action [B, A],
    reward [B], optionally discount [B] (gamma^n' of n-step returns; default gamma). Returns
    detached scalars (no .item(): no sync in the hot loop).
    """
    x = sac.inputs(batch["obs"], batch["goal"])            # [B, in_dim]
    x_next = sac.inputs(batch["next_obs"], batch["goal"])  # [B, in_dim]
    alpha = sac.alpha                                      # detached: the losses below treat it as fixed
    critic_params = dict(sac.critic.named_parameters())
    # 1. critics: regress both Q_j(s, a) on the soft TD target of the Polyak-averaged critics
    with torch.autocast("cpu", torch.bfloat16, enabled=sac.autocast):
        y = td_target(sac.actor, sac.critic_target, x_next, batch["reward"], alpha,
                      batch.get("discount", sac.gamma), sac.clip_return)
        q_loss = critic_td_loss(sac.critic, critic_params, x, batch["action"], y)
    sac.critic_opt.zero_grad(set_to_none=True)
    q_loss.backward()
    sac.critic_opt.step()
    # 2. actor: maximise min-Q + entropy against the just-updated critics, held fixed; temperature:
    # move the entropy towards target_entropy. Disjoint parameters (alpha detached in the actor
    # loss, log pi detached in the temperature loss): one backward and one Adam step for both.
    with torch.autocast("cpu", torch.bfloat16, enabled=sac.autocast):
        pi_loss, logp = actor_loss(sac.actor, sac.critic, {k: v.detach() for k, v in critic_params.items()},
                                   x, alpha)
    loss = pi_loss + sac.temperature_loss(logp)
    sac.actor_opt.zero_grad(set_to_none=True)
    loss.backward()
    sac.actor_opt.step()
    # 3. targets: Qbar <- (1 - tau) Qbar + tau Q
    polyak_update(sac.critic_target, sac.critic, sac.tau)
    return {"critic_loss": q_loss.detach(), "actor_loss": pi_loss.detach(), "alpha": alpha,
            "entropy": -logp.detach().mean(), "td_target": y.mean()}


# --- the update paths -------------------------------------------------------------------

class SacUpdate(Protocol):
    """One SAC update of ``sac`` on ``batch`` as :func:`reference_update` computes it (its batch
    keys and shapes, its statistics); every path equals it in float32 to rounding."""

    def __call__(self, sac: SAC, batch: Batch) -> Stats: ...


SAC_UPDATE_PATHS: dict[str, SacUpdate] = {"autograd": reference_update, "manual": manual_update,
                                          "compiled": compiled_update}


# --- the agent --------------------------------------------------------------------------

class SAC:
    """Actor, twin critics + Polyak targets, temperature, and their optimisers.

    Every argument is keyword-only: several are adjacent floats (learning rates, gamma,
    tau) that a positional call would swap silently. The normaliser is shared (owned by
    the algorithm) and only read here. ``optimisers=False`` builds the networks and the
    temperature only, for an algorithm that steps them with optimisers of its own
    (GARGAML); :meth:`update` then raises.
    """

    def __init__(self, *, obs_dim: int, goal_dim: int, action_dim: int, normalizer: GoalObsNormalizer,
                 hidden_sizes=(256, 256), actor_lr: float = 1e-3, critic_lr: float = 1e-3,
                 alpha_lr: float = 1e-3, gamma: float = 0.98, tau: float = 0.001, init_alpha: float = 1.0,
                 learn_alpha: bool = True, target_entropy: float | None = None,
                 clip_return: float | None = None, log_std_min: float = -5.0, log_std_max: float = 2.0,
                 device: str = "cpu", precision: str = "float32", update: str = "autograd",
                 optimisers: bool = True) -> None:
        in_dim = obs_dim + goal_dim
        self.obs_dim, self.goal_dim, self.action_dim = obs_dim, goal_dim, action_dim
        self.normalizer = normalizer
        self.gamma, self.tau, self.clip_return = gamma, tau, clip_return
        self.learn_alpha = learn_alpha
        self.target_entropy = float(-action_dim if target_entropy is None else target_entropy)
        self.device = torch.device(device)
        # bfloat16: hidden-layer matmuls under autocast (AMX/AVX512-BF16 CPUs); output layers,
        # losses, parameters and optimiser states stay float32. ``auto`` resolves per CPU.
        self.precision = resolve_precision(precision)
        self.autocast = self.precision == "bfloat16"
        # the update path, picked once: the reference (autograd) or a fast path computing the
        # same update (sac_fast.py: hand-derived gradients, eager or compiled)
        if update not in SAC_UPDATES:
            raise ValueError(f"update must be one of {', '.join(SAC_UPDATES)}, got {update!r}")
        self.update_impl = update
        self.update_step: SacUpdate = SAC_UPDATE_PATHS[update]
        self.actor = SquashedGaussianActor(in_dim, action_dim, hidden_sizes, log_std_min, log_std_max).to(device)
        self.critic = TwinQ(in_dim, action_dim, hidden_sizes).to(device)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.log_alpha = torch.tensor(float(init_alpha), device=device).log().requires_grad_(learn_alpha)
        self.actor_opt: torch.optim.Optimizer | None = None
        self.critic_opt: torch.optim.Optimizer | None = None
        if optimisers:
            # actor and temperature share one optimiser (two param groups, their own step sizes)
            groups = [{"params": list(self.actor.parameters()), "lr": actor_lr}]
            if learn_alpha:
                groups.append({"params": [self.log_alpha], "lr": alpha_lr})
            self.actor_opt = torch.optim.Adam(groups, fused=True)
            self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=critic_lr, fused=True)

    @property
    def alpha(self) -> Tensor:
        return self.log_alpha.detach().exp()

    def inputs(self, obs: Tensor, goal: Tensor) -> Tensor:
        return self.normalizer.inputs(obs, goal)

    def temperature_loss(self, logp: Tensor) -> Tensor | float:
        """:func:`temperature_loss` of this agent's temperature; 0 when it is fixed (``learn_alpha`` false)."""
        if not self.learn_alpha:
            return 0.0
        return temperature_loss(self.log_alpha, logp, self.target_entropy)

    def update(self, batch: Batch) -> Stats:
        """One SAC update on ``batch`` by the path picked at construction: :func:`reference_update`
        or a fast path that computes the same (its batch keys, its statistics)."""
        if self.actor_opt is None or self.critic_opt is None:
            raise RuntimeError("this SAC was built with optimisers=False: its owner (GARGAML) steps the "
                               "networks with its own optimisers, not SAC.update")
        return self.update_step(self, batch)

    # --- persistence ---
    def state_dict(self) -> dict:
        state = {"actor": self.actor.state_dict(), "critic": self.critic.state_dict(),
                 "critic_target": self.critic_target.state_dict(), "log_alpha": self.log_alpha.detach().clone()}
        if self.actor_opt is not None and self.critic_opt is not None:
            state.update(actor_opt=self.actor_opt.state_dict(), critic_opt=self.critic_opt.state_dict())
        return state

    def load_state_dict(self, state: dict, weights_only: bool = False) -> None:
        """Load networks (+ optimiser states unless ``weights_only``, used for fine-tuning inits,
        or this SAC has none)."""
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.critic_target.load_state_dict(state["critic_target"])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
        if not weights_only and self.actor_opt is not None and self.critic_opt is not None:
            self.actor_opt.load_state_dict(state["actor_opt"])
            self.critic_opt.load_state_dict(state["critic_opt"])


# --- precision --------------------------------------------------------------------------

def native_bf16_matmul() -> bool:
    """Whether oneDNN runs bfloat16 matmuls natively on this CPU (AMX or AVX512-BF16).

    Elsewhere (e.g. an AVX2-only CPU) bf16 is emulated: a SAC update at batch 512 measured
    474 ms against 23 ms in float32 on a 2-core AMD EPYC (AVX2), 20x slower.
    """
    return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())


def resolve_precision(precision: str) -> str:
    """The precision a SAC runs at: ``auto`` -> ``bfloat16`` where :func:`native_bf16_matmul`,
    else ``float32``. An explicit ``bfloat16`` is kept, with a warning where it is emulated."""
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {', '.join(PRECISIONS)}, got {precision!r}")
    if precision == "auto":
        return "bfloat16" if native_bf16_matmul() else "float32"
    if precision == "bfloat16" and not native_bf16_matmul():
        warnings.warn("precision bfloat16 on a CPU without native bf16 matmuls (no AMX or AVX512-BF16): "
                      "emulated, about 20x slower than float32; precision=auto picks float32 here",
                      RuntimeWarning, stacklevel=3)
    return precision

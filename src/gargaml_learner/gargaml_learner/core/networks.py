"""Goal-conditioned actor and twin critics.

Inputs are the (normalised) observation concatenated with the (normalised)
desired goal: ``x = [obs, goal]`` of width ``in_dim = obs_dim + goal_dim``
(goal-conditioned policy, GCP).

The two Q networks are *fused* into one module whose weights carry a leading
ensemble dimension ``[2, ...]`` and are applied with ``torch.baddbmm``: one
batched matmul per layer instead of two separate MLPs, which halves the Python /
autograd overhead that dominates small-batch CPU training. The module is plain
``nn.Parameter`` tensors, so ``torch.func.functional_call`` (used by GARGAML to
differentiate through inner updates) works on it directly.

Also here, shared by the reference SAC update (sac.py) and its fast paths (sac_fast.py,
sac_manual.py): the Polyak averaging of the target critics and the clip of TD targets to
the returns the rewards allow.
"""
from __future__ import annotations

import math
from typing import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor, nn

LOG_2 = math.log(2.0)
HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)


def mlp(in_dim: int, hidden_sizes: Sequence[int]) -> nn.Sequential:
    """ReLU MLP body ``in_dim -> hidden_sizes...`` (ReLU after every layer)."""
    layers: list[nn.Module] = []
    last = in_dim
    for h in hidden_sizes:
        layers += [nn.Linear(last, h), nn.ReLU(inplace=True)]
        last = h
    return nn.Sequential(*layers)


def _fp32_output(fn, *tensors: Tensor) -> Tensor:
    """Run an output layer in float32 even inside a bfloat16 autocast region
    (hidden layers may run in bf16; Q-values and log-probs keep fp32 resolution)."""
    device_type = tensors[0].device.type
    if not torch.is_autocast_enabled(device_type):
        return fn(*tensors)
    with torch.autocast(device_type=device_type, enabled=False):
        return fn(*(t.float() for t in tensors))


def bounded_log_std(tanh_raw: Tensor, log_std_min: float, log_std_max: float) -> Tensor:
    """CleanRL-style smooth bound of the actor head's raw log_std into [min, max], from
    tanh(raw) [B, A] (the hand-derived backward reuses tanh(raw) for its derivative)."""
    return log_std_min + 0.5 * (log_std_max - log_std_min) * (tanh_raw + 1.0)


def squashed_gaussian_sample(mean: Tensor, log_std: Tensor, eps: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Reparameterised tanh-Gaussian draw from noise eps ~ N(0, 1) [B, A]:
    (action = tanh(u) [B, A], log_prob [B], std [B, A]) with u = mean + std * eps."""
    std = log_std.exp()
    u = mean + std * eps
    # log N(u; mean, std), summed over action dims ((u - mean) / std, not eps: the
    # rounding every seeded run so far was made with)
    log_prob = (-0.5 * ((u - mean) / std) ** 2 - log_std - HALF_LOG_2PI).sum(-1)
    # tanh change of variables, numerically stable: log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u))
    log_prob = log_prob - (2.0 * (LOG_2 - u - F.softplus(-2.0 * u))).sum(-1)
    return torch.tanh(u), log_prob, std


class SquashedGaussianActor(nn.Module):
    """pi(a | s, g): a Gaussian in pre-squash space, squashed by tanh into [-1, 1].

    forward(x [B, in_dim]) -> (mean [B, A], log_std [B, A]).
    """

    def __init__(self, in_dim: int, action_dim: int, hidden_sizes: Sequence[int] = (256, 256),
                 log_std_min: float = -5.0, log_std_max: float = 2.0) -> None:
        super().__init__()
        self.action_dim = action_dim
        self.log_std_min = log_std_min
        self.log_std_max = log_std_max
        self.body = mlp(in_dim, hidden_sizes)
        self.head = nn.Linear(hidden_sizes[-1] if hidden_sizes else in_dim, 2 * action_dim)

    def forward(self, x: Tensor) -> tuple[Tensor, Tensor]:
        mean, raw = _fp32_output(self.head, self.body(x)).chunk(2, dim=-1)
        return mean, bounded_log_std(torch.tanh(raw), self.log_std_min, self.log_std_max)

    def sample(self, x: Tensor) -> tuple[Tensor, Tensor]:
        """Reparameterised sample: (action [B, A] in [-1, 1], log_prob [B])."""
        mean, log_std = self(x)
        action, log_prob, _ = squashed_gaussian_sample(mean, log_std, torch.randn_like(mean))
        return action, log_prob

    def act(self, x: Tensor, deterministic: bool = False) -> Tensor:
        """Action [B, A] for acting in the environment (deterministic: tanh(mean))."""
        if deterministic:
            return torch.tanh(self(x)[0])
        return self.sample(x)[0]


class TwinQ(nn.Module):
    """``n_critics`` (default 2) Q networks fused into one batched MLP.

    forward(x [B, in_dim], a [B, A]) -> q [n_critics, B]. Also accepts x, a with a
    leading critic dimension ([n_critics, B, ...]) so each critic can see its own
    batch. Weights: ``weight_l`` [n, fan_in, fan_out], ``bias_l`` [n, 1, fan_out],
    initialised like ``nn.Linear`` (uniform +-1/sqrt(fan_in)).
    """

    def __init__(self, in_dim: int, action_dim: int, hidden_sizes: Sequence[int] = (256, 256),
                 n_critics: int = 2) -> None:
        super().__init__()
        self.n_critics = n_critics
        sizes = [in_dim + action_dim, *hidden_sizes, 1]
        self.n_layers = len(sizes) - 1
        for i, (fan_in, fan_out) in enumerate(zip(sizes[:-1], sizes[1:])):
            bound = 1.0 / math.sqrt(fan_in)
            w = torch.empty(n_critics, fan_in, fan_out).uniform_(-bound, bound)
            b = torch.empty(n_critics, 1, fan_out).uniform_(-bound, bound)
            self.register_parameter(f"weight_{i}", nn.Parameter(w))
            self.register_parameter(f"bias_{i}", nn.Parameter(b))

    def forward(self, x: Tensor, a: Tensor) -> Tensor:
        h = torch.cat([x, a], dim=-1)
        if h.dim() == 2:
            h = h.unsqueeze(0).expand(self.n_critics, -1, -1)
        last = self.n_layers - 1
        for i in range(last):
            h = torch.relu_(torch.baddbmm(getattr(self, f"bias_{i}"), h, getattr(self, f"weight_{i}")))
        h = _fp32_output(torch.baddbmm, getattr(self, f"bias_{last}"), h, getattr(self, f"weight_{last}"))
        return h.squeeze(-1)


@torch.no_grad()
def polyak_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """target <- (1 - tau) target + tau source, on all parameters."""
    torch._foreach_lerp_(list(target.parameters()), list(source.parameters()), tau)


def clip_to_return_range(y: Tensor, clip_return: float | None) -> Tensor:
    """TD targets y [B] clipped to the returns the rewards allow: [0, clip_return] for 0/1
    rewards (clip_return = 1/(1-gamma) > 0), [clip_return, 0] for -1/0 ones; None: unclipped."""
    if clip_return is None:
        return y
    return y.clamp(0.0, clip_return) if clip_return > 0 else y.clamp(clip_return, 0.0)

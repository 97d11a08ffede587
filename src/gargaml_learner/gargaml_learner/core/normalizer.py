"""Running mean / std normalisation of observations and goals (HER-baselines style).

Not in the GARGAML paper; it is what the HER baselines (Andrychowicz et al.
2017, openai/baselines ``her/normalizer.py``) do and what makes Fetch learnable:
``x_norm = clip((clip(x, -clip_obs, clip_obs) - mean) / max(std, eps), -clip, clip)``
with ``clip = 5`` and ``eps = 1e-2``. Statistics are accumulated in float64
(sum, sum of squares, count) and exposed as float32 torch tensors.
"""
from __future__ import annotations

import numpy as np
import torch
from torch import Tensor


class RunningNormalizer:
    """Normaliser for vectors of size ``size``.

    update(x [..., size]) accumulates statistics; normalize(x [..., size]) -> same shape.
    """

    def __init__(self, size: int, *, eps: float = 1e-2, clip: float = 5.0, clip_obs: float = 200.0,
                 enabled: bool = True) -> None:
        self.size = size
        self.eps = eps
        self.clip = clip
        self.clip_obs = clip_obs
        self.enabled = enabled
        self.sum = np.zeros(size, np.float64)
        self.sumsq = np.zeros(size, np.float64)
        self.count = 0.0
        self.mean = torch.zeros(size)
        self.std = torch.ones(size)

    def update(self, x: np.ndarray) -> None:
        """Add samples x [..., size] and refresh mean/std."""
        x = np.clip(np.asarray(x, np.float64).reshape(-1, self.size), -self.clip_obs, self.clip_obs)
        self.sum += x.sum(0)
        self.sumsq += (x ** 2).sum(0)
        self.count += x.shape[0]
        self._refresh()

    def _refresh(self) -> None:
        if self.count <= 0:
            return
        mean = self.sum / self.count
        var = np.maximum(self.eps ** 2, self.sumsq / self.count - mean ** 2)
        self.mean = torch.as_tensor(mean, dtype=torch.float32)
        self.std = torch.as_tensor(np.sqrt(var), dtype=torch.float32)

    def normalize(self, x: Tensor) -> Tensor:
        """(x - mean) / std, clipped to [-clip, clip]; identity when disabled."""
        if not self.enabled:
            return x
        x = x.clamp(-self.clip_obs, self.clip_obs)
        return ((x - self.mean) / self.std).clamp(-self.clip, self.clip)

    def state_dict(self) -> dict:
        return {"sum": torch.from_numpy(self.sum.copy()), "sumsq": torch.from_numpy(self.sumsq.copy()),
                "count": float(self.count), "size": self.size}

    def load_state_dict(self, state: dict) -> None:
        if int(state["size"]) != self.size:
            raise ValueError(f"normaliser size mismatch: checkpoint {state['size']}, model {self.size}")
        self.sum = state["sum"].numpy().astype(np.float64).copy()
        self.sumsq = state["sumsq"].numpy().astype(np.float64).copy()
        self.count = float(state["count"])
        self._refresh()


class GoalObsNormalizer:
    """Observation and goal normalisers; builds network inputs ``[norm(obs), norm(goal)]``.

    The three adjacent float settings are keyword-only (a positional call would swap them silently).
    """

    def __init__(self, obs_dim: int, goal_dim: int, *, eps: float = 1e-2, clip: float = 5.0,
                 clip_obs: float = 200.0, enabled: bool = True) -> None:
        settings = dict(eps=eps, clip=clip, clip_obs=clip_obs, enabled=enabled)
        self.obs = RunningNormalizer(obs_dim, **settings)
        self.goal = RunningNormalizer(goal_dim, **settings)

    def update(self, obs: np.ndarray, goals: np.ndarray) -> None:
        """obs [..., obs_dim], goals [..., goal_dim] (achieved and desired goals alike)."""
        self.obs.update(obs)
        self.goal.update(goals)

    def inputs(self, obs: Tensor, goal: Tensor) -> Tensor:
        """obs [B, obs_dim], goal [B, goal_dim] -> x [B, obs_dim + goal_dim]."""
        return torch.cat([self.obs.normalize(obs), self.goal.normalize(goal)], dim=-1)

    def state_dict(self) -> dict:
        return {"obs": self.obs.state_dict(), "goal": self.goal.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.obs.load_state_dict(state["obs"])
        self.goal.load_state_dict(state["goal"])

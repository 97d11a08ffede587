"""The algorithms by name (``Config.algorithm``). A module of its own so that neither
``algorithms`` nor ``gargaml`` has to import the other's subclasses (no import cycle)."""
from __future__ import annotations

import numpy as np

from typing import Callable

from .algorithms import MTL, OffPolicyAlgorithm, SacHer
from .buffer import RewardFn
from .config import Config
from .episodes import Policy
from .gargaml import Gargaml

ALGORITHM_CLASSES: dict[str, type[OffPolicyAlgorithm]] = {"sac_her": SacHer, "mtl": MTL, "gargaml": Gargaml}


def make_algorithm(cfg: Config, obs_dim: int, goal_dim: int, action_dim: int, reward_fn: RewardFn,
                   rng: np.random.Generator,
                   scripted_policy_for: Callable[[str], Policy] | None = None) -> OffPolicyAlgorithm:
    """Instantiate ``cfg.algorithm`` (``scripted_policy_for``: task -> its scripted controller, for
    ``cfg.scripted_envs``)."""
    return ALGORITHM_CLASSES[cfg.algorithm](cfg, obs_dim, goal_dim, action_dim, reward_fn, rng,
                                            scripted_policy_for=scripted_policy_for)

"""The goal reward and its types, once (no MuJoCo here: the learner relabels
rewards for HER with these functions without loading the physics)."""
from __future__ import annotations

import numpy as np

REWARD_TYPES = ("binary", "negative")
DISTANCE_THRESHOLD = 0.05


def check_reward_type(reward_type: str) -> str:
    """`reward_type` if it is one of REWARD_TYPES; else ValueError naming the valid ones."""
    if reward_type not in REWARD_TYPES:
        raise ValueError(f"unknown reward_type {reward_type!r}; valid: {', '.join(REWARD_TYPES)}")
    return reward_type


def goal_distance(achieved_goal, desired_goal) -> np.ndarray:
    a = np.asarray(achieved_goal, dtype=np.float64)
    b = np.asarray(desired_goal, dtype=np.float64)
    return np.linalg.norm(a - b, axis=-1)


def goal_success(achieved_goal, desired_goal) -> np.ndarray:
    """`||ag - g|| <= 0.05` over the last axis (bool array, leading dims kept)."""
    return goal_distance(achieved_goal, desired_goal) <= DISTANCE_THRESHOLD


def goal_reward(achieved_goal, desired_goal, reward_type: str = "binary") -> np.ndarray:
    """The goal reward: binary 1.0 reached / 0.0 not (the paper's convention);
    reward_type="negative": 0.0 reached / -1.0 not (gymnasium-robotics' sparse)."""
    ok = goal_success(achieved_goal, desired_goal).astype(np.float64)
    return ok if check_reward_type(reward_type) == "binary" else ok - 1.0

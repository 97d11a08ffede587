"""ROS-free MuJoCo simulation of the Fetch tasks (Reach, Push, Slide, PickAndPlace).

Physics (`physics.py`) is separate from the task logic (`tasks.py`, goal
zones in `zones.py`); `env.py` holds the `FetchEnv` / `FetchVecEnv` interface of
docs/ARCHITECTURE.md. Nothing here imports rclpy or ROS messages.

The names below are loaded on first use (PEP 562), so that importing the
MuJoCo-free parts (`errors`, `reward`, `actions`, `zones`), as the learner's ROS
client does, does not load MuJoCo.
"""
from __future__ import annotations

import importlib

#: exported name -> the submodule defining it
_EXPORTS = {
    "FetchEnv": "env", "FetchVecEnv": "env",
    "validate_action": "actions",
    "SimError": "errors", "InvalidActionError": "errors", "UnknownTaskError": "errors",
    "UnknownGoalSplitError": "errors", "GoalOutOfWorkspaceError": "errors",
    "REWARD_TYPES": "reward", "DISTANCE_THRESHOLD": "reward", "check_reward_type": "reward",
    "goal_distance": "reward", "goal_reward": "reward", "goal_success": "reward",
    "TASKS": "tasks", "SPECS": "tasks", "MAX_EPISODE_STEPS": "tasks", "check_task": "tasks",
    "GOAL_SPLITS": "zones", "ZONES": "zones", "zone_of": "zones",
}

__all__ = list(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    globals()[name] = value        # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))

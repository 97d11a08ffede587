"""ROS-free MuJoCo simulation of the Fetch tasks (Reach, Push, Slide, PickAndPlace).

Physics (`physics.py`) is separate from the task logic (`tasks.py`, goal
zones in `zones.py`); `env.py` holds the `FetchEnv` / `FetchVecEnv` interface of
docs/ARCHITECTURE.md. Nothing here imports rclpy or ROS messages.
"""
from .env import FetchEnv, FetchVecEnv, validate_action
from .errors import (
    GoalOutOfWorkspaceError,
    InvalidActionError,
    SimError,
    UnknownGoalSplitError,
    UnknownTaskError,
)
from .tasks import (
    DISTANCE_THRESHOLD,
    MAX_EPISODE_STEPS,
    REWARD_TYPES,
    SPECS,
    TASKS,
    goal_distance,
    goal_reward,
    goal_success,
)
from .zones import GOAL_SPLITS, ZONES, zone_of

__all__ = [
    "TASKS", "GOAL_SPLITS", "ZONES", "REWARD_TYPES", "SPECS", "DISTANCE_THRESHOLD",
    "MAX_EPISODE_STEPS", "FetchEnv", "FetchVecEnv", "goal_reward", "goal_success",
    "goal_distance", "zone_of", "validate_action", "SimError", "InvalidActionError",
    "UnknownTaskError", "UnknownGoalSplitError", "GoalOutOfWorkspaceError",
]

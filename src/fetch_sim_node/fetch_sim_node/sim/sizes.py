"""The sizes of the simulator's arrays, defined once (standard library only, so the ROS
interface module takes them from here without loading numpy or MuJoCo)."""
from __future__ import annotations

#: dx, dy, dz, gripper: values per action
ACTION_SIZE = 4
#: x, y, z: values per goal (achieved_goal, desired_goal, a hand-published goal)
GOAL_SIZE = 3
#: grip_pos 3, gripper_state 2, grip_velp 3, gripper_vel 2
ROBOT_OBSERVATION_SIZE = 10
#: object_pos 3, object_rel_pos 3, object_rot 3, object_velp 3, object_velr 3
OBJECT_OBSERVATION_SIZE = 15


def observation_size(has_object: bool) -> int:
    """Values per observation: 10 (Reach) or 25 (the object tasks); layout in physics.py."""
    return ROBOT_OBSERVATION_SIZE + (OBJECT_OBSERVATION_SIZE if has_object else 0)

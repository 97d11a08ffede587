"""Scripted (hand-written) controllers for the Fetch tasks.

Stateless: each maps an observation dict to an action in [-1, 1]^4, so they
work on any FetchEnv (`gargaml demo` runs them, `fetch_sim_node.demo`).

- reach: proportional move of the gripper to the goal.
- push: go above a point behind the object (on the far side from the goal),
  lower to pushing height, push along the object-to-goal line with a lateral
  correction, back off and re-approach when misaligned.
- pick_and_place: open, move above the object, lower, close, carry to the goal.
- slide: as push to a point behind the puck, then a two-step strike along the
  puck-to-goal line at a speed from the distance to go (most goals are beyond the
  arm's reach), hands off while the puck slides; a puck that stops short is struck again.
"""
from __future__ import annotations

import numpy as np

ACTION_SCALE = 0.05  # metres per unit action


def _to_action(delta, gain: float = 1.0, grip: float = 0.0) -> np.ndarray:
    a = np.empty(4)
    a[:3] = np.clip(np.asarray(delta) * (gain / ACTION_SCALE), -1.0, 1.0)
    a[3] = grip
    return a


def reach(obs: dict) -> np.ndarray:
    """Move the gripper straight to the goal."""
    grip = obs["observation"][:3]
    return _to_action(obs["desired_goal"] - grip, gain=1.0)


def push(obs: dict) -> np.ndarray:
    o = obs["observation"]
    grip, obj, goal = o[:3], o[3:6], obs["desired_goal"]
    to_goal = goal[:2] - obj[:2]
    dist = float(np.linalg.norm(to_goal))
    if dist < 0.01:
        return np.zeros(4)
    u = to_goal / dist
    rel = grip[:2] - obj[:2]
    along = float(rel @ u)                 # < 0: gripper behind the object
    lateral = rel - along * u
    lat = float(np.linalg.norm(lateral))
    push_z = obj[2] - 0.005
    safe_z = obj[2] + 0.07
    behind = obj[:2] - u * 0.055
    if along < -0.035 and lat < 0.015 and grip[2] < obj[2] + 0.02:
        # aligned and low: push towards the goal, correcting the lateral offset
        speed = min(dist, 0.04)
        target_xy = grip[:2] + u * speed - lateral
        return _to_action([target_xy[0] - grip[0], target_xy[1] - grip[1], push_z - grip[2]])
    return _approach(grip, behind, rel, along, push_z, safe_z, lower_within=0.012)


def _approach(grip, behind, rel, along: float, push_z: float, safe_z: float, lower_within: float) -> np.ndarray:
    """Get the gripper to `behind` (x-y) at `push_z` without touching the object: lower once
    within `lower_within` of it, else lift clear when low and near (or in front of) the object,
    else travel above at `safe_z`. rel: gripper - object (x-y); along: rel on the push line."""
    xy_err = behind - grip[:2]
    if np.linalg.norm(xy_err) < lower_within:
        return _to_action([xy_err[0], xy_err[1], push_z - grip[2]])   # lower
    if grip[2] < safe_z - 0.01 and (np.linalg.norm(rel) < 0.08 or along > -0.03):
        return _to_action([0.0, 0.0, safe_z + 0.01 - grip[2]])       # lift clear first
    return _to_action([xy_err[0], xy_err[1], safe_z - grip[2]])       # travel above


def pick_and_place(obs: dict) -> np.ndarray:
    o = obs["observation"]
    grip, obj, goal = o[:3], o[3:6], obs["desired_goal"]
    fingers = o[9] + o[10]
    rel = obj - grip
    xy = float(np.linalg.norm(rel[:2]))
    held = xy < 0.02 and abs(rel[2]) < 0.02 and fingers < 0.06
    if held:
        return _to_action(goal - obj, grip=-1.0)                     # carry, closed
    if xy > 0.01:
        z = max(obj[2] + 0.06, grip[2]) if xy > 0.03 else obj[2] + 0.06
        return _to_action([rel[0], rel[1], z - grip[2]], grip=1.0)  # above, open
    if rel[2] < -0.005:
        return _to_action([rel[0], rel[1], rel[2]], grip=1.0)        # lower, open
    return _to_action([rel[0], rel[1], rel[2]], grip=-1.0)          # close


# Slide strike: two steps at action speed s, the first closing the 5 cm gap to the puck, the
# second pushing it (a third adds nothing: the puck has left the gripper). Measured on this
# simulator along +x (puck travel in metres at s = 0.4, 0.6, 0.8, 1.0: 0.095, 0.256, 0.435,
# 0.698; along -30 degrees 0.13, 0.26, 0.45, 0.65). A one-step strike at s = 1 gives only
# 0.40 m, so two steps reach the far goals (zone D: median 0.57 m, 18 % beyond 0.69 m).
# The speed for a distance is the inverse of that table, linearly interpolated.
SLIDE_TRAVEL_M = (0.0, 0.095, 0.256, 0.435, 0.698)
SLIDE_SPEED = (0.33, 0.40, 0.60, 0.80, 1.00)
SLIDING = 0.002  # puck speed (metres per step) above which the controller keeps off it


def slide_strike_speed(dist: float) -> float:
    """Action speed of a two-step strike that slides the puck `dist` metres (1 beyond reach)."""
    return float(np.interp(dist, SLIDE_TRAVEL_M, SLIDE_SPEED))


def slide(obs: dict) -> np.ndarray:
    o = obs["observation"]
    grip, obj, goal = o[:3], o[3:6], obs["desired_goal"]
    obj_vel = o[14:17] + o[20:23]          # the observation's object velocity is gripper-relative
    to_goal = goal[:2] - obj[:2]
    dist = float(np.linalg.norm(to_goal))
    rel = grip[:2] - obj[:2]
    push_z = obj[2] - 0.005
    safe_z = obj[2] + 0.07
    u = to_goal / max(dist, 1e-9)
    along = float(rel @ u)
    lateral = rel - along * u
    low = abs(grip[2] - push_z) < 0.01
    speed = slide_strike_speed(dist)
    if np.linalg.norm(obj_vel[:2]) > SLIDING or dist < 0.02:
        if low and -0.045 < along < -0.015 and np.linalg.norm(lateral) < 0.015 and dist >= 0.02:
            a = np.zeros(4)
            a[:2] = u * speed                # the strike's second step: the gripper is still on the puck
            return a
        if grip[2] < safe_z - 0.01 and np.linalg.norm(rel) < 0.1:
            return _to_action([0.0, 0.0, safe_z - grip[2]])         # clear of the sliding puck
        return np.zeros(4)
    behind = obj[:2] - u * 0.05
    if np.linalg.norm(behind - grip[:2]) < 0.01 and low:
        # behind the puck and low: strike (striking while still lowering sends it off the line)
        a = np.zeros(4)
        a[:2] = u * speed - lateral / ACTION_SCALE
        return np.clip(a, -1.0, 1.0)
    return _approach(grip, behind, rel, along, push_z, safe_z, lower_within=0.01)


POLICIES = {"FetchReach": reach, "FetchPush": push, "FetchPickAndPlace": pick_and_place,
            "FetchSlide": slide}


def policy_for(task: str):
    """The scripted controller of `task` (KeyError for an unknown task)."""
    if task not in POLICIES:
        raise KeyError(f"no scripted controller for {task}; available: {', '.join(POLICIES)}")
    return POLICIES[task]


def batch_policy_for(task: str):
    """`policy_for(task)` over a batch: (obs [N, obs_dim], goal [N, 3]) -> actions [N, 4]."""
    controller = policy_for(task)

    def act(obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        return np.stack([controller({"observation": o, "desired_goal": g}) for o, g in zip(obs, goal)])
    return act


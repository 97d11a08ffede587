"""Conversions between the simulator's numpy state and gargaml_msgs messages.

Shared by the node (fills messages) and the learner-side client (reads them).
Sequence fields are filled through `array.array` from raw bytes and read with
`np.frombuffer`, which is ~1 us per field instead of a per-element Python loop.
"""
from __future__ import annotations

import array

import numpy as np

from gargaml_msgs.msg import GripperCommandArray, Observation, ObservationArray

from .interface import GOAL_SIZE


def f64(values) -> array.array:
    return array.array("d", np.ascontiguousarray(values, dtype=np.float64).tobytes())


def f32(values) -> array.array:
    return array.array("f", np.ascontiguousarray(values, dtype=np.float32).tobytes())


def u32(values) -> array.array:
    return array.array("I", np.ascontiguousarray(values, dtype=np.uint32).tobytes())


def fill_observation_array(msg: ObservationArray, host, idx: np.ndarray) -> ObservationArray:
    """Rows `idx` of `host` (a SimHost) into `msg` (header/seq/accepted set by the caller)."""
    msg.task = host.task
    msg.goal_split = host.goal_split
    msg.reward_type = host.reward_type
    msg.num_envs = host.num_envs
    msg.observation_size = host.observation_size
    msg.max_episode_steps = host.max_episode_steps
    # fast path only for the identity order: a permutation of all rows must be reordered
    all_rows = len(idx) == host.num_envs and bool(np.all(idx == np.arange(host.num_envs)))
    o = host.obs
    msg.env_index = u32(idx)
    if all_rows:
        msg.observation = f64(o["observation"])
        msg.achieved_goal = f64(o["achieved_goal"])
        msg.desired_goal = f64(o["desired_goal"])
        msg.reward = f64(host.reward)
        msg.success = host.success.tolist()
        msg.is_first = host.is_first.tolist()
        msg.episode = u32(host.episode)
        msg.step = u32(host.step_count)
    else:
        msg.observation = f64(o["observation"][idx])
        msg.achieved_goal = f64(o["achieved_goal"][idx])
        msg.desired_goal = f64(o["desired_goal"][idx])
        msg.reward = f64(host.reward[idx])
        msg.success = host.success[idx].tolist()
        msg.is_first = host.is_first[idx].tolist()
        msg.episode = u32(host.episode[idx])
        msg.step = u32(host.step_count[idx])
    msg.rejected_commands = host.counters.commands_rejected
    return msg


def fill_observation(msg: Observation, host, i: int) -> Observation:
    """Instance `i` of `host` into a per-instance Observation (float32)."""
    o = host.obs
    msg.env_index = int(i)
    msg.task = host.task
    msg.observation = f32(o["observation"][i])
    msg.achieved_goal = o["achieved_goal"][i].astype(np.float32)
    msg.desired_goal = o["desired_goal"][i].astype(np.float32)
    msg.reward = float(host.reward[i])
    msg.success = bool(host.success[i])
    msg.is_first = bool(host.is_first[i])
    msg.episode = int(max(host.episode[i], 0))
    msg.step = int(host.step_count[i])
    msg.command_seq = int(host.command_seq[i])
    return msg


def observation_array_to_numpy(msg: ObservationArray) -> dict:
    """An ObservationArray as numpy arrays: observation [n, obs], achieved_goal /
    desired_goal [n, 3], reward [n], success / is_first [n] bool, episode / step /
    env_index [n]."""
    n = len(msg.env_index)
    return {
        "env_index": np.frombuffer(msg.env_index, dtype=np.uint32).astype(np.int64),
        "observation": np.frombuffer(msg.observation, dtype=np.float64).reshape(n, -1),
        "achieved_goal": np.frombuffer(msg.achieved_goal, dtype=np.float64).reshape(n, GOAL_SIZE),
        "desired_goal": np.frombuffer(msg.desired_goal, dtype=np.float64).reshape(n, GOAL_SIZE),
        "reward": np.frombuffer(msg.reward, dtype=np.float64),
        "success": np.array(msg.success, dtype=bool),
        "is_first": np.array(msg.is_first, dtype=bool),
        "episode": np.frombuffer(msg.episode, dtype=np.uint32).astype(np.int64),
        "step": np.frombuffer(msg.step, dtype=np.uint32).astype(np.int64),
    }


def make_command_array(seq: int, op: int, actions=None, env_indices=None,
                       seed: int | None = None) -> GripperCommandArray:
    msg = GripperCommandArray()
    msg.seq = int(seq)
    msg.op = int(op)
    msg.seed = -1 if seed is None else int(seed)
    if env_indices is not None:
        msg.env_indices = u32(env_indices)
    if actions is not None:
        msg.actions = f64(actions)
    return msg

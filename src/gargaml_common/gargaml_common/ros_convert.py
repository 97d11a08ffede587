"""Conversions between numpy arrays and gargaml_msgs messages, for every side of the topics.

The simulator node fills its replies with the packers (`f64`, `f32`, `u32`); the learner's
client reads them with `observation_array_to_numpy` and builds commands with
`make_command_array`. Sequence fields are filled through `array.array` from raw bytes and
read with `np.frombuffer`, which is ~1 us per field instead of a per-element Python loop.
Nothing here knows the simulator: sizes the messages do not carry (values per goal) are the
caller's to give.
"""
from __future__ import annotations

import array

import numpy as np

from gargaml_msgs.msg import GripperCommandArray, ObservationArray


def f64(values) -> array.array:
    """`values` as a float64 sequence field (flattened, C order)."""
    return array.array("d", np.ascontiguousarray(values, dtype=np.float64).tobytes())


def f32(values) -> array.array:
    """`values` as a float32 sequence field (flattened, C order)."""
    return array.array("f", np.ascontiguousarray(values, dtype=np.float32).tobytes())


def u32(values) -> array.array:
    """`values` as a uint32 sequence field (flattened, C order)."""
    return array.array("I", np.ascontiguousarray(values, dtype=np.uint32).tobytes())


def observation_array_to_numpy(msg: ObservationArray, *, goal_size: int) -> dict:
    """An ObservationArray of n rows as numpy arrays: observation [n, obs], achieved_goal /
    desired_goal [n, goal_size], reward [n], success / is_first [n] bool, episode / step /
    env_index [n] int64. A goal field that is not n * goal_size long raises ValueError."""
    n = len(msg.env_index)
    return {
        "env_index": np.frombuffer(msg.env_index, dtype=np.uint32).astype(np.int64),
        "observation": np.frombuffer(msg.observation, dtype=np.float64).reshape(n, -1),
        "achieved_goal": np.frombuffer(msg.achieved_goal, dtype=np.float64).reshape(n, goal_size),
        "desired_goal": np.frombuffer(msg.desired_goal, dtype=np.float64).reshape(n, goal_size),
        "reward": np.frombuffer(msg.reward, dtype=np.float64),
        "success": np.array(msg.success, dtype=bool),
        "is_first": np.array(msg.is_first, dtype=bool),
        "episode": np.frombuffer(msg.episode, dtype=np.uint32).astype(np.int64),
        "step": np.frombuffer(msg.step, dtype=np.uint32).astype(np.int64),
    }


def make_command_array(seq: int, op: int, actions=None, env_indices=None,
                       seed: int | None = None) -> GripperCommandArray:
    """A GripperCommandArray: `actions` [n, action size] flattened, `env_indices` [n] (None: all
    instances), seed None -> -1 (unseeded)."""
    msg = GripperCommandArray()
    msg.seq = int(seq)
    msg.op = int(op)
    msg.seed = -1 if seed is None else int(seed)
    if env_indices is not None:
        msg.env_indices = u32(env_indices)
    if actions is not None:
        msg.actions = f64(actions)
    return msg

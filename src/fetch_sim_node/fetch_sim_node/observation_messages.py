"""The simulator host's state into Observation / ObservationArray messages (the node's replies).

The packers and the reading side are shared with the learner (`gargaml_common.ros_convert`);
these two fill functions know the `SimHost` and are the node's own.
"""
from __future__ import annotations

import numpy as np

from gargaml_common.ros_convert import f32, f64, u32
from gargaml_msgs.msg import Observation, ObservationArray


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

"""The simulator host's state into the node's messages: Observation / ObservationArray (its
replies), SimStatus, and the refusal fields of an ObservationArray / SetTask / Reset response.

The packers and the reading side are shared with the learner (`gargaml_common.ros_convert`);
these fill functions know the `SimHost` and are the node's own.
"""
from __future__ import annotations

import numpy as np

from gargaml_common.ros_convert import f32, f64, u32
from gargaml_msgs.msg import Observation, ObservationArray, SimStatus

from .commands import error_code, refusal_text


def fill_observation_array(msg: ObservationArray, host, idx: np.ndarray) -> ObservationArray:
    """Rows `idx` of `host` (a SimHost) into `msg` (header/seq/accepted set by the caller)."""
    msg.task = host.task
    msg.goal_split = host.goal_split
    msg.reward_type = host.reward_type
    msg.num_envs = host.num_envs
    msg.observation_size = host.observation_size
    msg.max_episode_steps = host.max_episode_steps
    # every row in order is a view (no fancy-index copy); any other order or subset is gathered
    all_rows = len(idx) == host.num_envs and bool(np.all(idx == np.arange(host.num_envs)))
    rows = slice(None) if all_rows else idx
    o = host.obs
    msg.env_index = u32(idx)
    msg.observation = f64(o["observation"][rows])
    msg.achieved_goal = f64(o["achieved_goal"][rows])
    msg.desired_goal = f64(o["desired_goal"][rows])
    msg.reward = f64(host.reward[rows])
    msg.success = host.success[rows].tolist()
    msg.is_first = host.is_first[rows].tolist()
    msg.episode = u32(host.episode[rows])
    msg.step = u32(host.step_count[rows])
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


def fill_refusal(msg, refusal: BaseException | None):
    """The outcome fields of an ObservationArray reply (accepted) or a SetTask / Reset response
    (success): ERROR_NONE when `refusal` is None, else its error code and text."""
    ok = refusal is None
    if isinstance(msg, ObservationArray):
        msg.accepted = ok
    else:
        msg.success = ok
    msg.error = ObservationArray.ERROR_NONE if ok else error_code(refusal)
    msg.message = "" if ok else refusal_text(refusal)
    return msg


def fill_sim_status(msg: SimStatus, host, mode: str, images_enabled: bool, last_warning: str) -> SimStatus:
    """The health counters of `host` (a SimHost) into `msg` (header set by the caller)."""
    c = host.counters
    msg.task = host.task
    msg.goal_split = host.goal_split
    msg.mode = mode
    msg.num_envs = host.num_envs
    msg.env_steps = c.env_steps
    msg.resets = c.resets
    msg.commands_rejected = c.commands_rejected
    msg.commands_clipped = c.commands_clipped
    msg.goals_refused = c.goals_refused
    msg.callback_errors = c.callback_errors
    msg.images_enabled = images_enabled
    msg.last_warning = last_warning
    return msg

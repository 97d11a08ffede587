"""Whole episodes from the Transition messages of one or more bags (offline training).

``read_transitions(bag_paths)`` reads ``gargaml_msgs/msg/Transition`` messages
on ``/gargaml/transition``, groups them by (run_id, task, env_index, episode)
(and is_eval, so evaluation and training episodes never mix),
orders each group by ``step`` and rebuilds the episode arrays the replay buffer
stores::

    obs            [T+1, obs_dim]  observation of steps 0..T-1, then the last next_observation
    achieved_goal  [T+1, 3]        likewise from achieved_goal / next_achieved_goal
    desired_goal   [3]             the episode's goal (step 0)
    actions        [T, 4]
    rewards        [T], successes [T]

An episode is complete when its steps are exactly 0..T-1 and the last one has
``done``; incomplete groups (a run killed mid-episode, a lost file) are dropped
and reported in ``.dropped`` unless ``include_partial=True``. Identical
duplicate transitions are ignored; conflicting duplicates drop the episode.
Damaged bags are read as far as they can be (see reader.py) and their reports
are kept in ``.bag_reports``. Messages are decoded by rosbags from the
definition embedded in the bag, so bags of older Transition definitions read too;
``encode_transition_cdr`` serialises with rosbags' typestore.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Iterable

import numpy as np

from .errors import BagError
from .reader import open_bag
from fetch_sim_node.interface import TRANSITION_TOPIC, TRANSITION_TYPE


@dataclass
class Episode:
    run_id: str
    task: str
    env_index: int
    episode: int
    is_eval: bool
    obs: np.ndarray
    achieved_goal: np.ndarray
    desired_goal: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    successes: np.ndarray
    complete: bool = True
    first_timestamp: int = 0

    @property
    def T(self) -> int:
        return int(self.actions.shape[0])

    @property
    def key(self) -> tuple[str, str, int, int]:
        return (self.run_id, self.task, self.env_index, self.episode)


@dataclass
class DroppedEpisode:
    key: tuple[str, str, int, int]  # (run_id, task, env_index, episode)
    steps: list[int]
    reason: str


class BagEpisodes(list):
    """A list of `Episode` with `.dropped`, `.duplicates` and `.bag_reports`."""

    def __init__(self, items=(), dropped=None, duplicates: int = 0, bag_reports=None,
                 transitions: int = 0) -> None:
        super().__init__(items)
        self.dropped: list[DroppedEpisode] = list(dropped or [])
        self.duplicates = duplicates
        self.bag_reports: dict[str, str] = dict(bag_reports or {})
        self.transitions = transitions

    @property
    def items(self) -> list[Episode]:
        """The episodes as a plain list."""
        return list(self)

    def by_task(self) -> dict[str, list[Episode]]:
        out: dict[str, list[Episode]] = {}
        for ep in self:
            out.setdefault(ep.task, []).append(ep)
        return out

    def summary(self) -> str:
        tasks = {t: len(e) for t, e in sorted(self.by_task().items())}
        text = (f"{len(self)} episodes ({', '.join(f'{t}: {n}' for t, n in tasks.items()) or 'none'}) "
                f"from {self.transitions} transitions; dropped {len(self.dropped)} incomplete")
        if self.duplicates:
            text += f"; ignored {self.duplicates} duplicate transitions"
        return text


@lru_cache(maxsize=1)  # one lookup, not one per message
def _transition_types():
    """The rosbags classes of Transition and its header, from the project's .msg files."""
    from .definitions import default_registry

    reg = default_registry()
    reg.ensure(TRANSITION_TYPE)
    types = reg.typestore.types
    return (reg.typestore, types[TRANSITION_TYPE], types["std_msgs/msg/Header"],
            types["builtin_interfaces/msg/Time"])


def encode_transition_cdr(*, run_id: str, task: str, env_index: int, episode: int, step: int,
                          observation, achieved_goal, desired_goal, action, reward: float,
                          next_observation, next_achieved_goal, success: bool, done: bool,
                          is_eval: bool = False, stamp_ns: int = 0, frame_id: str = "") -> bytes:
    """CDR bytes of a gargaml_msgs/msg/Transition from plain values / numpy arrays, without rclpy.

    Serialised by rosbags' typestore (zero padding bytes; rclpy's serialize_message leaves
    them uninitialised, so its bytes can differ there, never its decoded message). For the
    ROS-free training loop: ``writer.write(topic, encode_transition_cdr(...))``."""
    store, Transition, Header, Time = _transition_types()
    f32 = np.float32
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    try:  # the arrays too: a wrong size or type is the caller's bad input
        msg = Transition(
            header=Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame_id),
            run_id=run_id, task=task, env_index=int(env_index), episode=int(episode), step=int(step),
            observation=np.asarray(observation, f32).ravel(), achieved_goal=np.asarray(achieved_goal, f32),
            desired_goal=np.asarray(desired_goal, f32), action=np.asarray(action, f32),
            reward=float(reward), next_observation=np.asarray(next_observation, f32).ravel(),
            next_achieved_goal=np.asarray(next_achieved_goal, f32),
            success=bool(success), done=bool(done), is_eval=bool(is_eval))
        return bytes(store.serialize_cdr(msg, TRANSITION_TYPE))
    except Exception as exc:
        raise BagError(f"cannot serialise a Transition (step {step} of episode {episode}): "
                       f"{type(exc).__name__}: {exc}") from None


def _as_paths(bag_paths) -> list[Path]:
    if isinstance(bag_paths, (str, os.PathLike)):
        return [Path(bag_paths)]
    return [Path(p) for p in bag_paths]


def _same(a, b) -> bool:
    return (a.done == b.done and a.success == b.success and float(a.reward) == float(b.reward)
            and np.array_equal(a.observation, b.observation)
            and np.array_equal(a.next_observation, b.next_observation)
            and np.array_equal(a.action, b.action))


@dataclass
class _Groups:
    """Transitions grouped by episode while reading, before they become Episodes."""

    steps: dict = field(default_factory=dict)  # key -> {step: message}
    first_ts: dict = field(default_factory=dict)  # key -> earliest receive time
    conflicts: set = field(default_factory=set)
    duplicates: int = 0
    count: int = 0

    def add(self, msg, ts: int) -> None:
        # is_eval too, so that evaluation and training episodes never mix even if numbered alike
        key = (msg.run_id, msg.task, int(msg.env_index), int(msg.episode), bool(msg.is_eval))
        steps = self.steps.setdefault(key, {})
        step = int(msg.step)
        old = steps.get(step)
        if old is not None:
            if _same(old, msg):
                self.duplicates += 1
                return
            self.conflicts.add(key)
        steps[step] = msg
        if key not in self.first_ts or ts < self.first_ts[key]:
            self.first_ts[key] = ts


def _read_bag(path: Path, topic: str, groups: _Groups, include_eval: bool,
              task_filter: set[str] | None) -> str | None:
    """Add the bag's transitions to `groups`; returns its report when it is damaged."""
    bag = open_bag(path)
    info = bag.topics.get(topic)
    if info is not None:
        if info.type != TRANSITION_TYPE:
            raise BagError(f"{path}: topic {topic} holds {info.type!r} messages, "
                           f"expected {TRANSITION_TYPE}")
        for _topic, _type, ts, msg in bag.messages(topics=[topic]):
            groups.count += 1
            try:
                if (include_eval or not msg.is_eval) and (task_filter is None or msg.task in task_filter):
                    groups.add(msg, ts)
            except AttributeError as exc:  # the bag's own definition of the type lacks a field
                raise BagError(f"{path}: the {TRANSITION_TYPE} message at {ts} has no field "
                               f"{exc.name!r}: the bag defines the type differently") from None
    return bag.report() if bag.damaged else None


def _drop_reason(key, steps: dict, conflicts: set) -> str | None:
    order = sorted(steps)
    if key in conflicts:
        return "conflicting duplicate transitions"
    if order != list(range(len(order))):
        missing = sorted(set(range(order[-1] + 1)) - set(order))
        return f"missing steps {missing[:10]}{'...' if len(missing) > 10 else ''}"
    if not steps[order[-1]].done:
        return f"no done flag after step {order[-1]} (episode cut off)"
    return None


def _episode(key, msgs: list, complete: bool, first_ts: int) -> Episode:
    T = len(msgs)
    obs = np.empty((T + 1, len(msgs[0].observation)), dtype=np.float32)
    ag = np.empty((T + 1, 3), dtype=np.float32)
    for i, m in enumerate(msgs):
        obs[i] = m.observation
        ag[i] = m.achieved_goal
    obs[T] = msgs[-1].next_observation
    ag[T] = msgs[-1].next_achieved_goal
    return Episode(
        run_id=key[0], task=key[1], env_index=key[2], episode=key[3], is_eval=bool(msgs[0].is_eval),
        obs=obs, achieved_goal=ag,
        desired_goal=np.asarray(msgs[0].desired_goal, dtype=np.float32).copy(),
        actions=np.stack([np.asarray(m.action, dtype=np.float32) for m in msgs]),
        rewards=np.array([m.reward for m in msgs], dtype=np.float32),
        successes=np.array([m.success for m in msgs], dtype=bool),
        complete=complete, first_timestamp=first_ts)


def read_transitions(bag_paths: str | os.PathLike | Iterable[str | os.PathLike], *,
                     include_partial: bool = False, include_eval: bool = True,
                     tasks: Iterable[str] | None = None,
                     topic: str = TRANSITION_TOPIC) -> BagEpisodes:
    """Rebuild episodes from the Transition messages of the given bags (see module doc)."""
    task_filter = set(tasks) if tasks is not None else None
    groups = _Groups()
    reports: dict[str, str] = {}
    for path in _as_paths(bag_paths):
        report = _read_bag(path, topic, groups, include_eval, task_filter)
        if report is not None:
            reports[str(path)] = report
    episodes: list[Episode] = []
    dropped: list[DroppedEpisode] = []
    for key in sorted(groups.steps, key=lambda k: (groups.first_ts[k], k)):
        steps = groups.steps[key]
        order = sorted(steps)
        reason = _drop_reason(key, steps, groups.conflicts)
        dims = {len(steps[s].observation) for s in order} | {len(steps[s].next_observation) for s in order}
        if reason is None and len(dims) != 1:
            reason = f"inconsistent observation sizes {sorted(dims)}"
        if reason is not None:
            dropped.append(DroppedEpisode(key=key[:4], steps=order, reason=reason))
            if not include_partial or len(dims) != 1:
                continue
        episodes.append(_episode(key, [steps[s] for s in order], reason is None, groups.first_ts[key]))
    return BagEpisodes(episodes, dropped=dropped, duplicates=groups.duplicates, bag_reports=reports,
                       transitions=groups.count)


def episode_to_transitions(ep: Episode, run_id: str | None = None, stamp_ns: int = 0):
    """The rclpy-free inverse: rosbags Transition objects of an episode (tests, tools)."""
    _store, Transition, Header, Time = _transition_types()
    out = []
    for t in range(ep.T):
        ns = stamp_ns + t
        out.append(Transition(
            header=Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=""),
            run_id=run_id if run_id is not None else ep.run_id, task=ep.task,
            env_index=ep.env_index, episode=ep.episode, step=t,
            observation=np.asarray(ep.obs[t], dtype=np.float32),
            achieved_goal=np.asarray(ep.achieved_goal[t], dtype=np.float32),
            desired_goal=np.asarray(ep.desired_goal, dtype=np.float32),
            action=np.asarray(ep.actions[t], dtype=np.float32),
            reward=float(ep.rewards[t]),
            next_observation=np.asarray(ep.obs[t + 1], dtype=np.float32),
            next_achieved_goal=np.asarray(ep.achieved_goal[t + 1], dtype=np.float32),
            success=bool(ep.successes[t]), done=t == ep.T - 1, is_eval=ep.is_eval))
    return out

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
are kept in ``.bag_reports``.
"""
from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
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


class Episodes(list):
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


_U32 = struct.Struct("<I")
_3U32 = struct.Struct("<III")


def decode_transition_cdr(data: bytes) -> SimpleNamespace:
    """Fast decoder of a little-endian CDR gargaml_msgs/msg/Transition (the current definition).

    Equivalent to rosbags' deserialize_cdr for the fields read_transitions uses;
    the test suite checks it against rosbags. Raises ValueError on malformed data.
    """
    try:
        return _decode_transition_cdr(data)
    except (struct.error, IndexError, TypeError, UnicodeDecodeError) as exc:
        raise ValueError(f"malformed Transition CDR: {exc}") from None


def _decode_transition_cdr(data: bytes) -> SimpleNamespace:
    if data[0:2] != b"\x00\x01":
        raise ValueError("not little-endian CDR")
    buf = memoryview(data)
    pos = 4 + 8  # encapsulation header, header.stamp (int32 sec, uint32 nanosec)
    strings = []
    for _ in range(3):  # header.frame_id, run_id, task
        pos = (pos + 3) & ~3
        (n,) = _U32.unpack_from(buf, pos)
        pos += 4
        strings.append(bytes(buf[pos:pos + n - 1]).decode() if n else "")
        pos += n
    pos = (pos + 3) & ~3
    env_index, episode, step = _3U32.unpack_from(buf, pos)
    pos += 12
    (n_obs,) = _U32.unpack_from(buf, pos)
    pos += 4
    obs = np.frombuffer(buf, np.float32, n_obs, pos)
    pos += 4 * n_obs
    fixed = np.frombuffer(buf, np.float32, 11, pos)  # achieved 3, desired 3, action 4, reward
    pos += 4 * 11
    (n_next,) = _U32.unpack_from(buf, pos)
    pos += 4
    nxt = np.frombuffer(buf, np.float32, n_next + 3, pos)
    pos += 4 * (n_next + 3)
    if pos + 3 > len(buf):
        raise ValueError("Transition CDR too short")
    return SimpleNamespace(
        run_id=strings[1], task=strings[2], env_index=env_index, episode=episode, step=step,
        observation=obs, achieved_goal=fixed[0:3], desired_goal=fixed[3:6], action=fixed[6:10],
        reward=float(fixed[10]), next_observation=nxt[:n_next], next_achieved_goal=nxt[n_next:],
        success=bool(buf[pos]), done=bool(buf[pos + 1]), is_eval=bool(buf[pos + 2]))


def _pad4(parts: list, size: int) -> int:
    pad = (-size) & 3
    if pad:
        parts.append(b"\x00" * pad)
    return size + pad


def encode_transition_cdr(*, run_id: str, task: str, env_index: int, episode: int, step: int,
                          observation, achieved_goal, desired_goal, action, reward: float,
                          next_observation, next_achieved_goal, success: bool, done: bool,
                          is_eval: bool = False, stamp_ns: int = 0, frame_id: str = "") -> bytes:
    """CDR bytes of a gargaml_msgs/msg/Transition from plain values / numpy arrays, without rclpy.

    Byte-identical to rosbags' serialize_cdr (zero padding) and decoded by rclpy's
    deserialize_message to the same message (rclpy's own serialize_message leaves
    the alignment padding bytes uninitialised, so its bytes can differ there); the
    tests check both. Fast path for writing transitions from the ROS-free training
    loop: ``writer.write(topic, encode_transition_cdr(...))``."""
    parts = [b"\x00\x01\x00\x00",
             struct.pack("<iI", int(stamp_ns // 1_000_000_000), int(stamp_ns % 1_000_000_000))]
    size = 8  # relative to the end of the encapsulation header
    for text in (frame_id, run_id, task):
        raw = text.encode()
        size = _pad4(parts, size)
        parts.append(_U32.pack(len(raw) + 1))
        parts.append(raw + b"\x00")
        size += 4 + len(raw) + 1
    size = _pad4(parts, size)
    obs = np.ascontiguousarray(observation, dtype="<f4").ravel()
    nxt = np.ascontiguousarray(next_observation, dtype="<f4").ravel()
    fixed = np.empty(11, dtype="<f4")
    fixed[0:3] = achieved_goal
    fixed[3:6] = desired_goal
    fixed[6:10] = action
    fixed[10] = reward
    parts += [_3U32.pack(int(env_index), int(episode), int(step)), _U32.pack(obs.size), obs.tobytes(),
              fixed.tobytes(), _U32.pack(nxt.size), nxt.tobytes(),
              np.asarray(next_achieved_goal, dtype="<f4").reshape(3).tobytes(),
              bytes((bool(success), bool(done), bool(is_eval)))]
    return b"".join(parts)


def _as_paths(bag_paths) -> list[Path]:
    if isinstance(bag_paths, (str, os.PathLike)):
        return [Path(bag_paths)]
    return [Path(p) for p in bag_paths]


def _same(a, b) -> bool:
    return (a.done == b.done and a.success == b.success and float(a.reward) == float(b.reward)
            and np.array_equal(a.observation, b.observation)
            and np.array_equal(a.next_observation, b.next_observation)
            and np.array_equal(a.action, b.action))


def read_transitions(bag_paths: str | os.PathLike | Iterable[str | os.PathLike], *,
                     include_partial: bool = False, include_eval: bool = True,
                     tasks: Iterable[str] | None = None,
                     topic: str = TRANSITION_TOPIC) -> Episodes:
    """Rebuild episodes from the Transition messages of the given bags (see module doc)."""
    task_filter = set(tasks) if tasks is not None else None
    groups: dict[tuple, dict[int, object]] = {}
    first_ts: dict[tuple, int] = {}
    conflicts: set[tuple] = set()
    duplicates = 0
    count = 0
    reports: dict[str, str] = {}
    for path in _as_paths(bag_paths):
        bag = open_bag(path)
        if bag.damaged:
            reports[str(path)] = bag.report()
        info = bag.topics.get(topic)
        if info is None:
            continue
        if info.type != TRANSITION_TYPE:
            raise BagError(f"{path}: topic {topic} holds {info.type!r} messages, "
                           f"expected {TRANSITION_TYPE}")
        from .definitions import default_registry

        fast = info.type_hash == default_registry().rihs01(TRANSITION_TYPE)
        for _topic, _type, ts, msg in bag.messages(topics=[topic], raw=fast):
            if fast:
                try:
                    msg = decode_transition_cdr(msg)
                except ValueError as exc:
                    raise BagError(f"{path}: malformed Transition message at {ts}: {exc}") from None
            count += 1
            if not include_eval and msg.is_eval:
                continue
            if task_filter is not None and msg.task not in task_filter:
                continue
            # is_eval too, so that evaluation and training episodes never mix even if numbered alike
            key = (msg.run_id, msg.task, int(msg.env_index), int(msg.episode), bool(msg.is_eval))
            steps = groups.setdefault(key, {})
            step = int(msg.step)
            old = steps.get(step)
            if old is not None:
                if _same(old, msg):
                    duplicates += 1
                    continue
                conflicts.add(key)
            steps[step] = msg
            if key not in first_ts or ts < first_ts[key]:
                first_ts[key] = ts
    episodes: list[Episode] = []
    dropped: list[DroppedEpisode] = []
    for key in sorted(groups, key=lambda k: (first_ts[k], k)):
        steps = groups[key]
        order = sorted(steps)
        T = len(order)
        reason = None
        if key in conflicts:
            reason = "conflicting duplicate transitions"
        elif order != list(range(T)):
            missing = sorted(set(range(order[-1] + 1)) - set(order))
            reason = f"missing steps {missing[:10]}{'...' if len(missing) > 10 else ''}"
        elif not steps[order[-1]].done:
            reason = f"no done flag after step {order[-1]} (episode cut off)"
        dims = {len(steps[s].observation) for s in order} | {len(steps[s].next_observation) for s in order}
        if reason is None and len(dims) != 1:
            reason = f"inconsistent observation sizes {sorted(dims)}"
        if reason is not None:
            dropped.append(DroppedEpisode(key=key[:4], steps=order, reason=reason))
            if not include_partial or len(dims) != 1:
                continue
        msgs = [steps[s] for s in order]
        obs = np.empty((T + 1, len(msgs[0].observation)), dtype=np.float32)
        ag = np.empty((T + 1, 3), dtype=np.float32)
        for i, m in enumerate(msgs):
            obs[i] = m.observation
            ag[i] = m.achieved_goal
        obs[T] = msgs[-1].next_observation
        ag[T] = msgs[-1].next_achieved_goal
        episodes.append(Episode(
            run_id=key[0], task=key[1], env_index=key[2], episode=key[3],
            is_eval=bool(msgs[0].is_eval),
            obs=obs, achieved_goal=ag,
            desired_goal=np.asarray(msgs[0].desired_goal, dtype=np.float32).copy(),
            actions=np.stack([np.asarray(m.action, dtype=np.float32) for m in msgs]),
            rewards=np.array([m.reward for m in msgs], dtype=np.float32),
            successes=np.array([m.success for m in msgs], dtype=bool),
            complete=reason is None, first_timestamp=first_ts[key]))
    return Episodes(episodes, dropped=dropped, duplicates=duplicates, bag_reports=reports,
                    transitions=count)


def episode_to_transitions(ep: Episode, run_id: str | None = None, stamp_ns: int = 0):
    """The rclpy-free inverse: rosbags Transition objects of an episode (tests, tools)."""
    from .definitions import default_registry

    reg = default_registry()
    reg.ensure(TRANSITION_TYPE)
    types = reg.typestore.types
    Transition = types[TRANSITION_TYPE]
    Header = types["std_msgs/msg/Header"]
    Time = types["builtin_interfaces/msg/Time"]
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

"""What the simulator node does with each request, without ROS: the decisions behind its callbacks.

`CommandHandler` takes a request's fields (already out of their message) and decides: op
dispatch of a command batch, the answer again to a repeated (session, seq), who may change the
node (`Ownership`), realtime mode's latest command per instance, the status counters and the
refusals (their error code from `error_code`). `node.py` converts messages, calls in here and
publishes what comes back (`Reply`); everything here is plain numpy, tested without a ROS graph
(test/test_node_commands.py).

Logging goes through `ThrottledLog`, whose three sinks the node binds to rclpy's logger, one
call site per severity (rclpy raises when one call site logs at two severities).
"""
from __future__ import annotations

import time
import traceback
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .host import CommandRejected, SimHost
from .interface import (ACTION_SIZE, ERROR_BAD_REQUEST, ERROR_INTERNAL, ERROR_OWNED, ERROR_UNKNOWN_GOAL_SPLIT,
                        ERROR_UNKNOWN_TASK, GOAL_FRAMES, MODES, OP_QUERY, OP_RESET, OP_SET_TASK, OP_STEP,
                        SESSION_KEY, WORLD_FRAME, parse_session_frame)
from .ownership import NotOwner, Ownership
from .sim import SimError, UnknownGoalSplitError, UnknownTaskError


def check_mode(mode: str) -> str:
    """The node's `mode` parameter, or ValueError naming the modes."""
    if mode not in MODES:
        raise ValueError(f"parameter mode must be one of {', '.join(MODES)}, got {mode!r}")
    return mode


def error_code(exc: BaseException) -> int:
    """The ERROR_* value (ObservationArray, SetTask and Reset share the numbers) of a refusal,
    from the exception's type: a client tells why from it, never by parsing `message`."""
    if isinstance(exc, NotOwner):
        return ERROR_OWNED
    if isinstance(exc, UnknownTaskError):
        return ERROR_UNKNOWN_TASK
    if isinstance(exc, UnknownGoalSplitError):
        return ERROR_UNKNOWN_GOAL_SPLIT
    if isinstance(exc, (CommandRejected, SimError)):
        return ERROR_BAD_REQUEST
    return ERROR_INTERNAL


def refusal_text(exc: BaseException) -> str:
    """The human text of a refusal (an unexpected exception says it was one)."""
    return f"internal error: {exc!r}" if error_code(exc) == ERROR_INTERNAL else str(exc)


class ThrottledLog:
    """The node's log: warnings and errors throttled to one a second per kind (the text up to
    its first ':'), the last of them kept for SimStatus.last_warning; info passes through."""

    def __init__(self, info: Callable[[str], None], warning: Callable[[str], None],
                 error: Callable[[str], None], clock: Callable[[], float] = time.monotonic):
        self.info = info
        self._warning, self._error, self._clock = warning, error, clock
        self.last_warning = ""
        self._throttle: dict[str, tuple[float, int]] = {}   # kind -> (last logged, suppressed since)

    def warn(self, text: str) -> None:
        text = self._throttled(text)
        if text is not None:
            self._warning(text)

    def error(self, text: str) -> None:
        text = self._throttled(text)
        if text is not None:
            self._error(text)

    def _throttled(self, text: str) -> str | None:
        """The text to log now (with the number suppressed meanwhile), or None to drop it."""
        self.last_warning = text.splitlines()[0][:300]
        kind = text.split(":", 1)[0]
        now = self._clock()
        last, suppressed = self._throttle.get(kind, (-1e9, 0))
        if now - last < 1.0:
            self._throttle[kind] = (last, suppressed + 1)
            return None
        self._throttle[kind] = (now, 0)
        return f"{text} ({suppressed} more like this in the last second)" if suppressed else text


@dataclass(frozen=True)
class Reply:
    """Observations to publish: the ObservationArray of rows `indices` and, when `per_env`, one
    Observation per row. `command_seq`: the lockstep command it answers (0: none); `refusal`: why
    that command was not applied; `reply_to`: header.frame_id, the session id of the sender it
    answers (world: anonymous). `repeat`: publish the last reply again instead (nothing stepped)."""
    indices: np.ndarray
    command_seq: int = 0
    refusal: BaseException | None = None
    reply_to: str = WORLD_FRAME
    per_env: bool = True
    repeat: bool = False


class CommandHandler:
    """The node's request logic around a `SimHost`; see the module docstring.

    `alive(node_name)`: whether a client node of that fully qualified name is in the ROS graph
    (asked only when a foreign sender knocks on an owned node). `on_task_changed()`: called after
    every task switch (the node makes its task / goal_split parameters follow)."""

    def __init__(self, host: SimHost, mode: str, log: ThrottledLog, alive: Callable[[str], bool],
                 auto_reset: bool = False, on_task_changed: Callable[[], None] = lambda: None):
        self.host, self.mode, self.auto_reset, self.log = host, check_mode(mode), bool(auto_reset), log
        self._alive, self._on_task_changed = alive, on_task_changed
        self.owner = Ownership(log=log.info)        # the one learner session served at a time
        n = host.num_envs
        self.held = np.zeros((n, ACTION_SIZE))       # realtime: latest command per instance [n, 4]
        self.held_seq = np.zeros(n, dtype=np.uint64)  # ... and its uint64 seq [n]
        self.status_dirty = True                     # something changed since the last SimStatus
        self._last_status = 0.0
        self._last_reply: tuple[str, int] | None = None   # (session, seq) the last reply answered

    # ------------------------------------------------------------ bookkeeping
    def internal_error(self, what: str, exc: Exception) -> None:
        """Count and log an unexpected exception of a callback."""
        self.host.counters.callback_errors += 1
        self.status_dirty = True
        try:
            self.log.error(f"{what} failed: {exc!r}\n{traceback.format_exc(limit=4)}")
        except Exception:  # noqa: BLE001 - logging must not be what kills the node
            pass

    def replied(self, reply: Reply) -> None:
        """The node published `reply`'s ObservationArray: a repeat of its (session, seq) is answered again."""
        self._last_reply = (reply.reply_to, int(reply.command_seq)) if reply.reply_to != WORLD_FRAME else None

    def status_due(self, now: float) -> bool:
        """Whether the SimStatus is to be published now: on a change, else once a second."""
        return self.status_dirty or now - self._last_status >= 1.0

    def status_published(self, now: float) -> None:
        self.status_dirty = False
        self._last_status = now

    def _rejected(self, text: str) -> None:
        self.host.reject()
        self.status_dirty = True
        self.log.warn(f"rejected command: {text} ({self.host.counters.commands_rejected} rejected so far)")

    # ------------------------------------------------------------ ownership
    def admit(self, frame_id: str) -> dict | None:
        """The sender's session fields (None: anonymous); raises NotOwner (nothing changed)
        unless the sender may change the node now."""
        fields = self.owner.sender(frame_id)
        self.owner.admit(frame_id, fields, self._alive)
        return fields

    def watch_owner(self) -> None:
        """Called a few times a second: a new owner's node is looked for in the ROS graph (Ownership.watch)."""
        self.owner.watch(self._alive)

    def reply_frame(self, frame_id: str) -> str:
        """header.frame_id of what answers a message: the sender's session id (world: anonymous)."""
        fields = self.owner.sender(frame_id)
        return fields[SESSION_KEY] if fields else WORLD_FRAME

    def _refused_service(self, what: str) -> NotOwner | None:
        """None when an (anonymous) service call may change the node now, else the refusal
        (counted in commands_rejected and logged)."""
        try:
            self.admit("")
        except NotOwner as exc:
            self.host.reject()
            self.status_dirty = True
            self.log.warn(f"{what} refused: {exc} ({self.owner.refused} foreign requests refused so far)")
            return exc
        return None

    # ------------------------------------------------------------ commands
    def command(self, frame_id: str, env_index: int, action, seq: int) -> np.ndarray | None:
        """One instance's command (GripperCommand): lockstep steps it now and returns the index
        stepped (the node answers it); realtime holds it for the next tick (None), as does a
        rejection (counted and logged)."""
        try:
            self.admit(frame_id)
            if self.mode == "lockstep":
                return self.host.step([env_index], action, seq=seq)
            self._hold([env_index], action, seq)
        except CommandRejected as exc:
            self._rejected(str(exc))
        return None

    def command_batch(self, frame_id: str, op: int, env_indices, actions, seq: int, seed: int) -> Reply | None:
        """A GripperCommandArray's fields: the reply to publish (also a refusal's, so the client
        never hangs), or None when a realtime tick answers (a held STEP)."""
        everyone = np.arange(self.host.num_envs)
        reply_to = self.reply_frame(frame_id)
        if seq and self._last_reply == (reply_to, seq):
            # the learner asks again for a reply it lost (stalled past its DDS lease, see
            # LockstepChannel.wait in gargaml_learner.ros.lockstep): answer again, do not step twice
            return Reply(everyone, seq, reply_to=reply_to, repeat=True)
        try:
            idx = self._apply_batch(op, self.admit(frame_id), env_indices, actions, seq, seed)
        except (CommandRejected, UnknownTaskError, UnknownGoalSplitError) as exc:
            self._rejected(str(exc))
            return Reply(everyone, seq, refusal=exc, reply_to=reply_to, per_env=False)
        except Exception as exc:  # noqa: BLE001 - still answer
            self.internal_error("command_batch", exc)
            return Reply(everyone, seq, refusal=exc, reply_to=reply_to, per_env=False)
        return None if idx is None else Reply(idx, seq, reply_to=reply_to)

    def _apply_batch(self, op: int, fields: dict | None, env_indices, actions, seq: int, seed: int):
        """Apply one batch command (`fields`: the sender's session frame); the indices to answer
        with, or None when a realtime tick answers. Each host call checks every field before it
        changes anything."""
        if op == OP_SET_TASK:
            return self._session_set_task(fields, seed)
        if op == OP_STEP:
            if self.mode == "lockstep":
                return self.host.step(env_indices, actions, seq=seq)
            self._hold(env_indices, actions, seq)
            return None
        if op == OP_RESET:
            idx = self.host.reset(env_indices, seed=seed if seed >= 0 else None)
            self.held[idx] = 0.0
            return idx
        if op == OP_QUERY:
            return self.host.check_indices(env_indices)
        raise CommandRejected(f"unknown op {op} (STEP={OP_STEP}, RESET={OP_RESET}, QUERY={OP_QUERY}, "
                              f"SET_TASK={OP_SET_TASK})")

    def _hold(self, indices, actions, seq) -> np.ndarray:
        """Realtime mode: keep a command for the next tick (checked completely first)."""
        idx = self.host.check_indices(indices)
        seq = self.host.check_seq(seq)
        self.held[idx] = self.host.check_actions(actions, len(idx))
        self.held_seq[idx] = seq
        return idx

    def _session_set_task(self, fields: dict | None, seed: int) -> np.ndarray:
        """op SET_TASK: a session's set_task, in line with its steps (task and goal split in its frame)."""
        if not fields or "task" not in fields:
            raise CommandRejected(f"op SET_TASK ({OP_SET_TASK}) needs a session frame with task= "
                                  "(and goal_split=) in header.frame_id")
        try:
            self._switch_task(fields["task"], fields.get("goal_split", ""), seed)
        except (UnknownTaskError, UnknownGoalSplitError):
            raise                      # nothing changed; the reply's error code says which
        except ValueError as exc:      # any other refusal of the host: nothing changed either
            raise CommandRejected(str(exc)) from None
        return np.arange(self.host.num_envs)

    def _switch_task(self, task: str, goal_split: str, seed: int) -> None:
        """Switch every instance (set_task service or op SET_TASK); ValueError changes nothing."""
        self.host.set_task(task, goal_split=goal_split or None, seed=seed if seed >= 0 else None)
        self._on_task_changed()
        self.held[:] = 0.0
        self.status_dirty = True
        self.log.info(f"task set: {self.host.task} ({self.host.goal_split})")

    # ------------------------------------------------------------ realtime
    def realtime_step(self) -> np.ndarray:
        """Realtime tick: step every instance with its held command; the indices stepped (all)."""
        self.host.step(None, self.held)
        self.host.command_seq[:] = self.held_seq
        return np.arange(self.host.num_envs)

    def end_finished_episodes(self) -> np.ndarray:
        """With auto_reset, reset the instances whose episode reached max_episode_steps (their
        held command cleared); the indices reset (empty without auto_reset)."""
        if not self.auto_reset:
            return np.arange(0)
        done = np.flatnonzero(self.host.step_count >= self.host.max_episode_steps)
        if len(done):
            self.host.reset(done)
            self.held[done] = 0.0
        return done

    # ------------------------------------------------------------ goals
    def goal(self, frame_id: str, xyz: tuple[float, float, float]) -> np.ndarray | None:
        """A hand-published goal for every instance: the indices whose goal changed, or None
        when refused (counted and logged, nothing changed)."""
        # a session frame (the owner's RosSimClient.set_goal) means the world frame
        if frame_id not in GOAL_FRAMES and parse_session_frame(frame_id) is None:
            self._refuse_goal(f"frame_id {frame_id!r} is not one of "
                              f"{', '.join(repr(f) for f in GOAL_FRAMES)} (goals are in the world frame)")
            return None
        try:
            self.admit(frame_id)
        except NotOwner as exc:
            self._refuse_goal(str(exc))
            return None
        try:
            idx = self.host.set_goal(xyz)
        except ValueError as exc:          # outside the workspace: the host counted it
            self.status_dirty = True
            self.log.warn(f"goal refused: {exc}")
            return None
        self.log.info(f"goal set to ({xyz[0]:.3f}, {xyz[1]:.3f}, {xyz[2]:.3f}) on {len(idx)} instance(s)")
        return idx

    def _refuse_goal(self, why: str) -> None:
        self.host.counters.goals_refused += 1
        self.status_dirty = True
        self.log.warn(f"goal refused: {why}")

    # ------------------------------------------------------------ services
    def set_task_service(self, task: str, goal_split: str, seed: int,
                         answer: Callable[[], None]) -> BaseException | None:
        """The set_task service: switch every instance and call `answer()` (fill the response,
        publish); returns the refusal (None: done). Never raises."""
        refusal = None
        try:
            refusal = self._refused_service("set_task")
            if refusal is None:
                self._switch_task(task, goal_split, seed)
                answer()
        except ValueError as exc:
            refusal = exc
            self.log.warn(f"set_task refused: {exc}")
        except Exception as exc:  # noqa: BLE001
            self.internal_error("set_task", exc)
            refusal = exc
        self.status_dirty = True
        return refusal

    def reset_service(self, env_index: int, seed: int,
                      answer: Callable[[np.ndarray], None]) -> BaseException | None:
        """The reset service (env_index < 0: every instance): reset and call `answer(indices)`
        (fill the response, publish); returns the refusal (None: done). Never raises."""
        try:
            refusal = self._refused_service("reset")
            if refusal is not None:
                return refusal
            idx = self.host.reset(None if env_index < 0 else [env_index], seed=seed if seed >= 0 else None)
            if self.mode == "realtime":
                self.held[idx] = 0.0
            answer(idx)
        except Exception as exc:  # noqa: BLE001 - includes CommandRejected (bad index)
            self.log.warn(f"reset refused: {exc}")
            return exc
        return None

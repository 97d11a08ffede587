"""The simulator node's logic, without ROS: a `FetchVecEnv` plus the per-instance
bookkeeping the node publishes (episode/step counters, last reward, the seq of
the command that produced each observation) and the input checks.

`node.py` is a thin adapter: its callbacks convert messages and call into
`SimHost`. Everything here is plain numpy and testable without a ROS graph.
Nothing here ever lets bad input reach the simulator: every public method either
applies a valid request completely or raises `ValueError` with the state
untouched.
"""
from __future__ import annotations

import array
from dataclasses import dataclass

import numpy as np

from .interface import ACTION_SIZE, SEQ_MAX, SEQ_MIN
from .sim import FetchVecEnv, InvalidActionError, goal_success, validate_action


class CommandRejected(ValueError):
    """A command that is not applied (NaN/inf, wrong size, bad env index, seq out of range)."""


@dataclass
class Counters:
    env_steps: int = 0
    resets: int = 0
    commands_rejected: int = 0
    commands_clipped: int = 0
    goals_refused: int = 0
    callback_errors: int = 0


class SimHost:
    """`num_envs` Fetch environment instances and their published state."""

    def __init__(self, num_envs: int = 1, task: str = "FetchReach", goal_split: str = "all",
                 reward_type: str = "binary", seed: int | None = None):
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        self.num_envs = int(num_envs)
        self.reward_type = reward_type     # FetchVecEnv refuses an unknown one
        self.vec = FetchVecEnv(self.num_envs, task=task, goal_split=goal_split,
                               reward_type=reward_type, seed=seed)
        self.counters = Counters()
        n = self.num_envs
        self._all = np.arange(n)
        self._all.flags.writeable = False
        self.episode = np.full(n, -1, dtype=np.int64)   # resets so far - 1 (0 after the start-up reset)
        self.step_count = np.zeros(n, dtype=np.int64)
        self.reward = np.zeros(n, dtype=np.float64)
        self.success = np.zeros(n, dtype=bool)
        self.is_first = np.ones(n, dtype=bool)
        self.command_seq = np.zeros(n, dtype=np.uint64)   # the commands' uint64 seq
        self.obs: dict[str, np.ndarray] = {}
        # observations exist from the start; then the generators are re-seeded so
        # that the first reset() a client asks for is the same as the first
        # reset() of an in-process FetchVecEnv(seed=seed)
        self.reset(seed=seed)
        if seed is not None:
            for i, env in enumerate(self.envs):
                env.seed(int(seed) + i)

    # ------------------------------------------------------------ properties
    @property
    def envs(self) -> list:
        return self.vec.envs

    @property
    def task(self) -> str:
        return self.vec.task

    @property
    def goal_split(self) -> str:
        return self.vec.goal_split

    @property
    def observation_size(self) -> int:
        return int(self.vec.observation_size)

    @property
    def max_episode_steps(self) -> int:
        return int(self.vec.max_episode_steps)

    # ------------------------------------------------------------ checks
    def check_indices(self, indices) -> np.ndarray:
        """Env indices as an int array; empty/None means all instances in order."""
        if indices is None or len(indices) == 0:
            return self._all
        try:
            idx = np.asarray(indices).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise CommandRejected(f"env indices are not a list of integers: {exc}") from None
        if idx.dtype.kind not in "iu":      # a float index would be truncated silently
            raise CommandRejected(f"env indices must be integers, got {idx.tolist()}")
        if idx.min() < 0 or idx.max() >= self.num_envs:
            raise CommandRejected(f"env index out of range 0..{self.num_envs - 1}: {idx.tolist()}")
        idx = idx.astype(np.int64)
        if len(np.unique(idx)) != len(idx):
            raise CommandRejected(f"duplicate env indices: {idx.tolist()}")
        return idx

    def check_actions(self, actions, count: int) -> np.ndarray:
        """`count` instances' actions, flat (a message's 4 values per instance, row-major) or
        [count, 4], as finite float64 [count, 4] clipped to [-1, 1] (clipping counted)."""
        if isinstance(actions, array.array) and actions.typecode == "d":
            raw = np.frombuffer(actions, dtype=np.float64)        # the message's buffer, no copy
        else:
            try:
                raw = np.asarray(actions)
            except (TypeError, ValueError, OverflowError) as exc:
                raise CommandRejected(f"action is not a numeric array: {exc}") from None
        if raw.size != count * ACTION_SIZE:
            raise CommandRejected(
                f"expected {count} x {ACTION_SIZE} = {count * ACTION_SIZE} action values, got {raw.size}")
        try:
            a = validate_action(raw.reshape(count, ACTION_SIZE), batch=count)
        except InvalidActionError as exc:
            raise CommandRejected(str(exc)) from None
        if not np.array_equal(a, raw.reshape(count, ACTION_SIZE)):   # validate_action clipped
            self.counters.commands_clipped += 1
        return a

    @staticmethod
    def check_seq(seq) -> int:
        """A command's seq as an int in the uint64 range the messages carry."""
        if isinstance(seq, (bool, np.bool_)) or not isinstance(seq, (int, np.integer)):
            raise CommandRejected(f"seq must be an integer, got {type(seq).__name__}")
        if not SEQ_MIN <= int(seq) <= SEQ_MAX:
            raise CommandRejected(f"seq {seq} is out of range {SEQ_MIN}..2**64-1")
        return int(seq)

    def reject(self) -> None:
        self.counters.commands_rejected += 1

    # ------------------------------------------------------------ stepping
    def step(self, indices, actions, seq: int = 0) -> np.ndarray:
        """Step the addressed instances once; returns the indices stepped.
        Every field is checked before anything steps: on bad input `CommandRejected`
        is raised with nothing changed (the caller counts rejections with `reject()`)."""
        seq = self.check_seq(seq)
        everyone = indices is None or len(indices) == 0
        idx = self._all if everyone else self.check_indices(indices)
        a = self.check_actions(actions, len(idx))    # last: it counts clipping
        if everyone or (len(idx) == self.num_envs and np.array_equal(idx, self._all)):
            obs, rew, suc = self.vec.advance(a)
            self._store_all(obs)
            self.reward[:] = rew
            self.success[:] = suc
        else:
            obs, rew, suc = self.vec.advance(a, idx)
            for i in idx:
                self._store_one(i, {k: v[i] for k, v in obs.items()})
            self.reward[idx] = rew[idx]
            self.success[idx] = suc[idx]
        self.step_count[idx] += 1
        self.is_first[idx] = False
        self.command_seq[idx] = seq
        self.counters.env_steps += len(idx)
        return idx

    def reset(self, indices=None, seed: int | None = None) -> np.ndarray:
        """Reset the addressed instances (instance i seeded `seed + i`)."""
        idx = self.check_indices(indices)
        if len(idx) == self.num_envs:
            obs = self.vec.reset(seed=seed)
            self._store_all(obs)
        else:
            for i in idx:
                o = self.envs[i].reset(seed=None if seed is None else int(seed) + int(i))
                self._store_one(i, o)
        self._after_reset(idx)
        return idx

    def _after_reset(self, idx) -> None:
        self.episode[idx] += 1
        self.step_count[idx] = 0
        self._score(idx)
        self.is_first[idx] = True
        self.command_seq[idx] = 0
        self.counters.resets += len(idx)

    def set_task(self, task: str, goal_split: str | None = None, seed: int | None = None) -> None:
        """Switch every instance to `task` (FetchVecEnv.set_task resets them; the task and split
        they run already are only reseeded, nothing rebuilt).
        UnknownTaskError / UnknownGoalSplitError (ValueErrors) leave everything untouched."""
        obs = self.vec.set_task(task, goal_split=goal_split or None, seed=seed)
        self.obs = {}
        self._store_all(obs)
        self._after_reset(np.arange(self.num_envs))

    def set_goal(self, xyz, indices=None) -> np.ndarray:
        """Set the goal of the addressed instances (default all). A goal outside the
        workspace raises GoalOutOfWorkspaceError (counted) and changes nothing."""
        idx = self.check_indices(indices)
        g = np.asarray(xyz, dtype=np.float64).reshape(-1)
        try:
            if len(idx) == self.num_envs:
                self.vec.set_goal(g)
            else:
                # all instances run the same task (one workspace): if the first
                # refuses the goal nothing has changed anywhere
                for i in idx:
                    self.envs[i].set_goal(g)
        except ValueError:
            self.counters.goals_refused += 1
            raise
        for i in idx:
            self.obs["desired_goal"][i] = self.envs[i].goal
        self._score(idx)
        return idx

    def _score(self, idx) -> None:
        """Reward and success of the addressed instances for their current goals."""
        ag, dg = self.obs["achieved_goal"][idx], self.obs["desired_goal"][idx]
        self.reward[idx] = self.vec.compute_reward(ag, dg)
        self.success[idx] = goal_success(ag, dg)

    # ------------------------------------------------------------ storage
    def _store_all(self, obs: dict) -> None:
        if not self.obs or self.obs["observation"].shape != np.shape(obs["observation"]):
            self.obs = {k: np.array(v, dtype=np.float64) for k, v in obs.items()}
        else:
            for k, v in obs.items():
                self.obs[k][...] = v

    def _store_one(self, i: int, obs: dict) -> None:
        for k, v in obs.items():
            self.obs[k][i] = v

    def compute_reward(self, ag, g) -> np.ndarray:
        return self.vec.compute_reward(ag, g)

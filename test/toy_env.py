"""A tiny point-mass goal-reaching environment, a :class:`~.env.VecGoalEnv`.

For tests and benchmarks of the learning core without MuJoCo. The achieved goal
is the point's position; actions [N, 4] move it by ``gain * 0.05 * a[:3]``
(a[3] ignored). Goals are uniform in a cube of half-width 0.15 around the
origin; goal split 'test' is the quadrant x > 0, y > 0 (like zone D), 'train'
the rest. Tasks: 'PointReach' (gain 1, obs [pos, vel], 6 dims) and 'PointSlow'
(gain 0.5, obs [pos, vel, 0, 0, 0], 9 dims: exercises obs padding).

:class:`PointMassGroupedEnv` stands for several simulator nodes: ``units``
PointMassVecEnvs, a :class:`~.env.TaskGroupedEnv` whose groups (runs of units)
may run different tasks, counting its step rounds as a lockstep client would
count command rounds.
"""
from __future__ import annotations

import numpy as np

from gargaml_learner.core.env import split_evenly

TOY_TASKS = {"PointReach": (1.0, 6), "PointSlow": (0.5, 9)}
HALF_WIDTH = 0.15
THRESHOLD = 0.05


def toy_goal_reward(achieved_goal: np.ndarray, desired_goal: np.ndarray, reward_type: str = "binary") -> np.ndarray:
    """1.0 if ||ag - g|| <= 0.05 else 0.0 ([..., 3] -> [...]); 'negative': 0 / -1."""
    ok = np.linalg.norm(np.asarray(achieved_goal) - np.asarray(desired_goal), axis=-1) <= THRESHOLD
    return ok.astype(np.float64) - (0.0 if reward_type == "binary" else 1.0)


class PointMassVecEnv:
    """``num_envs`` point masses, a :class:`~.env.VecGoalEnv` like FetchVecEnv."""

    goal_size = 3
    action_size = 4

    def __init__(self, num_envs: int = 1, task: str = "PointReach", goal_split: str = "all",
                 reward_type: str = "binary", seed: int | None = None, max_episode_steps: int = 20) -> None:
        self.num_envs = num_envs
        self.reward_type = reward_type
        self.max_episode_steps = max_episode_steps
        self.dt = 0.04
        self.episode_step = 0
        self.set_task(task, goal_split, seed)

    def set_task(self, task: str, goal_split: str | None = None, seed: int | None = None) -> dict:
        """Switch task; unlike FetchVecEnv it does not reset (positions at 0 until ``reset``)."""
        if task not in TOY_TASKS:
            raise ValueError(f"unknown task {task!r}; valid tasks: {', '.join(TOY_TASKS)}")
        self.task = task
        self.goal_split = goal_split or getattr(self, "goal_split", "all")
        self.gain, self.observation_size = TOY_TASKS[task]
        if seed is not None or not hasattr(self, "rngs"):
            self.rngs = [np.random.default_rng(None if seed is None else seed + i) for i in range(self.num_envs)]
        self.pos = np.zeros((self.num_envs, 3))
        self.vel = np.zeros((self.num_envs, 3))
        self.goal = np.zeros((self.num_envs, 3))
        return self._obs()

    def _sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        while True:
            g = rng.uniform(-HALF_WIDTH, HALF_WIDTH, 3)
            in_test = g[0] > 0 and g[1] > 0
            if self.goal_split == "all" or (self.goal_split == "test") == in_test:
                return g

    def _obs(self) -> dict:
        o = np.concatenate([self.pos, self.vel, np.zeros((self.num_envs, self.observation_size - 6))], 1)
        return {"observation": o, "achieved_goal": self.pos.copy(), "desired_goal": self.goal.copy()}

    def reset(self, seed: int | None = None) -> dict:
        if seed is not None:
            self.rngs = [np.random.default_rng(seed + i) for i in range(self.num_envs)]
        self.pos = np.stack([r.uniform(-0.02, 0.02, 3) for r in self.rngs])
        self.vel = np.zeros((self.num_envs, 3))
        self.goal = np.stack([self._sample_goal(r) for r in self.rngs])
        self.episode_step = 0
        return self._obs()

    def set_goal(self, xyz) -> dict:
        """Goal [3] for every point mass, or [N, 3] one per instance (no workspace check)."""
        self.goal = np.broadcast_to(np.asarray(xyz, np.float64), (self.num_envs, 3)).copy()
        return self._obs()

    def close(self) -> None:
        pass

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info=None) -> np.ndarray:
        return toy_goal_reward(achieved_goal, desired_goal, self.reward_type)

    def step(self, actions: np.ndarray):
        a = np.asarray(actions, np.float64)
        if a.shape != (self.num_envs, 4) or not np.all(np.isfinite(a)):
            raise ValueError(f"actions must be finite [{self.num_envs}, 4], got {a.shape}")
        a = np.clip(a, -1, 1)
        new = np.clip(self.pos + 0.05 * self.gain * a[:, :3], -0.25, 0.25)
        self.vel = (new - self.pos) / self.dt
        self.pos = new
        self.episode_step += 1
        obs = self._obs()
        r = self.compute_reward(obs["achieved_goal"], obs["desired_goal"])
        success = np.linalg.norm(self.pos - self.goal, axis=-1) <= THRESHOLD
        return obs, r, success


class PointMassGroupedEnv:
    """``units`` PointMassVecEnvs of ``envs_per_unit`` instances each, as one VecGoalEnv that is
    also a TaskGroupedEnv (a unit plays a simulator node). ``step_rounds`` counts the calls
    that step (``step`` and ``step_groups``): one per lockstep round, however many groups."""

    goal_size = 3
    action_size = 4

    def __init__(self, units: int = 2, envs_per_unit: int = 1, task: str = "PointReach",
                 reward_type: str = "binary", seed: int | None = None, max_episode_steps: int = 20) -> None:
        self.envs_per_unit = envs_per_unit
        self.units = [PointMassVecEnv(envs_per_unit, task, reward_type=reward_type, max_episode_steps=max_episode_steps,
                                      seed=None if seed is None else seed + k * envs_per_unit) for k in range(units)]
        self.num_envs = units * envs_per_unit
        self.num_groups = units
        self.max_episode_steps = max_episode_steps
        self.groups: list[list[PointMassVecEnv]] | None = None  # None: one env, every unit on one task
        self.step_rounds = 0

    @property
    def observation_size(self) -> int:
        return self.units[0].observation_size

    @property
    def task(self) -> str:
        return self.units[0].task

    def _seed(self, seed: int | None, k: int) -> int | None:
        return None if seed is None else seed + k * self.envs_per_unit

    @staticmethod
    def _cat(parts: list[dict]) -> dict:
        return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}

    def _flat(self) -> list[PointMassVecEnv]:
        if self.groups is not None:
            raise ValueError("the units run the tasks of set_group_tasks: call set_task before stepping all of them")
        return self.units

    # ------------------------------------------------------------ VecGoalEnv
    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info=None) -> np.ndarray:
        return self.units[0].compute_reward(achieved_goal, desired_goal, info)

    def set_task(self, task: str, goal_split: str | None = None, seed: int | None = None) -> dict:
        self.groups = None
        return self._cat([u.set_task(task, goal_split, self._seed(seed, k)) for k, u in enumerate(self.units)])

    def reset(self, seed: int | None = None) -> dict:
        return self._cat([u.reset(self._seed(seed, k)) for k, u in enumerate(self._flat())])

    def step(self, actions: np.ndarray):
        self.step_rounds += 1
        return self._step_units(self._flat(), np.asarray(actions))

    def set_goal(self, xyz) -> dict:
        return self._cat([u.set_goal(xyz) for u in self._flat()])

    def close(self) -> None:
        pass

    def _step_units(self, units: list[PointMassVecEnv], actions: np.ndarray):
        n = self.envs_per_unit
        if actions.shape[0] != n * len(units):
            raise ValueError(f"actions must be [{n * len(units)}, 4], got {actions.shape}")
        steps = [u.step(actions[k * n:(k + 1) * n]) for k, u in enumerate(units)]
        return (self._cat([s[0] for s in steps]), np.concatenate([s[1] for s in steps]),
                np.concatenate([s[2] for s in steps]))

    # ------------------------------------------------------------ TaskGroupedEnv
    def set_group_tasks(self, tasks) -> list[int]:
        self.groups = [[self.units[k] for k in run] for run in split_evenly(len(self.units), len(tasks))]
        for group, (task, goal_split, seed) in zip(self.groups, tasks):
            for i, unit in enumerate(group):  # seeded from the group's first instance, as set_task would
                unit.set_task(task, goal_split, self._seed(seed, i))
        return [len(g) * self.envs_per_unit for g in self.groups]

    def _grouped(self) -> list[list[PointMassVecEnv]]:
        if self.groups is None:
            raise ValueError("no groups: call set_group_tasks first")
        return self.groups

    def reset_groups(self, groups) -> dict[int, dict]:
        return {j: self._cat([u.reset() for u in self._grouped()[j]]) for j in groups}

    def step_groups(self, actions) -> dict[int, tuple]:
        self.step_rounds += 1
        return {j: self._step_units(self._grouped()[j], np.asarray(a)) for j, a in actions.items()}

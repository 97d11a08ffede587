"""FetchEnv and FetchVecEnv: the simulator interface of docs/ARCHITECTURE.md."""
from __future__ import annotations

import numpy as np

from .sizes import ACTION_SIZE, GOAL_SIZE
from .actions import validate_action
from .reward import DISTANCE_THRESHOLD, check_reward_type, goal_reward, goal_success
from .tasks import MAX_EPISODE_STEPS, Task, check_goal_split, check_task


class FetchEnv:
    """One Fetch task simulation (no ROS).

    reset(seed=None) -> obs dict; step(action) -> (obs dict, reward, success).
    Episodes never auto-reset; `max_episode_steps` = 50 is for the caller.

    Options beyond the contract: `resample_solved` (default True): at reset the
    goal is resampled while the start already satisfies it (see docs/SIMULATOR.md).
    """

    goal_size = GOAL_SIZE
    action_size = ACTION_SIZE
    max_episode_steps = MAX_EPISODE_STEPS
    distance_threshold = DISTANCE_THRESHOLD

    def __init__(self, task: str = "FetchReach", goal_split: str = "all",
                 reward_type: str = "binary", seed: int | None = None,
                 resample_solved: bool = True):
        self.reward_type = check_reward_type(reward_type)
        self.resample_solved = bool(resample_solved)
        self._rng = np.random.default_rng(seed)
        self._build(task, goal_split)

    # ------------------------------------------------------------ internals
    def _build(self, task: str, goal_split: str) -> None:
        self._task = Task(check_task(task), check_goal_split(goal_split), self.resample_solved)
        self.physics = self._task.make_physics()
        self.dt = self.physics.dt
        self.observation_size = self._task.observation_size
        self.goal = np.zeros(GOAL_SIZE)
        self.episode_step = 0
        self._ready = False
        self.physics.compute_obs()

    def _obs(self) -> dict:
        p = self.physics
        return {
            "observation": p.obs.copy(),
            "achieved_goal": p.achieved_goal().copy(),
            "desired_goal": self.goal.copy(),
        }

    # ----------------------------------------------------------- properties
    @property
    def task(self) -> str:
        return self._task.name

    @property
    def goal_split(self) -> str:
        return self._task.goal_split

    @property
    def initial_gripper_xpos(self) -> np.ndarray:
        return self._task.initial_gripper_xpos.copy()

    @property
    def goal_centre(self) -> np.ndarray:
        """x-y centre O of the goal zones."""
        return self._task.goal_centre.copy()

    @property
    def model(self):
        return self.physics.model

    @property
    def data(self):
        return self.physics.data

    # ------------------------------------------------------------------ API
    def seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)

    def reset(self, seed: int | None = None, *, object_xy=None, goal=None) -> dict:
        """New episode. `seed` reseeds the generator (gymnasium semantics).
        `object_xy` / `goal` force the object position / goal (test hooks; the
        goal still has to lie in the workspace)."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        if goal is not None:
            goal = self._task.check_goal(goal)
        self.goal = self._task.reset(self.physics, self._rng, object_xy=object_xy, goal=goal)
        self.episode_step = 0
        self._ready = True
        self.physics.compute_obs()
        return self._obs()

    def step(self, action):
        self.advance(validate_action(action))
        obs = self._obs()
        reward = float(goal_reward(obs["achieved_goal"], self.goal, self.reward_type))
        success = bool(goal_success(obs["achieved_goal"], self.goal))
        return obs, reward, success

    def advance(self, action: np.ndarray) -> None:
        """One control step with an already validated action [4] (FetchVecEnv steps through this)."""
        if not self._ready:
            self.reset()
        p = self.physics
        p.apply_action(action)
        p.step()
        p.compute_obs()
        self.episode_step += 1

    def set_task(self, task: str, goal_split: str | None = None, seed: int | None = None) -> dict:
        """Switch task (and optionally goal split / seed); resets and returns the obs.

        The task and split it already runs only reseed and reset (``reset(seed)``): the Task and
        the MjData are kept, and what follows is bit-identical to a rebuild's, since
        mj_resetData restores all the integration state (warmstart included) a fresh MjData has.
        Trainers call this at every collection, mostly with the task they ran last."""
        check_task(task)
        split = self.goal_split if goal_split is None else check_goal_split(goal_split)
        if (task, split) == (self.task, self.goal_split):
            return self.reset(seed)
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self._build(task, split)
        return self.reset()

    def set_goal(self, xyz) -> dict:
        """Replace the desired goal of the current episode (workspace-checked)."""
        goal = self._task.check_goal(xyz)
        if not self._ready:  # the first step would reset and draw a goal over this one
            self.reset()
        self.goal = goal
        return self._obs()

    def compute_reward(self, achieved_goal, desired_goal, info=None):
        """The goal reward of this env's reward_type (gymnasium GoalEnv's signature; info unused)."""
        return goal_reward(achieved_goal, desired_goal, self.reward_type)

    def is_success(self, achieved_goal, desired_goal):
        return goal_success(achieved_goal, desired_goal)

    def get_state(self) -> dict:
        """Snapshot: physics integration state, goal, episode step (for tests)."""
        return {"physics": self.physics.get_state(), "goal": self.goal.copy(),
                "episode_step": self.episode_step, "obs": self.physics.obs.copy()}

    def close(self) -> None:
        pass


class FetchVecEnv:
    """N independent FetchEnv simulations (one shared MjModel per task, N MjData),
    stepped in a loop. Instance i is seeded `seed + i`. No auto-reset."""

    goal_size = GOAL_SIZE
    action_size = ACTION_SIZE
    max_episode_steps = MAX_EPISODE_STEPS

    def __init__(self, num_envs: int, task: str = "FetchReach", goal_split: str = "all",
                 reward_type: str = "binary", seed: int | None = None,
                 resample_solved: bool = True):
        if int(num_envs) < 1:
            raise ValueError("num_envs must be >= 1")
        self.num_envs = int(num_envs)
        self.reward_type = check_reward_type(reward_type)
        self.envs = [
            FetchEnv(task, goal_split, reward_type, None if seed is None else seed + i,
                     resample_solved=resample_solved)
            for i in range(self.num_envs)
        ]
        self._alloc()

    def _alloc(self) -> None:
        e = self.envs[0]
        n = self.num_envs
        self.observation_size = e.observation_size
        self.dt = e.dt
        self._o = np.zeros((n, e.observation_size))
        self._ag = np.zeros((n, GOAL_SIZE))
        self._g = np.zeros((n, GOAL_SIZE))

    @property
    def task(self) -> str:
        return self.envs[0].task

    @property
    def goal_split(self) -> str:
        return self.envs[0].goal_split

    @property
    def episode_step(self) -> np.ndarray:
        return np.array([e.episode_step for e in self.envs])

    def _gather(self) -> dict:
        for i, e in enumerate(self.envs):
            p = e.physics
            self._o[i] = p.obs
            self._ag[i] = p.achieved_goal()
            self._g[i] = e.goal
        return {"observation": self._o.copy(), "achieved_goal": self._ag.copy(),
                "desired_goal": self._g.copy()}

    def reset(self, seed: int | None = None) -> dict:
        for i, e in enumerate(self.envs):
            e.reset(None if seed is None else seed + i)
        return self._gather()

    def step(self, actions) -> tuple[dict, np.ndarray, np.ndarray]:
        """actions [N, 4] -> (obs dict [N, ...], rewards [N], successes [N] bool)."""
        return self.advance(validate_action(actions, batch=self.num_envs))

    def advance(self, actions: np.ndarray, indices=None):
        """One step of instances `indices` (default all) with already validated actions
        [len(indices), 4] (see validate_action: the simulator node checks a command once,
        before anything steps). Returns obs, rewards and successes of every instance."""
        rows = range(self.num_envs) if indices is None else indices
        for row, i in enumerate(rows):
            self.envs[i].advance(actions[row])
        obs = self._gather()
        rewards = goal_reward(obs["achieved_goal"], obs["desired_goal"], self.reward_type)
        successes = goal_success(obs["achieved_goal"], obs["desired_goal"])
        return obs, rewards, successes

    def set_task(self, task: str, goal_split: str | None = None, seed: int | None = None) -> dict:
        """Every instance to `task` (and goal split), instance i seeded `seed + i`, and reset; the
        obs dict. The task and split they run already: only reseeded and reset (`reset(seed)`,
        bit-identical to a rebuild; see FetchEnv.set_task)."""
        check_task(task)
        if goal_split is not None:
            check_goal_split(goal_split)
        if (task, goal_split or self.goal_split) == (self.task, self.goal_split):
            return self.reset(seed)
        for i, e in enumerate(self.envs):
            e.set_task(task, goal_split, None if seed is None else seed + i)
        self._alloc()
        return self._gather()

    def set_goal(self, xyz) -> dict:
        """Goal [3] for every instance, or [N, 3] one per instance."""
        g = np.asarray(xyz, dtype=np.float64)
        goals = np.broadcast_to(g, (self.num_envs, GOAL_SIZE)) if g.shape == (GOAL_SIZE,) else g
        if goals.shape != (self.num_envs, GOAL_SIZE):
            from .errors import GoalOutOfWorkspaceError
            raise GoalOutOfWorkspaceError(f"goals must have shape (3,) or ({self.num_envs}, 3), got {g.shape}")
        checked = [e._task.check_goal(gi) for e, gi in zip(self.envs, goals)]
        for e, gi in zip(self.envs, checked):
            e.goal = gi
        return self._gather()

    def compute_reward(self, achieved_goal, desired_goal, info=None):
        """The goal reward of this env's reward_type (gymnasium GoalEnv's signature; info unused)."""
        return goal_reward(achieved_goal, desired_goal, self.reward_type)

    @staticmethod
    def scripted_policy_for(task: str):
        """The scripted controller of ``task`` over a batch (a learner's ``scripted_envs`` rows)."""
        from .scripted import batch_policy_for
        return batch_policy_for(task)

    def close(self) -> None:
        pass

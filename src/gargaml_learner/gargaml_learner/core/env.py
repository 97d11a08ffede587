"""The environment contract of the learning core: :class:`VecGoalEnv`.

A batched goal-conditioned environment of N instances stepped in lockstep. Shapes
(N = ``num_envs``):

    obs dict     observation [N, observation_size], achieved_goal [N, goal_size],
                 desired_goal [N, goal_size]
    step         actions [N, action_size] -> (obs dict, rewards [N], successes [N] bool)

Implemented by ``fetch_sim_node.sim.FetchVecEnv`` (MuJoCo in-process),
``gargaml_learner.ros.sim_client.RosSimClient`` (simulator nodes over ROS) and
:class:`~gargaml_learner.core.toy_env.PointMassVecEnv` (tests). The protocol is
structural, so core imports none of them and stays free of ROS and MuJoCo;
``test/test_core_env.py`` checks that each one satisfies it.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

ObsDict = dict[str, np.ndarray]  # 'observation', 'achieved_goal', 'desired_goal': [N, ...]


@runtime_checkable
class VecGoalEnv(Protocol):
    """What the trainer reads and calls on an environment (``isinstance`` checks the names only).

    ``observation_size`` may change with ``set_task`` (10 for Reach, 25 for the object tasks);
    episodes never auto-reset: the trainer calls ``reset`` after ``max_episode_steps`` steps.
    ``set_goal`` and ``close`` are not called by the trainer: they are in the contract so that
    the front ends of the simulator cannot drift apart (``set_goal`` once returned None on one).
    """

    num_envs: int
    observation_size: int
    goal_size: int
    action_size: int
    max_episode_steps: int

    def reset(self, seed: int | None = None) -> ObsDict:
        """New episodes on every instance (instance i seeded ``seed + i``)."""
        ...

    def step(self, actions: np.ndarray) -> tuple[ObsDict, np.ndarray, np.ndarray]:
        """actions [N, action_size] in [-1, 1] -> (obs dict, rewards [N], successes [N])."""
        ...

    def set_task(self, task: str, goal_split: str | None = None, seed: int | None = None) -> ObsDict:
        """Switch every instance to ``task`` (and goal split; reseeded if ``seed``); they are reset."""
        ...

    def set_goal(self, xyz) -> ObsDict:
        """Desired goal [goal_size] of every instance's current episode; the obs dict after it."""
        ...

    def close(self) -> None:
        ...

"""The environment contract of the learning core: :class:`VecGoalEnv`.

A batched goal-conditioned environment of N instances stepped in lockstep. Shapes
(N = ``num_envs``):

    obs dict     observation [N, observation_size], achieved_goal [N, goal_size],
                 desired_goal [N, goal_size]
    step         actions [N, action_size] -> (obs dict, rewards [N], successes [N] bool)

Implemented by ``fetch_sim_node.sim.FetchVecEnv`` (MuJoCo in-process),
``gargaml_learner.ros.sim_client.RosSimClient`` (simulator nodes over ROS) and
``PointMassVecEnv`` of test/toy_env.py (tests). The protocol is
structural, so core imports none of them and stays free of ROS and MuJoCo;
``test/test_core_env.py`` checks that each one satisfies it.

:class:`TaskGroupedEnv` is an optional capability on top: the instances split into
disjoint groups that are stepped together (one lockstep round) while each group runs
its own task. ``RosSimClient`` has it (a group is one or more simulator nodes); the
collector's ``collect_tasks`` uses it to collect several tasks at once and falls back to
one task after the other where an env lacks it (``FetchVecEnv``) or has too few groups.
"""
from __future__ import annotations

from typing import Mapping, Protocol, Sequence, runtime_checkable

import numpy as np

ObsDict = dict[str, np.ndarray]  # 'observation', 'achieved_goal', 'desired_goal': [N, ...]
StepResult = tuple[ObsDict, np.ndarray, np.ndarray]  # (obs dict, rewards [N], successes [N])
GroupTask = tuple[str, str | None, int | None]  # (task, goal split, seed) of one group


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
        """Switch every instance to ``task`` (and goal split; reseeded if ``seed``); they are reset.

        Also the reseed of a trainer's every collection, mostly with the task the instances run
        already: then only ``reset(seed)`` happens (``FetchVecEnv`` keeps its Task and MjData,
        ``RosSimClient`` sends the nodes a RESET), and the episodes after it are the same as
        after a rebuild, bit for bit."""
        ...

    def set_goal(self, xyz) -> ObsDict:
        """Desired goal [goal_size] of every instance's current episode; the obs dict after it."""
        ...

    def compute_reward(self, achieved_goal, desired_goal, info=None) -> np.ndarray:
        """The env's goal reward of its reward_type, vectorised over rows (gymnasium GoalEnv's
        signature): HER relabels with it (Trainer's default ``reward_fn``). An env may also have
        ``scripted_policy_for(task)``, the scripted controllers ``cfg.scripted_envs`` act with."""
        ...

    def close(self) -> None:
        ...


@runtime_checkable
class TaskGroupedEnv(Protocol):
    """Optional: a :class:`VecGoalEnv` whose instances split into groups with a task each.

    ``set_group_tasks`` forms ``k = len(tasks)`` groups of contiguous instances (units
    split as :func:`split_evenly` does: simulator nodes for ``RosSimClient``), and group j
    runs ``tasks[j]``. Until the next ``set_task``, which makes it one env again, groups
    are reset and stepped by index: ``step_groups`` steps the given groups in one lockstep
    round (every group's command is sent before any reply is awaited), so k tasks take the
    time of one. Observation sizes may differ between groups (each group's own task's).
    """

    num_groups: int  # the most groups it can form (RosSimClient: its simulator nodes)

    def set_group_tasks(self, tasks: Sequence[GroupTask]) -> list[int]:
        """Group j <- tasks[j] = (task, goal_split, seed): its instance i is seeded ``seed + i``
        (as instance i of a ``set_task(task, goal_split, seed)``) and reset. Returns the group sizes."""
        ...

    def reset_groups(self, groups: Sequence[int]) -> dict[int, ObsDict]:
        """New episodes on the instances of ``groups`` (in one round); group -> obs dict [n_g, ...]."""
        ...

    def step_groups(self, actions: Mapping[int, np.ndarray]) -> dict[int, StepResult]:
        """One step of each given group (group -> actions [n_g, action_size]) in one round;
        the groups not given do not step. Group -> (obs dict, rewards [n_g], successes [n_g])."""
        ...


def split_evenly(n_units: int, k: int) -> list[range]:
    """k contiguous, non-empty runs of ``range(n_units)`` whose lengths differ by at most one
    (how a grouped env spreads its simulators over k tasks: 4 over 2 -> [0, 1], [2, 3])."""
    if not 1 <= k <= n_units:
        raise ValueError(f"cannot split {n_units} units into {k} non-empty groups")
    return [range(j * n_units // k, (j + 1) * n_units // k) for j in range(k)]

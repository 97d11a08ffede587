"""The environment of an offline run (`gargaml train --from-bag` without `--eval-sim`)."""
from __future__ import annotations

from fetch_sim_node.interface import ACTION_SIZE, GOAL_SIZE
from fetch_sim_node.sim.reward import check_reward_type, goal_reward


class OfflineEnv:
    """Stands in for a simulator when none is running: knows the sizes, refuses to step.

    The trainer reads sizes from its env to build the networks and buffers; offline runs
    (and the dry-run restore that checks a checkpoint before a run starts) have no simulator.
    """

    goal_size, action_size, num_envs = GOAL_SIZE, ACTION_SIZE, 1

    def __init__(self, task: str, max_episode_steps: int, reward_type: str = "binary") -> None:
        from fetch_sim_node.sim import MAX_EPISODE_STEPS
        self.reward_type = check_reward_type(reward_type)
        self.max_episode_steps = max(max_episode_steps, MAX_EPISODE_STEPS)
        self.set_task(task)

    def set_task(self, task, goal_split=None, seed=None):
        from fetch_sim_node.sim import SPECS, check_task
        self.task = check_task(task)  # UnknownTaskError, a ValueError, as the simulator's set_task raises
        self.observation_size = SPECS[task].observation_size

    def compute_reward(self, achieved_goal, desired_goal, info=None):
        """The simulator's goal reward (HER relabels the bag's episodes with it)."""
        return goal_reward(achieved_goal, desired_goal, self.reward_type)

    def reset(self, seed=None):
        raise RuntimeError("offline run: no simulator to step (pass --eval-sim to evaluate on one)")

    step = reset

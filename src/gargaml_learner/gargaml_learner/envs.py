"""The in-process simulator for the learner: what the core (``gargaml_learner.core``, which
knows no simulator) is handed by the layers that compose a run (``ros/train_session``,
experiment's evaluation, tests, benchmarks).

    from gargaml_learner.envs import make_env
    trainer = Trainer(cfg, make_env(cfg), run_dir=...)   # rewards: env.compute_reward;
                                                         # scripted episodes: env.scripted_policy_for
"""
from __future__ import annotations

import os
from typing import Any

from .core.config import Config, load_run_config
from .core.env import VecGoalEnv


def make_env(cfg: Config, num_envs: int | None = None) -> VecGoalEnv:
    """An in-process ``FetchVecEnv`` for ``cfg`` (the ROS layer passes its own client instead)."""
    from fetch_sim_node.sim import FetchVecEnv
    return FetchVecEnv(num_envs or cfg.num_envs, task=cfg.tasks[0], goal_split=cfg.train_goal_split,
                       reward_type=cfg.reward_type, seed=cfg.seed)


def resume_in_process(run_dir: str | os.PathLike, cfg: Config | None = None, **kwargs: Any):
    """``Trainer.resume`` of ``run_dir`` on an in-process ``FetchVecEnv`` of its config."""
    from .core.trainer import Trainer
    return Trainer.resume(run_dir, make_env(load_run_config(run_dir) if cfg is None else cfg), cfg=cfg, **kwargs)


def from_policy(path: str | os.PathLike):
    """``Trainer.from_policy`` of ``path`` on an in-process ``FetchVecEnv`` of the policy's config."""
    from .core.checkpoint import read_policy
    from .core.run_dir import acting_config
    from .core.trainer import Trainer
    return Trainer.from_policy(path, make_env(acting_config(read_policy(path), path)))

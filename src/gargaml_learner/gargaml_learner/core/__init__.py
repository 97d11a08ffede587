"""ROS-free learning core: SAC + GCP + HER, MTL and GARGAML in plain PyTorch.

Public API (what the ROS layer uses)::

    from gargaml_learner.core import load_config, Trainer, CheckpointError
    cfg = load_config("fast", ["epochs=5"])          # preset + key=value overrides
    trainer = Trainer(cfg, env, run_dir="runs/x", on_transition=..., on_episode_end=...)
    trainer.train()                                  # epochs -> metrics.csv, checkpoints/last.pt
    trainer = Trainer.resume("runs/x", env)          # continue exactly
    trainer.fill_buffer_from_transitions(episodes)   # offline data (e.g. from bags)
"""
from .algorithms import MTL, OffPolicyAlgorithm, SacHer
from .buffer import EpisodeReplayBuffer, TransitionBatch
from .checkpoint import POLICY_FORMAT, CheckpointError, load_checkpoint, save_checkpoint
from .config import (ALGORITHMS, Config, ConfigError, available_presets, load_config, load_run_config,
                     parse_overrides)
from .env import ObsDict, TaskGroupedEnv, VecGoalEnv
from .episodes import CollectedEpisodes, EpisodeCollector, Policy, TaskRequest
from .gargaml import (Gargaml, adapt_critics, first_order_meta_gradient, inner_adapt_critic, meta_objective,
                      second_order_meta_gradient)
from .networks import SquashedGaussianActor, TwinQ
from .normalizer import GoalObsNormalizer, RunningNormalizer
from .registry import ALGORITHM_CLASSES, make_algorithm
from .sac import SAC, critic_td_loss, td_target
from .trainer import (CHECKPOINT_NAME, METRIC_COLUMNS, POLICY_NAME, Trainer, default_reward_fn, episode_success,
                      fill_buffer_from_transitions, make_env)

__all__ = [n for n in dir() if not n.startswith("_")]

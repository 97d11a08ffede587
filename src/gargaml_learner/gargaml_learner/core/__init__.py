"""ROS-free learning core: SAC + GCP + HER, MTL and GARGAML in plain PyTorch.

Public API (what the ROS layer uses)::

    from gargaml_learner.core import load_config, Trainer, CheckpointError
    cfg = load_config("fast", ["epochs=5"])          # preset + key=value overrides
    trainer = Trainer(cfg, env, run_dir="runs/x", on_transition=..., on_episode_end=...)
    trainer.train()                                  # the epoch loop -> metrics.csv, checkpoints/last.pt
    trainer = Trainer.resume("runs/x", env)          # continue exactly
    trainer.fill_buffer_from_transitions(episodes)   # offline data (e.g. from bags)
    trainer.collector.collect(task, goal_split, n, policy)  # episodes (trainer.collector: core.collector)
    task, act = load_policy("runs/x/policy.pt", goal_size=3, action_size=4)  # acting only, no env
"""
import importlib
from typing import TYPE_CHECKING

# name -> submodule: loaded on first use, so that reading a config (core.config) or a
# checkpoint's metadata does not import torch
_EXPORTS = {
    "algorithms": ("MTL", "OffPolicyAlgorithm", "SacHer"),
    "buffer": ("EpisodeReplayBuffer", "TransitionBatch"),
    "checkpoint": ("POLICY_FORMAT", "CheckpointError", "load_checkpoint", "save_checkpoint"),
    "collector": ("Collector", "episode_success"),
    "config": ("ALGORITHMS", "Config", "ConfigError", "available_presets", "load_config", "load_run_config",
               "parse_overrides"),
    "env": ("ObsDict", "TaskGroupedEnv", "VecGoalEnv"),
    "episodes": ("CollectedEpisodes", "EpisodeCollector", "Policy", "TaskRequest"),
    "gargaml": ("Gargaml", "adapt_critics", "first_order_meta_gradient", "inner_adapt_critic", "meta_objective",
                "second_order_meta_gradient"),
    "networks": ("SquashedGaussianActor", "TwinQ"),
    "normalizer": ("GoalObsNormalizer", "RunningNormalizer"),
    "progress": ("ProgressReporter",),
    "registry": ("ALGORITHM_CLASSES", "make_algorithm"),
    "run_dir": ("CHECKPOINT_NAME", "METRIC_COLUMNS", "POLICY_NAME", "RunDirectory", "load_policy"),
    "sac": ("SAC", "critic_td_loss", "td_target"),
    "trainer": ("Trainer", "fill_buffer_from_transitions"),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = sorted(_MODULE_OF)


def __getattr__(name: str):
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # for type checkers and IDEs: the eager imports
    from .algorithms import MTL, OffPolicyAlgorithm, SacHer  # noqa: F401
    from .config import Config, ConfigError, load_config  # noqa: F401
    from .trainer import Trainer  # noqa: F401

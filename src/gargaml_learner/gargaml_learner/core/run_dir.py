"""A run's directory, and the acting part of a run read back from it.

Layout::

    run_dir/config.yaml           effective config
    run_dir/metrics.csv           one row per epoch (METRIC_COLUMNS, then test_success_<task>
                                  for each of cfg.eval_tasks)
    run_dir/checkpoints/last.pt   latest checkpoint (resume / fine-tuning init)
    run_dir/policy.pt             the actor and normaliser alone (:func:`policy_state`), written
                                  with each checkpoint

:func:`load_policy` acts with the policy of a ``policy.pt`` or of a training checkpoint, with
no environment and no trainer (`gargaml run`, videos).
"""
from __future__ import annotations

import csv
import dataclasses
import os
from pathlib import Path
from typing import Callable

import numpy as np

from .algorithms import OffPolicyAlgorithm
from .checkpoint import POLICY_FORMAT, CheckpointError, PolicyState, read_policy, save_checkpoint
from .collector import pad_obs
from .config import Config
from .registry import make_algorithm

METRIC_COLUMNS = ("epoch", "task", "env_steps", "episodes", "grad_updates", "wall_time_s", "train_success",
                  "test_success", "post_adapt_success", "critic_loss", "actor_loss", "alpha", "entropy",
                  "td_target", "meta_loss", "meta_grad_norm")
CHECKPOINT_NAME = "checkpoints/last.pt"
POLICY_NAME = "policy.pt"


def metric_columns(cfg: Config) -> tuple[str, ...]:
    """metrics.csv columns: METRIC_COLUMNS, then one test-success column per ``cfg.eval_tasks``."""
    return METRIC_COLUMNS + tuple(f"test_success_{task}" for task in cfg.eval_tasks or ())


def _fmt(row: dict) -> dict:
    return {k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()}


class RunDirectory:
    """The files of one run under ``path`` (see the module's layout)."""

    def __init__(self, path: str | os.PathLike, cfg: Config) -> None:
        self.path = Path(path)
        self.columns = metric_columns(cfg)

    @property
    def checkpoint_path(self) -> Path:
        return self.path / CHECKPOINT_NAME

    def create(self, cfg: Config) -> None:
        """A new run: the directory, its config.yaml and a metrics.csv of just the header."""
        self.path.mkdir(parents=True, exist_ok=True)
        cfg.save(self.path / "config.yaml")
        self.rewrite_metrics([])

    def rewrite_metrics(self, rows: list[dict]) -> None:
        """metrics.csv with exactly ``rows`` (a resumed run: those up to its checkpoint)."""
        with open(self.path / "metrics.csv", "w", newline="") as f:
            w = csv.DictWriter(f, self.columns, extrasaction="ignore")
            w.writeheader()
            for row in rows:
                w.writerow(_fmt(row))

    def append_metrics(self, row: dict) -> None:
        with open(self.path / "metrics.csv", "a", newline="") as f:
            csv.DictWriter(f, self.columns, extrasaction="ignore").writerow(_fmt(row))

    def save_policy(self, state: dict) -> Path:
        """``policy.pt`` (a :func:`policy_state`)."""
        return save_checkpoint(self.path / POLICY_NAME, state, fmt=POLICY_FORMAT)


def policy_state(cfg: Config, algo: OffPolicyAlgorithm, *, epoch: int, env_steps: int) -> dict:
    """What acting and evaluating need, and no more (``run_dir/policy.pt``, ~0.3 MB against a
    training checkpoint's tens of MB): the config, the actor and the normaliser."""
    return {"config": cfg.to_dict(), "actor": algo.sac.actor.state_dict(),
            "normalizer": algo.normalizer.state_dict(),
            "trainer": {"epoch": epoch, "env_steps": env_steps, "obs_dim": algo.obs_dim}}


def _unusable(path: str | os.PathLike, e: Exception) -> CheckpointError:
    return CheckpointError(f"{path}: not a usable gargaml policy ({type(e).__name__}: {e})")


def acting_config(policy: PolicyState, path: str | os.PathLike) -> Config:
    """The config a saved policy acts with: its run's, with no init checkpoint to load, no
    replay to fill (a buffer of one episode) and no progress shown; CheckpointError naming
    ``path`` where the saved config is not a usable one."""
    try:
        cfg = Config.from_dict(policy.config)
        return dataclasses.replace(cfg, buffer_size=cfg.max_episode_steps, init_checkpoint=None, progress=False)
    except (KeyError, TypeError, ValueError) as e:
        raise _unusable(path, e) from None


def load_acting_state(algo: OffPolicyAlgorithm, policy: PolicyState) -> None:
    """The policy's actor and normaliser into ``algo`` (RuntimeError: another network's shapes)."""
    algo.sac.actor.load_state_dict(policy.actor)
    algo.normalizer.load_state_dict(policy.normalizer)


def _no_rewards(achieved_goal: np.ndarray, goal: np.ndarray) -> np.ndarray:
    raise RuntimeError("a policy loaded for acting has no replay to relabel: it computes no rewards")


def load_policy(path: str | os.PathLike, goal_size: int,
                action_size: int) -> tuple[str, Callable[[np.ndarray, np.ndarray], np.ndarray]]:
    """(the run's evaluation task, act(obs [d <= obs_dim], goal [goal_size]) -> action [action_size])
    with the deterministic policy of a policy file (``policy.pt``) or a training checkpoint.
    Smaller observations are zero-padded to the policy's obs_dim. CheckpointError naming the
    file if it holds no usable policy."""
    policy = read_policy(path)  # raises CheckpointError with a clear message
    cfg = acting_config(policy, path)
    try:
        algo = make_algorithm(cfg, policy.obs_dim, goal_size, action_size, _no_rewards, np.random.default_rng(0))
        load_acting_state(algo, policy)
    except (KeyError, TypeError, ValueError, RuntimeError) as e:  # RuntimeError: state_dict mismatch
        raise _unusable(path, e) from None
    act = algo.policy(deterministic=True)

    def act_once(obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        padded = pad_obs(np.asarray(obs, np.float32)[None], policy.obs_dim)
        return act(padded, np.asarray(goal, np.float32)[None])[0]
    return cfg.evaluation_task, act_once

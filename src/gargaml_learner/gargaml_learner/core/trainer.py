"""The epoch loop against any :class:`~.env.VecGoalEnv` (batched, N >= 1): the one loop of the
code base, driven by `gargaml train` (over ROS or in-process) and by in-process runs alike.

An epoch is what the algorithm's ``train_epoch`` does with the run's :class:`~.collector.Collector`
(cycles of episode collection then gradient updates), followed by an evaluation with
deterministic actions on ``cfg.evaluation_task`` / ``cfg.eval_goal_split``, the metrics row
(``history``, metrics.csv) and the checkpoint. **Success** of an episode = the environment's
success flag at the episode's last step (:func:`~.collector.episode_success`), used for train,
post-adaptation and test success alike. What a run shows and records beyond its run directory
(progress, TensorBoard, the ROS layer's bag and topics) reaches the loop as callbacks.

Determinism: torch / numpy are seeded from ``cfg.seed``, the environment from the collector's
per-collection seeds (see :mod:`.collector`). A checkpoint stores networks, optimisers,
normaliser, buffers (optional), RNG states and counters, so ``Trainer.resume(run_dir, env)``
continues exactly. The run directory's layout: :mod:`.run_dir`.
"""
from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

import numpy as np
import torch

from .algorithms import OffPolicyAlgorithm
from .buffer import RewardFn
from .checkpoint import INIT_ONLY, CheckpointError, load_checkpoint, read_policy, save_checkpoint
from .collector import Collector, chain_callbacks, pad_obs, probe_obs_dims
from .config import Config, load_run_config
from .env import VecGoalEnv
from .episodes import CollectedEpisodes, Policy
from .progress import ProgressReporter
from .registry import make_algorithm
from .run_dir import CHECKPOINT_NAME, RunDirectory, acting_config, load_acting_state, policy_state

FRESH_EVAL_SEED = 271828  # goals of "fresh" final evaluations: per-epoch evaluations seed from SeedSequence([seed, 0x5EED])


class Trainer:
    """Runs an algorithm (``cfg.algorithm``) against ``env``, epoch by epoch.

    Args:
        cfg: the run's :class:`Config`.
        env: a :class:`~.env.VecGoalEnv` (the core builds none: ``gargaml_learner.envs.make_env``
            gives the in-process ``FetchVecEnv``, the ROS layer its client).
        run_dir: where config.yaml, metrics.csv and checkpoints go (None: nothing written).
        reward_fn: goal reward for HER ``(ag [..., 3], g [..., 3]) -> r [...]``
            (default: the env's own, ``env.compute_reward``).
        scripted_policy_for: ``task -> Policy``, the scripted controller the first
            ``cfg.scripted_envs`` rows of training batches act with (default: the env's
            ``scripted_policy_for``, where it has one; a scripted collection without either is an error).
        on_transition, on_episode_end: the :class:`~.collector.Collector`'s callbacks (every
            batched env step; every batch of finished episodes).
        on_epoch_end: called with each epoch's metrics row (dict), after its metrics.csv row
            and before its checkpoint.
        before_epoch: called before each epoch of :meth:`train` (e.g. to stop at a signal).
        progress: a :class:`~.progress.ProgressReporter` that :meth:`train` drives; True: one of
            ``cfg`` with its bar on stderr; False: none; None: ``cfg.progress``.
        parallel_tasks: see :class:`~.collector.Collector`.
    """

    def __init__(self, cfg: Config, env: VecGoalEnv | None = None, run_dir: str | os.PathLike | None = None,
                 reward_fn: RewardFn | None = None,
                 scripted_policy_for: Callable[[str], Policy] | None = None,
                 on_transition: Callable[[dict], None] | None = None,
                 on_episode_end: Callable[[CollectedEpisodes], None] | None = None,
                 on_epoch_end: Callable[[dict], None] | None = None,
                 before_epoch: Callable[[], None] | None = None,
                 progress: bool | ProgressReporter | None = None, parallel_tasks: bool = True,
                 _resuming: bool = False, _obs_dim: int | None = None) -> None:
        self.cfg = cfg.validate()
        torch.set_num_threads(cfg.torch_threads)
        if env is None:
            raise TypeError("Trainer needs an env: the core builds none (gargaml_learner.envs.make_env(cfg) "
                            "gives the in-process FetchVecEnv)")
        self.env = env
        self.reward_fn = reward_fn or env.compute_reward
        scripted_policy_for = scripted_policy_for or getattr(env, "scripted_policy_for", None)
        self.on_epoch_end, self.before_epoch = on_epoch_end, before_epoch
        show = cfg.progress if progress is None else progress
        self.progress: ProgressReporter | None = (show if isinstance(show, ProgressReporter)
                                                  else ProgressReporter(cfg, enabled=True) if show else None)
        self.run_dir = RunDirectory(run_dir, cfg) if run_dir is not None else None
        if cfg.max_episode_steps > int(self.env.max_episode_steps):
            raise ValueError(f"max_episode_steps {cfg.max_episode_steps} > env's {self.env.max_episode_steps}")
        torch.manual_seed(cfg.seed)
        self.rng = np.random.default_rng(cfg.seed)

        init_state = None
        if cfg.init_checkpoint and not _resuming:
            init_state = load_checkpoint(cfg.init_checkpoint)["algorithm"]
        self.task_obs_dims = probe_obs_dims(env, [*cfg.tasks, cfg.evaluation_task, *(cfg.eval_tasks or ())])
        self.obs_dim = learner_obs_dim(self.task_obs_dims, init_state, _obs_dim)
        self.algo: OffPolicyAlgorithm = make_algorithm(cfg, self.obs_dim, int(self.env.goal_size),
                                                       int(self.env.action_size), self.reward_fn, self.rng,
                                                       scripted_policy_for=scripted_policy_for)
        if init_state is not None:
            self.algo.load_initialisation(init_state)
        shown = self.progress and self.progress.on_episode_end
        self.collector = Collector(env, obs_dim=self.obs_dim, episode_steps=cfg.max_episode_steps, seed=cfg.seed,
                                   parallel_tasks=parallel_tasks, on_transition=on_transition,
                                   on_episode_end=chain_callbacks(on_episode_end, shown))
        self.epoch = 0
        self.wall_time_s = 0.0
        self.history: list[dict] = []
        if self.run_dir is not None and not _resuming:
            self.run_dir.create(cfg)

    @property
    def env_steps(self) -> int:
        """Training env steps so far (the collector's count)."""
        return self.collector.env_steps

    @property
    def episodes(self) -> int:
        """Training episodes so far (the collector's count)."""
        return self.collector.episodes

    def evaluate(self, task: str | None = None, goal_split: str | None = None, episodes: int | None = None,
                 actor: torch.nn.Module | None = None, seed: int | None = None) -> float:
        """Success rate of the deterministic policy (default: the run's eval task and goal split;
        ``seed``: other goals than the per-epoch evaluation's, e.g. a final test on fresh episodes)."""
        n = self.cfg.eval_episodes if episodes is None else episodes
        return self.collector.success_rate(task or self.cfg.evaluation_task, goal_split or self.cfg.eval_goal_split,
                                           n, self.algo.policy(actor, deterministic=True), seed=seed)

    # ------------------------------------------------------------------ the loop
    def train(self, epochs: int | None = None, *, offline: bool = False,
              offline_updates: int | None = None) -> list[dict]:
        """Run epochs until ``cfg.epochs`` (or ``epochs`` more); ``offline``: offline epochs
        (:meth:`train_offline_epoch` of ``offline_updates``). Returns the rows of this call."""
        end = self.cfg.epochs if epochs is None else self.epoch + epochs
        rows = []
        if self.progress is not None:
            self.progress.start(self, end)
        try:
            while self.epoch < end:
                if self.before_epoch is not None:
                    self.before_epoch()
                rows.append(self.train_offline_epoch(offline_updates) if offline else self.train_epoch())
        finally:
            if self.progress is not None:
                self.progress.close()
        return rows

    def train_epoch(self) -> dict:
        """One epoch of ``cfg.algorithm`` (collection + updates), evaluation, CSV row, checkpoint."""
        t0 = time.perf_counter()
        return self._finish_epoch(self.algo.train_epoch(self.collector), t0)

    def train_offline_epoch(self, n_updates: int | None = None) -> dict:
        """An epoch without collecting: ``n_updates`` (default cycles * gradient_updates) updates
        per task on the stored data (see :func:`fill_buffer_from_transitions`), then the usual
        evaluation (skipped when ``cfg.eval_episodes == 0``), CSV row and checkpoint."""
        t0 = time.perf_counter()
        n = self.cfg.cycles * self.cfg.gradient_updates if n_updates is None else int(n_updates)
        stats = self.algo.train_offline_epoch(n)
        stats.setdefault("train_success", float("nan"))
        return self._finish_epoch(stats, t0)

    def _finish_epoch(self, stats: dict, t0: float) -> dict:
        """Evaluate, then the epoch's row to history, metrics.csv and the callbacks, then the checkpoint."""
        test_success = self.evaluate()
        # the deterministic evaluation of the run's own eval task is not run a second time
        per_task = {f"test_success_{task}": test_success if task == self.cfg.evaluation_task
                    else self.evaluate(task=task) for task in self.cfg.eval_tasks or ()}
        self.epoch += 1
        self.wall_time_s += time.perf_counter() - t0
        row = {"epoch": self.epoch, "env_steps": self.env_steps, "episodes": self.episodes,
               "grad_updates": self.algo.grad_updates, "wall_time_s": round(self.wall_time_s, 3),
               "test_success": test_success, **per_task, **stats}
        self.history.append(row)
        if self.run_dir is not None:
            self.run_dir.append_metrics(row)
        if self.on_epoch_end is not None:  # before the checkpoint (the ROS layer closes its bag file here)
            self.on_epoch_end(row)
        if self.progress is not None:
            self.progress.on_epoch_end(row)
        every = self.cfg.checkpoint_every
        if self.run_dir is not None and ((every > 0 and self.epoch % every == 0) or self.epoch >= self.cfg.epochs):
            self.save_checkpoint()
            self.run_dir.save_policy(policy_state(self.cfg, self.algo, epoch=self.epoch, env_steps=self.env_steps))
        return row

    def fill_buffer_from_transitions(self, episodes: Iterable[Mapping[str, Any]], meta: bool = False) -> int:
        """See :func:`fill_buffer_from_transitions`."""
        return fill_buffer_from_transitions(self.algo, episodes, meta=meta, default_task=self.cfg.tasks[0])

    # ------------------------------------------------------------------ checkpoints
    def checkpoint_state(self) -> dict:
        c = self.collector
        return {"config": self.cfg.to_dict(), "algorithm_name": self.cfg.algorithm,
                "algorithm": self.algo.state_dict(include_buffers=self.cfg.checkpoint_buffer),
                "trainer": {"epoch": self.epoch, "env_steps": c.env_steps, "episodes": c.episodes,
                            "collections": c.collections, "wall_time_s": self.wall_time_s,
                            "obs_dim": self.obs_dim},
                "rng": {"numpy": self.rng.bit_generator.state, "torch": torch.get_rng_state()},
                "history": [{k: v for k, v in r.items()} for r in self.history]}

    def save_checkpoint(self, path: str | os.PathLike | None = None) -> Path:
        """Write a checkpoint (default ``run_dir/checkpoints/last.pt``)."""
        if path is None:
            if self.run_dir is None:
                raise ValueError("no path and no run_dir")
            path = self.run_dir.checkpoint_path
        return save_checkpoint(path, self.checkpoint_state())

    def load_checkpoint(self, path: str | os.PathLike) -> None:
        """Restore the full training state (networks, optimisers, buffers, RNG, counters)."""
        self._restore(load_checkpoint(path), path)

    def _restore(self, state: dict, path: str | os.PathLike) -> None:
        if state.get(INIT_ONLY):
            raise CheckpointError(f"{path} holds only a fine-tuning init (networks and normaliser, no replay buffers "
                                  "or optimiser states): it starts fine-tuning runs, it cannot resume its own run")
        if state.get("algorithm_name") != self.cfg.algorithm:
            raise CheckpointError(f"{path} holds a {state.get('algorithm_name')!r} run, not {self.cfg.algorithm!r}")
        if int(state["trainer"]["obs_dim"]) != self.obs_dim:
            raise CheckpointError(f"{path}: obs_dim {state['trainer']['obs_dim']} != {self.obs_dim}")
        self.algo.load_state_dict(state["algorithm"])
        t, c = state["trainer"], self.collector
        self.epoch, c.env_steps, c.episodes = int(t["epoch"]), int(t["env_steps"]), int(t["episodes"])
        c.collections, self.wall_time_s = int(t["collections"]), float(t["wall_time_s"])
        self.rng.bit_generator.state = state["rng"]["numpy"]
        torch.set_rng_state(state["rng"]["torch"])
        self.history = list(state["history"])

    @classmethod
    def from_policy(cls, path: str | os.PathLike, env: VecGoalEnv) -> "Trainer":
        """An evaluation-only trainer (nothing written, a one-episode replay buffer) acting with the
        policy of ``path``: a policy file (``policy.pt``) or a training checkpoint. ``epoch`` and
        ``env_steps`` are those the policy was saved at."""
        policy = read_policy(path)
        try:
            trainer = cls(acting_config(policy, path), env, run_dir=None, _obs_dim=policy.obs_dim)
            load_acting_state(trainer.algo, policy)
        except (KeyError, TypeError, ValueError, RuntimeError) as e:  # RuntimeError: state_dict mismatch
            raise CheckpointError(f"{path}: not a usable gargaml policy ({type(e).__name__}: {e})") from None
        trainer.epoch, trainer.collector.env_steps = policy.epoch, policy.env_steps
        return trainer

    @classmethod
    def resume(cls, run_dir: str | os.PathLike, env: VecGoalEnv | None = None,
               checkpoint: str | os.PathLike | None = None, cfg: Config | None = None,
               write_metrics: bool = True, **kwargs: Any) -> "Trainer":
        """Continue the run in ``run_dir`` from its last checkpoint (metrics.csv is rewritten up to it).

        Args:
            cfg: the run's config with the changes a resume may make (more epochs, no progress bar);
                default: ``run_dir/config.yaml`` as saved.
            write_metrics: False restores without touching ``run_dir`` (a dry run that checks the checkpoint).
        """
        cfg = load_run_config(Path(run_dir)) if cfg is None else cfg
        path = checkpoint or Path(run_dir) / CHECKPOINT_NAME
        state = load_checkpoint(path)
        try:
            obs_dim = int(state["trainer"]["obs_dim"])
        except (KeyError, TypeError, ValueError):
            raise CheckpointError(f"{path}: not a training checkpoint (no trainer state)") from None
        trainer = cls(cfg, env, run_dir=run_dir, _resuming=True, _obs_dim=obs_dim, **kwargs)
        trainer._restore(state, path)
        if write_metrics:
            trainer.run_dir.rewrite_metrics(trainer.history)
        return trainer


def learner_obs_dim(task_obs_dims: Mapping[str, int], init_state: dict | None, resumed_obs_dim: int | None) -> int:
    """The learner's observation size: the largest of its tasks', or that of the fine-tuning init
    (``init_state``) or of the resumed run, which may be larger, never smaller."""
    obs_dim = max(task_obs_dims.values())
    if init_state is not None:
        if int(init_state["obs_dim"]) < obs_dim:
            raise CheckpointError(f"init checkpoint has obs_dim {init_state['obs_dim']} < {obs_dim} needed "
                                  f"by tasks {dict(task_obs_dims)}")
        obs_dim = int(init_state["obs_dim"])
    if resumed_obs_dim is not None:  # the run's own (a fine-tuning init may have set a larger one)
        if resumed_obs_dim < obs_dim:
            raise CheckpointError(f"checkpoint has obs_dim {resumed_obs_dim} < {obs_dim} needed by tasks "
                                  f"{dict(task_obs_dims)}")
        obs_dim = resumed_obs_dim
    return obs_dim


def fill_buffer_from_transitions(algo: OffPolicyAlgorithm, episodes: Iterable[Mapping[str, Any]],
                                 meta: bool = False, default_task: str | None = None) -> int:
    """Load episodes reconstructed elsewhere (e.g. from rosbag transitions) into the replay buffers.

    Each episode is a mapping with ``obs`` [T+1, obs_dim] (smaller obs are zero-padded),
    ``ag`` [T+1, 3], ``g`` [3], ``actions`` [T, 4] and ``task`` (str; default ``default_task``),
    T <= cfg.max_episode_steps. Goes to ``algo.buffer_for(task)`` (GARGAML: R_meta_i if ``meta``)
    and to the normaliser statistics. Returns the number of episodes added.
    """
    n = 0
    for ep in episodes:
        obs = np.asarray(ep["obs"], np.float32)
        if obs.shape[-1] > algo.obs_dim:
            raise ValueError(f"episode obs_dim {obs.shape[-1]} > learner obs_dim {algo.obs_dim}")
        obs = pad_obs(obs, algo.obs_dim)
        ag = np.asarray(ep["ag"], np.float32)
        goal = np.asarray(ep["g"], np.float32).reshape(-1)
        actions = np.asarray(ep["actions"], np.float32)
        task = str(ep.get("task") or default_task or "")
        T = actions.shape[0]
        if obs.shape[0] != T + 1 or ag.shape[0] != T + 1:
            raise ValueError(f"episode needs obs/ag of length T+1={T + 1}, got {obs.shape[0]}/{ag.shape[0]}")
        buffer = algo.meta_buffer_for(task) if meta else algo.buffer_for(task)  # type: ignore[attr-defined]
        buffer.add_episodes(obs[None], ag[None], goal[None], actions[None], task)
        algo.normalizer.update(obs, np.concatenate([ag, goal[None]], 0))
        n += 1
    return n

"""Training loop against any :class:`~.env.VecGoalEnv` (batched, N >= 1).

An epoch is what the algorithm's ``train_epoch`` does (cycles of episode
collection then gradient updates), followed by an evaluation with
deterministic actions on ``cfg.evaluation_task`` / ``cfg.eval_goal_split``.
**Success** of an episode = the environment's success flag at the episode's
last step (:func:`episode_success`), used for train, post-adaptation and test
success alike.

Run directory layout::

    run_dir/config.yaml           effective config
    run_dir/metrics.csv           one row per epoch (METRIC_COLUMNS, then test_success_<task>
                                  for each of cfg.eval_tasks)
    run_dir/checkpoints/last.pt   latest checkpoint (resume / fine-tuning init)

Determinism: torch / numpy are seeded from ``cfg.seed`` and the environment is
re-seeded (``env.set_task(..., seed=s)``) at every collection with
``s = SeedSequence([cfg.seed, k])`` (k counts collections; evaluation always
uses the same seed, hence the same goals each epoch). Tasks collected side by side
(``collect_tasks`` on a :class:`~.env.TaskGroupedEnv`) take the same seeds, one per
task in request order, for their groups: deterministic for a given grouping, though
not the episodes of the sequential path (a group of n_g < N instances runs more
batches from fewer seeded streams). A checkpoint stores
networks, optimisers, normaliser, buffers (optional), RNG states and counters,
so ``Trainer.resume(run_dir, env)`` continues exactly.
"""
from __future__ import annotations

import csv
import dataclasses
import math
import os
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

import numpy as np
import torch

from .algorithms import OffPolicyAlgorithm
from .buffer import RewardFn
from .checkpoint import POLICY_FORMAT, CheckpointError, load_checkpoint, read_policy, save_checkpoint
from .config import Config, load_run_config
from .env import ObsDict, TaskGroupedEnv, VecGoalEnv
from .episodes import CollectedEpisodes, Policy, TaskRequest
from .registry import make_algorithm

METRIC_COLUMNS = ("epoch", "task", "env_steps", "episodes", "grad_updates", "wall_time_s", "train_success",
                  "test_success", "post_adapt_success", "critic_loss", "actor_loss", "alpha", "entropy",
                  "td_target", "meta_loss", "meta_grad_norm")
CHECKPOINT_NAME = "checkpoints/last.pt"
FRESH_EVAL_SEED = 271828  # goals of "fresh" final evaluations: per-epoch evaluations seed from SeedSequence([seed, 0x5EED])
POLICY_NAME = "policy.pt"  # the actor and normaliser alone (Trainer.policy_state), written with each checkpoint


def pad_obs(obs: np.ndarray, obs_dim: int) -> np.ndarray:
    """Zero-pad observations [..., d] to obs_dim (tasks with smaller observations share a learner)."""
    d = obs.shape[-1]
    if d == obs_dim:
        return obs
    out = np.zeros((*obs.shape[:-1], obs_dim), np.float32)
    out[..., :d] = obs
    return out


def episode_success(step_successes: np.ndarray) -> np.ndarray:
    """Success of episodes from their per-step success flags [N, T]: reached at the last step."""
    return np.asarray(step_successes, bool)[:, -1]


class _EpisodeArrays:
    """n episodes of T steps while they are collected (observations zero-padded to obs_dim)."""

    def __init__(self, first: ObsDict, *, T: int, obs_dim: int, goal_size: int, action_size: int) -> None:
        n = np.asarray(first["observation"]).shape[0]
        self.n, self.obs_dim = n, obs_dim
        self.obs = np.zeros((n, T + 1, obs_dim), np.float32)
        self.ag = np.zeros((n, T + 1, goal_size), np.float32)
        self.actions = np.zeros((n, T, action_size), np.float32)
        self.rewards = np.zeros((n, T), np.float32)
        self.successes = np.zeros((n, T), bool)
        self.goal = np.asarray(first["desired_goal"], np.float32).copy()
        self.obs[:, 0], self.ag[:, 0] = pad_obs(np.asarray(first["observation"]), obs_dim), first["achieved_goal"]

    def record(self, t: int, action: np.ndarray, od: ObsDict, reward: np.ndarray, success: np.ndarray) -> None:
        """Step t's action and what the env answered."""
        self.obs[:, t + 1] = pad_obs(np.asarray(od["observation"]), self.obs_dim)
        self.ag[:, t + 1] = od["achieved_goal"]
        self.actions[:, t], self.rewards[:, t], self.successes[:, t] = action, reward, success

    def transition(self, t: int) -> dict:
        """Step t's arrays as ``on_transition`` shows them (views, [n, ...])."""
        return {"obs": self.obs[:, t], "action": self.actions[:, t], "reward": self.rewards[:, t],
                "next_obs": self.obs[:, t + 1], "achieved_goal": self.ag[:, t],
                "next_achieved_goal": self.ag[:, t + 1], "desired_goal": self.goal, "success": self.successes[:, t]}

    def episodes(self, task: str, phase: str, goal_split: str) -> CollectedEpisodes:
        T = self.actions.shape[1]
        return CollectedEpisodes(task, phase, goal_split, self.obs, self.ag, self.goal, self.actions, self.rewards,
                                 episode_success(self.successes), np.full(self.n, T, np.int64), batch_envs=self.n)


class Trainer:
    """Runs an algorithm (``cfg.algorithm``) against ``env``.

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
        on_transition: called after every batched env step with a dict of numpy arrays
            (obs, action, reward, next_obs, achieved_goal, next_achieved_goal, desired_goal,
            success: [N, ...]) and task, phase ('train'|'meta'|'eval'), goal_split, t, env_steps;
            from :meth:`collect_tasks` on groups, one call per group and step ([n_g, ...]) with
            ``episode_offset``: the episodes of the groups before it in the same round.
        on_episode_end: called with the :class:`CollectedEpisodes` of each batch of N finished episodes.
        on_epoch_end: called with each epoch's metrics row (dict).
        progress: show a tqdm bar over epochs (default ``cfg.progress``).
        parallel_tasks: let :meth:`collect_tasks` collect several tasks side by side on a
            :class:`~.env.TaskGroupedEnv` (False: one after the other, e.g. to compare timings).
    """

    def __init__(self, cfg: Config, env: VecGoalEnv | None = None, run_dir: str | os.PathLike | None = None,
                 reward_fn: RewardFn | None = None,
                 scripted_policy_for: Callable[[str], Policy] | None = None,
                 on_transition: Callable[[dict], None] | None = None,
                 on_episode_end: Callable[[CollectedEpisodes], None] | None = None,
                 on_epoch_end: Callable[[dict], None] | None = None,
                 progress: bool | None = None, parallel_tasks: bool = True, _resuming: bool = False,
                 _obs_dim: int | None = None) -> None:
        self.cfg = cfg.validate()
        torch.set_num_threads(cfg.torch_threads)
        if env is None:
            raise TypeError("Trainer needs an env: the core builds none (gargaml_learner.envs.make_env(cfg) "
                            "gives the in-process FetchVecEnv)")
        self.env = env
        self.reward_fn = reward_fn or env.compute_reward
        scripted_policy_for = scripted_policy_for or getattr(env, "scripted_policy_for", None)
        self.on_transition, self.on_episode_end, self.on_epoch_end = on_transition, on_episode_end, on_epoch_end
        self.progress = cfg.progress if progress is None else progress
        self.parallel_tasks = parallel_tasks
        self.run_dir = Path(run_dir) if run_dir is not None else None
        if cfg.max_episode_steps > int(self.env.max_episode_steps):
            raise ValueError(f"max_episode_steps {cfg.max_episode_steps} > env's {self.env.max_episode_steps}")
        torch.manual_seed(cfg.seed)
        self.rng = np.random.default_rng(cfg.seed)

        init_state = None
        if cfg.init_checkpoint and not _resuming:
            init_state = load_checkpoint(cfg.init_checkpoint)["algorithm"]
        self.task_obs_dims = self._probe_obs_dims()
        obs_dim = max(self.task_obs_dims.values())
        if init_state is not None:
            if int(init_state["obs_dim"]) < obs_dim:
                raise CheckpointError(f"init checkpoint has obs_dim {init_state['obs_dim']} < {obs_dim} needed "
                                      f"by tasks {self.task_obs_dims}")
            obs_dim = int(init_state["obs_dim"])
        if _obs_dim is not None:  # resuming: the run's own (a fine-tuning init may have set a larger one)
            if _obs_dim < obs_dim:
                raise CheckpointError(f"checkpoint has obs_dim {_obs_dim} < {obs_dim} needed by tasks "
                                      f"{self.task_obs_dims}")
            obs_dim = _obs_dim
        self.obs_dim = obs_dim
        self.algo: OffPolicyAlgorithm = make_algorithm(cfg, obs_dim, int(self.env.goal_size),
                                                       int(self.env.action_size), self.reward_fn, self.rng,
                                                       scripted_policy_for=scripted_policy_for)
        if init_state is not None:
            self.algo.load_initialisation(init_state)
        self.epoch = 0
        self.env_steps = 0
        self.episodes = 0
        self.collections = 0
        self.wall_time_s = 0.0
        self.history: list[dict] = []
        if self.run_dir is not None and not _resuming:
            self.run_dir.mkdir(parents=True, exist_ok=True)
            cfg.save(self.run_dir / "config.yaml")
            self._write_metrics_csv()

    # ------------------------------------------------------------------ environment
    def _probe_obs_dims(self) -> dict[str, int]:
        dims = {}
        for task in dict.fromkeys([*self.cfg.tasks, self.cfg.evaluation_task, *(self.cfg.eval_tasks or ())]):
            self.env.set_task(task)
            dims[task] = int(self.env.observation_size)
        return dims

    def _env_seed(self, phase: str) -> int:
        key = [self.cfg.seed, 0x5EED] if phase == "eval" else [self.cfg.seed, self.collections]
        return int(np.random.SeedSequence(key).generate_state(1)[0] % (2 ** 31 - 2 ** 16))

    def collect(self, task: str, goal_split: str, n_episodes: int, policy: Policy, phase: str = "train",
                seed: int | None = None) -> CollectedEpisodes:
        """Run ceil(n_episodes / N) * N episodes of ``task`` with ``policy`` (N = env.num_envs);
        ``seed`` (default: the run's, per phase) seeds the env's goals and resets."""
        env, T, N = self.env, self.cfg.max_episode_steps, int(self.env.num_envs)
        env.set_task(task, goal_split=goal_split, seed=self._env_seed(phase) if seed is None else seed)
        if phase != "eval":
            self.collections += 1
        context = {"task": task, "phase": phase, "goal_split": goal_split}
        parts = []
        for _ in range(math.ceil(n_episodes / N)):
            batch = self._new_batch(env.reset())
            for t in range(T):
                a = policy(batch.obs[:, t], batch.goal)
                batch.record(t, a, *env.step(a))
                self._stepped(batch, t, context)
            parts.append(self._finished(batch, context))
        return CollectedEpisodes.concatenate(parts)

    def collects_in_parallel(self, n_tasks: int) -> bool:
        """Whether ``collect_tasks`` runs ``n_tasks`` tasks side by side: the env is a
        :class:`~.env.TaskGroupedEnv` with at least that many groups (and the trainer allows it)."""
        return (self.parallel_tasks and n_tasks >= 2 and isinstance(self.env, TaskGroupedEnv)
                and n_tasks <= int(self.env.num_groups))

    def collect_tasks(self, requests: Sequence[TaskRequest], *, goal_split: str,
                      phase: str = "train") -> Iterator[CollectedEpisodes]:
        """The episodes of each request, in request order, each task seeded as ``collect`` would
        seed it (one collection after the other: the same seeds, in the same order).

        Where :meth:`collects_in_parallel`, request j runs on group j of the env, all groups in
        the same step rounds, with ceil(n_episodes / n_j) * n_j episodes (n_j instances in group
        j); else ``collect`` one request after the other. Lazy in that case: a caller that stores
        each task's episodes before asking for the next collects exactly as it did with
        ``collect`` calls (the next task's policy sees the normaliser updated by the last one).
        """
        requests = list(requests)
        if not self.collects_in_parallel(len(requests)):
            for r in requests:
                yield self.collect(r.task, goal_split, r.n_episodes, r.policy, phase=phase)
            return
        yield from self._collect_grouped(requests, goal_split, phase)

    def _collect_grouped(self, requests: list[TaskRequest], goal_split: str, phase: str) -> list[CollectedEpisodes]:
        seeds = []
        for _ in requests:  # the seeds the sequential path would give, in its order
            seeds.append(self._env_seed(phase))
            if phase != "eval":
                self.collections += 1
        sizes = self.env.set_group_tasks([(r.task, goal_split, seed) for r, seed in zip(requests, seeds)])
        rounds = [math.ceil(r.n_episodes / n) for r, n in zip(requests, sizes)]
        parts: list[list[CollectedEpisodes]] = [[] for _ in requests]
        for k in range(max(rounds)):
            active = [j for j in range(len(requests)) if k < rounds[j]]
            for j, episodes in self._grouped_round(requests, active, goal_split, phase).items():
                parts[j].append(episodes)
        return [CollectedEpisodes.concatenate(p) for p in parts]

    def _grouped_round(self, requests: list[TaskRequest], active: list[int], goal_split: str,
                       phase: str) -> dict[int, CollectedEpisodes]:
        """One batch of episodes on each active group: T step rounds, each stepping all of them."""
        env, T = self.env, self.cfg.max_episode_steps
        first = env.reset_groups(active)
        batches = {j: self._new_batch(first[j]) for j in active}
        contexts = {j: {"task": requests[j].task, "phase": phase, "goal_split": goal_split} for j in active}
        for t in range(T):
            actions = {j: requests[j].policy(b.obs[:, t], b.goal) for j, b in batches.items()}
            results = env.step_groups(actions)
            # the episodes of the earlier groups in this round: a recorder numbering episodes
            # from its own count then gives each group's episodes numbers of their own
            offset = 0
            for j, b in batches.items():
                b.record(t, actions[j], *results[j])
                self._stepped(b, t, {**contexts[j], "episode_offset": offset})
                offset += b.n
        return {j: self._finished(b, contexts[j]) for j, b in batches.items()}

    def _new_batch(self, first: ObsDict) -> "_EpisodeArrays":
        return _EpisodeArrays(first, T=self.cfg.max_episode_steps, obs_dim=self.obs_dim,
                              goal_size=int(self.env.goal_size), action_size=int(self.env.action_size))

    def _stepped(self, batch: "_EpisodeArrays", t: int, context: dict) -> None:
        """Count a batched step of ``batch`` at time t and show it to ``on_transition``."""
        if context["phase"] != "eval":
            self.env_steps += batch.n
        if self.on_transition is not None:
            self.on_transition({**context, "t": t, "env_steps": self.env_steps, **batch.transition(t)})

    def _finished(self, batch: "_EpisodeArrays", context: dict) -> CollectedEpisodes:
        """The finished episodes of ``batch``, counted and shown to ``on_episode_end``."""
        episodes = batch.episodes(context["task"], context["phase"], context["goal_split"])
        if context["phase"] != "eval":
            self.episodes += batch.n
        if self.on_episode_end is not None:
            self.on_episode_end(episodes)
        return episodes

    def evaluate(self, task: str | None = None, goal_split: str | None = None, episodes: int | None = None,
                 actor: torch.nn.Module | None = None, seed: int | None = None) -> float:
        """Success rate of the deterministic policy (default: the run's eval task and goal split;
        ``seed``: other goals than the per-epoch evaluation's, e.g. a final test on fresh episodes)."""
        task = task or self.cfg.evaluation_task
        goal_split = goal_split or self.cfg.eval_goal_split
        n = self.cfg.eval_episodes if episodes is None else episodes
        if n <= 0:
            return float("nan")
        eps = self.collect(task, goal_split, n, self.algo.policy(actor, deterministic=True), phase="eval", seed=seed)
        return float(eps.success.mean())

    # ------------------------------------------------------------------ training
    def train_epoch(self) -> dict:
        """One epoch of ``cfg.algorithm`` (collection + updates), evaluation, CSV row, checkpoint."""
        t0 = time.perf_counter()
        return self._finish_epoch(self.algo.train_epoch(self), t0)

    def train_offline_epoch(self, n_updates: int | None = None) -> dict:
        """An epoch without collecting: ``n_updates`` (default cycles * gradient_updates) updates
        per task on the stored data (see :func:`fill_buffer_from_transitions`), then the usual
        evaluation (skipped when ``cfg.eval_episodes == 0``), CSV row and checkpoint."""
        t0 = time.perf_counter()
        n = self.cfg.cycles * self.cfg.gradient_updates if n_updates is None else int(n_updates)
        stats = self.algo.train_offline_epoch(n)
        stats.setdefault("train_success", float("nan"))
        return self._finish_epoch(stats, t0)

    @property
    def metric_columns(self) -> tuple[str, ...]:
        """metrics.csv columns: METRIC_COLUMNS, then one test-success column per ``cfg.eval_tasks``."""
        return METRIC_COLUMNS + tuple(f"test_success_{task}" for task in self.cfg.eval_tasks or ())

    def _finish_epoch(self, stats: dict, t0: float) -> dict:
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
            self._append_metrics(row)
        if self.on_epoch_end is not None:  # before the checkpoint (the ROS layer closes its bag file here)
            self.on_epoch_end(row)
        if self.run_dir is not None:
            every = self.cfg.checkpoint_every
            if (every > 0 and self.epoch % every == 0) or self.epoch >= self.cfg.epochs:
                self.save_checkpoint()
                save_checkpoint(self.run_dir / POLICY_NAME, self.policy_state(), fmt=POLICY_FORMAT)
        return row

    def train(self, epochs: int | None = None) -> list[dict]:
        """Run until ``cfg.epochs`` (or ``epochs`` more epochs). Returns the rows of this call."""
        end = self.cfg.epochs if epochs is None else self.epoch + epochs
        rows = []
        bar = None
        if self.progress:
            from tqdm import tqdm
            bar = tqdm(total=end, initial=self.epoch, desc=self.cfg.algorithm, unit="epoch",
                       disable=None)  # None: off when stderr is not a terminal
        try:
            while self.epoch < end:
                row = self.train_epoch()
                rows.append(row)
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(test=f"{row['test_success']:.2f}", train=f"{row['train_success']:.2f}")
        finally:
            if bar is not None:
                bar.close()
        return rows

    def fill_buffer_from_transitions(self, episodes: Iterable[Mapping[str, Any]], meta: bool = False) -> int:
        """See :func:`fill_buffer_from_transitions`."""
        return fill_buffer_from_transitions(self.algo, episodes, meta=meta, default_task=self.cfg.tasks[0])

    # ------------------------------------------------------------------ metrics / checkpoints
    def _write_metrics_csv(self) -> None:
        with open(self.run_dir / "metrics.csv", "w", newline="") as f:
            w = csv.DictWriter(f, self.metric_columns, extrasaction="ignore")
            w.writeheader()
            for row in self.history:
                w.writerow(_fmt(row))

    def _append_metrics(self, row: dict) -> None:
        with open(self.run_dir / "metrics.csv", "a", newline="") as f:
            csv.DictWriter(f, self.metric_columns, extrasaction="ignore").writerow(_fmt(row))

    def checkpoint_state(self) -> dict:
        return {"config": self.cfg.to_dict(), "algorithm_name": self.cfg.algorithm,
                "algorithm": self.algo.state_dict(include_buffers=self.cfg.checkpoint_buffer),
                "trainer": {"epoch": self.epoch, "env_steps": self.env_steps, "episodes": self.episodes,
                            "collections": self.collections, "wall_time_s": self.wall_time_s,
                            "obs_dim": self.obs_dim},
                "rng": {"numpy": self.rng.bit_generator.state, "torch": torch.get_rng_state()},
                "history": [{k: v for k, v in r.items()} for r in self.history]}

    def policy_state(self) -> dict:
        """What acting and evaluating need, and no more (``run_dir/policy.pt``, ~0.3 MB against a
        training checkpoint's tens of MB): the config, the actor and the normaliser."""
        return {"config": self.cfg.to_dict(), "actor": self.algo.sac.actor.state_dict(),
                "normalizer": self.algo.normalizer.state_dict(),
                "trainer": {"epoch": self.epoch, "env_steps": self.env_steps, "obs_dim": self.obs_dim}}

    @classmethod
    def from_policy(cls, path: str | os.PathLike, env: VecGoalEnv) -> "Trainer":
        """An evaluation-only trainer (nothing written, a one-episode replay buffer) acting with the
        policy of ``path``: a policy file (``policy.pt``) or a training checkpoint. ``epoch`` and
        ``env_steps`` are those the policy was saved at."""
        policy = read_policy(path)
        try:
            cfg = Config.from_dict(policy.config)
            # no init to load, no replay to fill: a buffer of one episode
            cfg = dataclasses.replace(cfg, buffer_size=cfg.max_episode_steps, init_checkpoint=None, progress=False)
            trainer = cls(cfg, env, run_dir=None, _obs_dim=policy.obs_dim)
            trainer.algo.sac.actor.load_state_dict(policy.actor)
            trainer.algo.normalizer.load_state_dict(policy.normalizer)
        except (KeyError, TypeError, ValueError, RuntimeError) as e:  # RuntimeError: state_dict mismatch
            raise CheckpointError(f"{path}: not a usable gargaml policy ({type(e).__name__}: {e})") from None
        trainer.epoch, trainer.env_steps = policy.epoch, policy.env_steps
        return trainer

    def save_checkpoint(self, path: str | os.PathLike | None = None) -> Path:
        """Write a checkpoint (default ``run_dir/checkpoints/last.pt``)."""
        if path is None:
            if self.run_dir is None:
                raise ValueError("no path and no run_dir")
            path = self.run_dir / CHECKPOINT_NAME
        return save_checkpoint(path, self.checkpoint_state())

    def load_checkpoint(self, path: str | os.PathLike) -> None:
        """Restore the full training state (networks, optimisers, buffers, RNG, counters)."""
        self._restore(load_checkpoint(path), path)

    def _restore(self, state: dict, path: str | os.PathLike) -> None:
        if state.get("algorithm_name") != self.cfg.algorithm:
            raise CheckpointError(f"{path} holds a {state.get('algorithm_name')!r} run, not {self.cfg.algorithm!r}")
        if int(state["trainer"]["obs_dim"]) != self.obs_dim:
            raise CheckpointError(f"{path}: obs_dim {state['trainer']['obs_dim']} != {self.obs_dim}")
        self.algo.load_state_dict(state["algorithm"])
        t = state["trainer"]
        self.epoch, self.env_steps, self.episodes = int(t["epoch"]), int(t["env_steps"]), int(t["episodes"])
        self.collections, self.wall_time_s = int(t["collections"]), float(t["wall_time_s"])
        self.rng.bit_generator.state = state["rng"]["numpy"]
        torch.set_rng_state(state["rng"]["torch"])
        self.history = list(state["history"])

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
        run_dir = Path(run_dir)
        cfg = load_run_config(run_dir) if cfg is None else cfg
        path = checkpoint or run_dir / CHECKPOINT_NAME
        state = load_checkpoint(path)
        try:
            obs_dim = int(state["trainer"]["obs_dim"])
        except (KeyError, TypeError, ValueError):
            raise CheckpointError(f"{path}: not a training checkpoint (no trainer state)") from None
        trainer = cls(cfg, env, run_dir=run_dir, _resuming=True, _obs_dim=obs_dim, **kwargs)
        trainer._restore(state, path)
        if write_metrics:
            trainer._write_metrics_csv()
        return trainer


def _fmt(row: dict) -> dict:
    return {k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()}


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

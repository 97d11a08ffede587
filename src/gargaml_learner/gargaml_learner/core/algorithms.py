"""The learning algorithms, selectable by name: ``sac_her``, ``mtl``, ``gargaml``.

All share :class:`OffPolicyAlgorithm` (normaliser, SAC agent, episode buffers
with HER, sampling). Each implements ``train_epoch(collector)``, running
episodes with the trainer's collector only (``collector.collect``, typed by
:class:`~.episodes.EpisodeCollector`); the trainer owns the epoch loop,
evaluation, logging and checkpoints. ``registry.make_algorithm`` picks one by name.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
import torch

from .buffer import EpisodeReplayBuffer, RewardFn
from .config import Config
from .episodes import CollectedEpisodes, EpisodeCollector, Policy
from .normalizer import GoalObsNormalizer
from .sac import SAC


class OffPolicyAlgorithm:
    """Shared SAC + HER machinery. Subclasses define buffers and ``train_epoch``."""

    name = "base"
    sac_optimisers = True  # False: the subclass steps the SAC networks with optimisers of its own

    def __init__(self, cfg: Config, obs_dim: int, goal_dim: int, action_dim: int, reward_fn: RewardFn,
                 rng: np.random.Generator, scripted_policy_for: Callable[[str], Policy] | None = None) -> None:
        self.cfg = cfg
        self.scripted_policy_for = scripted_policy_for  # task -> the task's scripted controller (the env's)
        self.obs_dim, self.goal_dim, self.action_dim = obs_dim, goal_dim, action_dim
        self.reward_fn = reward_fn
        self.rng = rng
        self.normalizer = GoalObsNormalizer(obs_dim, goal_dim, eps=cfg.norm_eps, clip=cfg.norm_clip,
                                            clip_obs=cfg.clip_obs, enabled=cfg.normalize)
        self.sac = self.make_sac(optimisers=self.sac_optimisers)
        self.buffers: dict[str, EpisodeReplayBuffer] = {}
        self.grad_updates = 0

    def make_sac(self, optimisers: bool = True) -> SAC:
        """The SAC agent of ``cfg`` (``optimisers=False``: the algorithm steps it itself)."""
        c = self.cfg
        clip_return = None
        if c.clip_return:
            clip_return = (1.0 if c.reward_type == "binary" else -1.0) / (1.0 - c.gamma)
        return SAC(obs_dim=self.obs_dim, goal_dim=self.goal_dim, action_dim=self.action_dim,
                   normalizer=self.normalizer, hidden_sizes=tuple(c.hidden_sizes), actor_lr=c.actor_lr,
                   critic_lr=c.critic_lr, alpha_lr=c.alpha_lr, gamma=c.gamma, tau=c.tau, init_alpha=c.init_alpha,
                   learn_alpha=c.learn_alpha, target_entropy=c.target_entropy, clip_return=clip_return,
                   log_std_min=c.log_std_min, log_std_max=c.log_std_max, device=c.device, precision=c.precision,
                   update=c.sac_update, optimisers=optimisers)

    def execution(self) -> dict[str, str]:
        """How this run's updates execute on this machine (recorded in run.yaml): the resolved
        precision (``auto`` chosen per CPU) and the SAC update path."""
        return {"precision": self.sac.precision, "sac_update": self.sac.update_impl}

    # --- buffers ---
    def make_buffer(self) -> EpisodeReplayBuffer:
        c = self.cfg
        return EpisodeReplayBuffer(capacity=c.buffer_size, max_episode_steps=c.max_episode_steps,
                                   obs_dim=self.obs_dim, goal_dim=self.goal_dim, action_dim=self.action_dim,
                                   reward_fn=self.reward_fn, k_her=c.k_her, her=c.her, rng=self.rng,
                                   gamma=c.gamma, n_step=c.n_step)

    def buffer_for(self, task: str) -> EpisodeReplayBuffer:
        """The buffer that episodes of ``task`` go to (offline fill uses this too)."""
        raise NotImplementedError

    def store(self, buffer: EpisodeReplayBuffer, episodes: CollectedEpisodes) -> None:
        """Add episodes to a buffer and to the normaliser statistics."""
        buffer.add_episodes(episodes.obs, episodes.ag, episodes.goal, episodes.actions, episodes.task,
                            episodes.lengths)
        self.normalizer.update(episodes.obs, np.concatenate([episodes.ag, episodes.goal[:, None]], axis=1))

    def sample(self, buffer: EpisodeReplayBuffer, batch_size: int | None = None) -> dict[str, torch.Tensor]:
        return buffer.sample(batch_size or self.cfg.batch_size).to_torch(self.cfg.device)

    # --- acting ---
    def policy(self, actor: torch.nn.Module | None = None, deterministic: bool = False,
               scripted_task: str | None = None) -> Policy:
        """(obs [N, obs_dim], goal [N, goal_dim]) -> actions [N, A] with ``actor`` (default: the agent's).

        Stochastic (training) policies replace each env's action by a uniform random one with
        probability ``cfg.random_eps`` (HER baselines' exploration; 0 = pure SAC). With
        ``scripted_task``, the first ``cfg.scripted_envs`` rows act with that task's scripted
        controller (``scripted_policy_for(task)``, handed in by who built the env) instead, the random actions on top: every
        algorithm's pre-adaptation collection (SAC+HER's, MTL's, GARGAML's R_i) gets the same share."""
        actor = self.sac.actor if actor is None else actor
        random_eps = 0.0 if deterministic else float(self.cfg.random_eps)
        k = int(self.cfg.scripted_envs)
        scripted = None
        if scripted_task and k:
            if self.scripted_policy_for is None:
                raise RuntimeError(f"scripted_envs={k} needs a scripted policy for {scripted_task}, and none was "
                                   "given (Trainer's scripted_policy_for, or the env's)")
            scripted = self.scripted_policy_for(scripted_task)

        @torch.no_grad()
        def act(obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
            x = self.normalizer.inputs(torch.as_tensor(obs, dtype=torch.float32),
                                       torch.as_tensor(goal, dtype=torch.float32))
            a = actor.act(x, deterministic).numpy().astype(np.float64)
            if scripted is not None:
                if a.shape[0] <= k:  # e.g. a task group of the simulators smaller than scripted_envs + 1
                    raise RuntimeError(f"scripted_envs={k} leaves no env instance for the policy in a batch of "
                                       f"{a.shape[0]}: lower scripted_envs or run more instances per task")
                a[:k] = scripted(obs[:k], goal[:k])
            if random_eps > 0.0:
                explore = self.rng.random(a.shape[0]) < random_eps
                a[explore] = self.rng.uniform(-1.0, 1.0, (int(explore.sum()), a.shape[1]))
            return a
        return act

    def sac_updates(self, buffer: EpisodeReplayBuffer, n: int) -> list[dict[str, torch.Tensor]]:
        """``n`` SAC gradient steps on HER batches from ``buffer``."""
        stats = [self.sac.update(self.sample(buffer)) for _ in range(n)]
        self.grad_updates += n
        return stats

    def train_epoch(self, collector: EpisodeCollector) -> dict[str, float]:
        raise NotImplementedError

    def train_offline_epoch(self, n_updates: int) -> dict[str, float]:
        """``n_updates`` gradient updates per task with stored episodes (no env), e.g. after
        ``fill_buffer_from_transitions``. SAC+HER / MTL: SAC updates on the (shared) buffer."""
        buffer = self.buffer_for(self.cfg.tasks[0])
        present = set(buffer.task_names[i] for i in np.unique(buffer.task[: buffer.size]))
        tasks = [t for t in dict.fromkeys(self.cfg.tasks) if t in present]
        if not tasks:
            raise RuntimeError(f"offline epoch: no stored episodes for the tasks {self.cfg.tasks}")
        stats = self.sac_updates(buffer, n_updates * len(tasks))
        return {"task": "+".join(tasks), **mean_stats(stats)}

    # --- persistence ---
    def state_dict(self, include_buffers: bool = True) -> dict:
        state = {"sac": self.sac.state_dict(), "normalizer": self.normalizer.state_dict(),
                 "grad_updates": self.grad_updates, "obs_dim": self.obs_dim}
        if include_buffers:
            state["buffers"] = {k: b.state_dict() for k, b in self.buffers.items()}
        return state

    def load_state_dict(self, state: dict) -> None:
        self.sac.load_state_dict(state["sac"])
        self.normalizer.load_state_dict(state["normalizer"])
        self.grad_updates = int(state["grad_updates"])
        for k, b in state.get("buffers", {}).items():
            self.buffer_for_key(k).load_state_dict(b)

    def buffer_for_key(self, key: str) -> EpisodeReplayBuffer:
        if key not in self.buffers:
            self.buffers[key] = self.make_buffer()
        return self.buffers[key]

    def load_initialisation(self, state: dict) -> None:
        """Fine-tuning start: networks, temperature and normaliser of another run (no optimiser state)."""
        self.sac.load_state_dict(state["sac"], weights_only=True)
        self.normalizer.load_state_dict(state["normalizer"])


def mean_stats(stats: list[dict[str, torch.Tensor]]) -> dict[str, float]:
    """Average a list of per-update metric dicts (one sync at the end)."""
    if not stats:
        return {}
    return {k: float(torch.stack([s[k] for s in stats]).mean()) for k in stats[0]}


def policy_rows(n_episodes: int, num_envs: int, scripted_envs: int) -> np.ndarray:
    """Mask [n_episodes] of the episodes of a collection that the policy acted in (collections
    run num_envs episodes at a time; the first scripted_envs of each batch are scripted)."""
    return np.arange(n_episodes) % num_envs >= scripted_envs


def policy_success(episodes: CollectedEpisodes, scripted_envs: int) -> np.ndarray:
    """The success [m] of the episodes the policy acted in (scripted ones left out)."""
    if not scripted_envs:
        return episodes.success
    if episodes.batch_envs < 1:
        raise ValueError("episodes without batch_envs: which of them were scripted is unknown")
    return episodes.success[policy_rows(len(episodes.success), episodes.batch_envs, scripted_envs)]


class SacHer(OffPolicyAlgorithm):
    """SAC + GCP + HER on one task and one buffer (paper appendix B)."""

    name = "sac_her"

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.buffers["main"] = self.make_buffer()

    def buffer_for(self, task: str) -> EpisodeReplayBuffer:
        return self.buffers["main"]

    def epoch_task(self) -> str:
        return self.cfg.task

    def train_epoch(self, collector: EpisodeCollector) -> dict[str, float]:
        task, stats, successes = self.epoch_task(), [], []
        buffer = self.buffer_for(task)
        for _ in range(self.cfg.cycles):
            episodes = collector.collect(task, self.cfg.train_goal_split, self.cfg.episodes_per_cycle,
                                       self.policy(scripted_task=task), phase="train")
            self.store(buffer, episodes)
            successes.append(policy_success(episodes, self.cfg.scripted_envs))  # the policy's: scripted left out
            stats += self.sac_updates(buffer, self.cfg.gradient_updates)
        return {"task": task, "train_success": float(np.concatenate(successes).mean()), **mean_stats(stats)}


class MTL(SacHer):
    """SAC + HER MTL (paper 4.3): one buffer shared by all train tasks, a task drawn uniformly per epoch."""

    name = "mtl"

    def epoch_task(self) -> str:
        return str(self.rng.choice(self.cfg.train_tasks))


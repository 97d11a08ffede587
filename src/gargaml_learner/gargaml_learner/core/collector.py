"""Episode collection on a :class:`~.env.VecGoalEnv` (batched, N >= 1): what an algorithm's
``train_epoch`` and the trainer's evaluation use to run episodes.

Determinism: the environment is re-seeded (``env.set_task(..., seed=s)``) at every collection
with ``s = SeedSequence([seed, k])`` (k counts collections; evaluation always uses the same
seed, hence the same goals each epoch). Tasks collected side by side (``collect_tasks`` on a
:class:`~.env.TaskGroupedEnv`) take the same seeds, one per task in request order, for their
groups: deterministic for a given grouping, though not the episodes of the sequential path (a
group of n_g < N instances runs more batches from fewer seeded streams).
"""
from __future__ import annotations

import math
from typing import Any, Callable, Iterable, Iterator, Sequence

import numpy as np

from .env import ObsDict, TaskGroupedEnv, VecGoalEnv
from .episodes import CollectedEpisodes, Policy, TaskRequest


def chain_callbacks(*fns: Callable | None) -> Callable | None:
    """One callback calling each given one in turn (None when there are none)."""
    fns = tuple(f for f in fns if f is not None)
    if len(fns) <= 1:
        return fns[0] if fns else None

    def call(*args: Any) -> None:
        for f in fns:
            f(*args)
    return call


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


def probe_obs_dims(env: VecGoalEnv, tasks: Iterable[str]) -> dict[str, int]:
    """task -> the observation size the env gives for it (each distinct task once, in order)."""
    dims = {}
    for task in dict.fromkeys(tasks):
        env.set_task(task)
        dims[task] = int(env.observation_size)
    return dims


class EpisodeArrays:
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


class Collector:
    """Runs episodes on ``env`` and counts them (the :class:`~.episodes.EpisodeCollector` the
    algorithms are handed).

    Args:
        env: the environment; ``env.num_envs`` (N) episodes run side by side.
        obs_dim: the learner's observation size (smaller observations are zero-padded to it).
        episode_steps: T, the steps of every episode (<= ``env.max_episode_steps``).
        seed: the run's seed, from which each collection's env seed is derived.
        parallel_tasks: let :meth:`collect_tasks` collect several tasks side by side on a
            :class:`~.env.TaskGroupedEnv` (False: one after the other, e.g. to compare timings).
        on_transition: called after every batched env step with a dict of numpy arrays
            (obs, action, reward, next_obs, achieved_goal, next_achieved_goal, desired_goal,
            success: [N, ...]) and task, phase ('train'|'meta'|'eval'), goal_split, t, env_steps;
            from :meth:`collect_tasks` on groups, one call per group and step ([n_g, ...]) with
            ``episode_offset``: the episodes of the groups before it in the same round.
        on_episode_end: called with the :class:`CollectedEpisodes` of each batch of N finished episodes.

    ``env_steps`` and ``episodes`` count training ('train' and 'meta') steps and episodes,
    ``collections`` the seeded training collections; evaluation counts in none of them.
    """

    def __init__(self, env: VecGoalEnv, *, obs_dim: int, episode_steps: int, seed: int, parallel_tasks: bool = True,
                 on_transition: Callable[[dict], None] | None = None,
                 on_episode_end: Callable[[CollectedEpisodes], None] | None = None) -> None:
        self.env, self.obs_dim, self.episode_steps, self.seed = env, obs_dim, episode_steps, seed
        self.parallel_tasks = parallel_tasks
        self.on_transition, self.on_episode_end = on_transition, on_episode_end
        self.env_steps = 0
        self.episodes = 0
        self.collections = 0

    def env_seed(self, phase: str) -> int:
        """The seed of the next collection of ``phase`` (evaluation: always the same one)."""
        key = [self.seed, 0x5EED] if phase == "eval" else [self.seed, self.collections]
        return int(np.random.SeedSequence(key).generate_state(1)[0] % (2 ** 31 - 2 ** 16))

    def collect(self, task: str, goal_split: str, n_episodes: int, policy: Policy, phase: str = "train",
                seed: int | None = None) -> CollectedEpisodes:
        """Run ceil(n_episodes / N) * N episodes of ``task`` with ``policy`` (N = env.num_envs);
        ``seed`` (default: the run's, per phase) seeds the env's goals and resets."""
        env, T, N = self.env, self.episode_steps, int(self.env.num_envs)
        env.set_task(task, goal_split=goal_split, seed=self.env_seed(phase) if seed is None else seed)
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

    def success_rate(self, task: str, goal_split: str, n_episodes: int, policy: Policy,
                     seed: int | None = None) -> float:
        """The share of ``n_episodes`` (rounded up to a multiple of N) evaluation episodes that
        succeed; NaN for none asked. Counted in no training counter."""
        if n_episodes <= 0:
            return float("nan")
        return float(self.collect(task, goal_split, n_episodes, policy, phase="eval", seed=seed).success.mean())

    def collects_in_parallel(self, n_tasks: int) -> bool:
        """Whether ``collect_tasks`` runs ``n_tasks`` tasks side by side: the env is a
        :class:`~.env.TaskGroupedEnv` with at least that many groups (and ``parallel_tasks`` allows it)."""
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
            seeds.append(self.env_seed(phase))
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
        env, T = self.env, self.episode_steps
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

    def _new_batch(self, first: ObsDict) -> EpisodeArrays:
        return EpisodeArrays(first, T=self.episode_steps, obs_dim=self.obs_dim,
                             goal_size=int(self.env.goal_size), action_size=int(self.env.action_size))

    def _stepped(self, batch: EpisodeArrays, t: int, context: dict) -> None:
        """Count a batched step of ``batch`` at time t and show it to ``on_transition``."""
        if context["phase"] != "eval":
            self.env_steps += batch.n
        if self.on_transition is not None:
            self.on_transition({**context, "t": t, "env_steps": self.env_steps, **batch.transition(t)})

    def _finished(self, batch: EpisodeArrays, context: dict) -> CollectedEpisodes:
        """The finished episodes of ``batch``, counted and shown to ``on_episode_end``."""
        episodes = batch.episodes(context["task"], context["phase"], context["goal_split"])
        if context["phase"] != "eval":
            self.episodes += batch.n
        if self.on_episode_end is not None:
            self.on_episode_end(episodes)
        return episodes

"""What the trainer collects and what an algorithm asks of it.

:class:`CollectedEpisodes` is a batch of whole episodes from ``Collector.collect``;
:class:`EpisodeCollector` is the one service the algorithms are handed (the trainer's
:class:`~.collector.Collector`; typed structurally, so ``algorithms`` and ``gargaml`` need not
import ``collector``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterator, NamedTuple, Protocol, Sequence

import numpy as np

from .env import VecGoalEnv

Policy = Callable[[np.ndarray, np.ndarray], np.ndarray]  # (obs [N, obs_dim], goal [N, G]) -> actions [N, A]


@dataclass
class CollectedEpisodes:
    """n collected episodes of length T (obs padded to the learner's obs_dim).

    obs [n, T+1, obs_dim], ag [n, T+1, goal_dim], goal [n, goal_dim], actions [n, T, A],
    rewards [n, T], success [n] bool (at the last step), lengths [n]. ``batch_envs``: the env
    instances that ran side by side, so episode i ran on instance i % batch_envs (a policy's
    first ``scripted_envs`` rows are scripted: ``algorithms.policy_rows``); 0: unknown.
    """

    task: str
    phase: str
    goal_split: str
    obs: np.ndarray
    ag: np.ndarray
    goal: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    success: np.ndarray
    lengths: np.ndarray
    batch_envs: int = 0

    @staticmethod
    def concatenate(parts: list["CollectedEpisodes"]) -> "CollectedEpisodes":
        p0 = parts[0]
        cat = {k: np.concatenate([getattr(p, k) for p in parts])
               for k in ("obs", "ag", "goal", "actions", "rewards", "success", "lengths")}
        return CollectedEpisodes(p0.task, p0.phase, p0.goal_split, **cat, batch_envs=p0.batch_envs)


class TaskRequest(NamedTuple):
    """Episodes of one task that ``EpisodeCollector.collect_tasks`` is to collect with ``policy``."""

    task: str
    n_episodes: int
    policy: Policy


class EpisodeCollector(Protocol):
    """The collector as an algorithm sees it: an environment and a way to run episodes on it."""

    env: VecGoalEnv

    def collect(self, task: str, goal_split: str, n_episodes: int, policy: Policy,
                phase: str = "train") -> CollectedEpisodes:
        """At least ``n_episodes`` (a multiple of ``env.num_envs``) episodes of ``task`` with ``policy``;
        phase 'train' | 'meta' (GARGAML's post-adaptation rollouts) | 'eval'."""
        ...

    def collect_tasks(self, requests: Sequence[TaskRequest], *, goal_split: str,
                      phase: str = "train") -> Iterator[CollectedEpisodes]:
        """The episodes of each request, in order; the tasks side by side on a
        :class:`~.env.TaskGroupedEnv` with enough groups, else one ``collect`` after the other."""
        ...

"""Episode replay buffer with Hindsight Experience Replay ("future" strategy).

Whole episodes are stored in preallocated numpy arrays (``E = capacity // T``
episode slots, oldest overwritten first once full):

    obs      [E, T+1, obs_dim]   observations o_0 .. o_T
    ag       [E, T+1, goal_dim]  achieved goals ag_0 .. ag_T
    goal     [E, goal_dim]       desired goal of the episode
    actions  [E, T, action_dim]  a_0 .. a_{T-1}
    length   [E]                 steps actually stored (<= T; bag episodes may be shorter)
    task     [E]                 index into ``task_names``

A transition (e, t) is (o_t, a_t, o_{t+1}, goal); with probability
``1 - 1/(1+k)`` its goal is replaced by ``ag[e, t']`` with ``t'`` uniform in
``[t+1, length_e]`` (an achieved goal later in the same episode) and the reward
is recomputed as ``reward_fn(ag[e, t+1], goal)``. No terminal flags: Fetch
episodes end only by the time limit, so TD targets always bootstrap.

n-step returns (``n_step`` > 1): the sampled transition carries the discounted
reward sum ``sum_{k<n'} gamma^k reward_fn(ag[e, t+k+1], goal)`` over
``n' = min(n_step, length_e - t)`` steps, ``next_obs = o_{t+n'}`` and
``discount = gamma^n'`` for the bootstrap. With HER goals this is the usual
(slightly off-policy-biased) n-step HER; it propagates the sparse reward n
times faster per update, which is what matters on Push/PickAndPlace/Slide.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import torch

RewardFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass
class TransitionBatch:
    """A sampled minibatch (numpy, float32). Shapes with B = batch size.

    obs [B, obs_dim], action [B, A], reward [B] (n-step discounted sum), next_obs [B, obs_dim]
    (o_{t+n'}), goal [B, goal_dim] (possibly relabelled), discount [B] (gamma^n', the
    bootstrap factor of the TD target), plus bookkeeping:
    episode [B], t [B], goal_t [B] (index of the achieved goal used, -1 if not
    relabelled), relabelled [B] bool.
    """

    obs: np.ndarray
    action: np.ndarray
    reward: np.ndarray
    next_obs: np.ndarray
    goal: np.ndarray
    episode: np.ndarray
    t: np.ndarray
    goal_t: np.ndarray
    relabelled: np.ndarray
    discount: np.ndarray

    def to_torch(self, device: str | torch.device = "cpu") -> dict[str, torch.Tensor]:
        """{'obs','action','reward','next_obs','goal','discount'} as float32 tensors."""
        return {k: torch.from_numpy(getattr(self, k)).to(device)
                for k in ("obs", "action", "reward", "next_obs", "goal", "discount")}


class EpisodeReplayBuffer:
    """Stores whole episodes; samples HER-relabelled transitions from valid slots only.

    Every argument is keyword-only: five adjacent integers (capacity, episode length and the
    three sizes) would swap silently in a positional call.

    Args:
        capacity: transitions; ``capacity // max_episode_steps`` episode slots.
        max_episode_steps: T, the longest episode stored.
        obs_dim, goal_dim, action_dim: sizes of o_t, the goals and a_t.
        reward_fn: goal reward ``(ag [..., goal_dim], goal [..., goal_dim]) -> r [...]`` for relabelled goals.
        k_her: relabelled : original goals ratio ('future' strategy); ``her=False`` never relabels.
        rng: the sampling generator (the algorithm's, so runs are reproducible).
        gamma, n_step: discount and length of the n-step returns.
    """

    def __init__(self, *, capacity: int, max_episode_steps: int, obs_dim: int, goal_dim: int,
                 action_dim: int, reward_fn: RewardFn, k_her: int = 4, her: bool = True,
                 rng: np.random.Generator | None = None, gamma: float = 0.98, n_step: int = 1) -> None:
        if int(n_step) < 1:
            raise ValueError(f"n_step must be >= 1, got {n_step}")
        self.T = int(max_episode_steps)
        self.gamma, self.n_step = float(gamma), int(n_step)
        self.n_slots = max(1, int(capacity) // self.T)
        self.obs_dim, self.goal_dim, self.action_dim = obs_dim, goal_dim, action_dim
        self.reward_fn = reward_fn
        self.k_her = k_her
        self.her = her
        self.rng = rng if rng is not None else np.random.default_rng()
        E, T = self.n_slots, self.T
        self.obs = np.zeros((E, T + 1, obs_dim), np.float32)
        self.ag = np.zeros((E, T + 1, goal_dim), np.float32)
        self.goal = np.zeros((E, goal_dim), np.float32)
        self.actions = np.zeros((E, T, action_dim), np.float32)
        self.length = np.zeros(E, np.int64)
        self.task = np.zeros(E, np.int64)
        self.task_names: list[str] = []
        self.ptr = 0           # next slot to write
        self.size = 0          # number of valid slots
        self.n_transitions_added = 0

    @property
    def relabel_prob(self) -> float:
        """Probability that a sampled transition gets a hindsight goal: 1 - 1/(1+k)."""
        return (1.0 - 1.0 / (1.0 + self.k_her)) if self.her else 0.0

    @property
    def n_transitions(self) -> int:
        """Transitions currently stored."""
        return int(self.length[: self.size].sum())

    def __len__(self) -> int:
        return self.size

    def task_index(self, name: str) -> int:
        if name not in self.task_names:
            self.task_names.append(name)
        return self.task_names.index(name)

    def add_episodes(self, obs: np.ndarray, ag: np.ndarray, goal: np.ndarray, actions: np.ndarray,
                     task: str | Sequence[str] = "", lengths: np.ndarray | None = None) -> np.ndarray:
        """Store N episodes: obs [N, L+1, obs_dim], ag [N, L+1, goal_dim], goal [N, goal_dim],
        actions [N, L, A] with L <= T (shorter arrays are padded). Returns the slots used [N].

        ``lengths`` [N] marks episodes shorter than L (steps after length are ignored).
        """
        obs, ag, actions = np.asarray(obs), np.asarray(ag), np.asarray(actions)
        n, L = actions.shape[0], actions.shape[1]
        if L > self.T:
            raise ValueError(f"episode length {L} exceeds buffer max_episode_steps {self.T}")
        if obs.shape != (n, L + 1, self.obs_dim) or ag.shape != (n, L + 1, self.goal_dim) \
                or np.shape(goal) != (n, self.goal_dim) or actions.shape[2] != self.action_dim:
            raise ValueError(f"episode arrays have wrong shapes: obs {obs.shape}, ag {ag.shape}, "
                             f"goal {np.shape(goal)}, actions {actions.shape} (expected obs_dim "
                             f"{self.obs_dim}, goal_dim {self.goal_dim}, action_dim {self.action_dim})")
        lengths = np.full(n, L, np.int64) if lengths is None else np.asarray(lengths, np.int64)
        if np.any(lengths < 1) or np.any(lengths > L):
            raise ValueError(f"episode lengths must be in [1, {L}], got {lengths}")
        tasks = [task] * n if isinstance(task, str) else list(task)
        slots = (self.ptr + np.arange(n)) % self.n_slots
        self.obs[slots, : L + 1] = obs
        self.ag[slots, : L + 1] = ag
        self.goal[slots] = goal
        self.actions[slots, :L] = actions
        if L < self.T:  # clear stale tail of reused slots
            self.obs[slots, L + 1:] = 0.0
            self.ag[slots, L + 1:] = 0.0
            self.actions[slots, L:] = 0.0
        self.length[slots] = lengths
        self.task[slots] = [self.task_index(t) for t in tasks]
        self.ptr = int((self.ptr + n) % self.n_slots)
        self.size = int(min(self.size + n, self.n_slots))
        self.n_transitions_added += int(lengths.sum())
        return slots

    def her_relabel(self, episode: np.ndarray, t: np.ndarray, rng: np.random.Generator | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """'future' relabelling of transitions (episode [B], t [B]).

        Returns (goal [B, goal_dim], goal_t [B] (-1 where kept), relabelled [B] bool).
        """
        rng = self.rng if rng is None else rng
        B = episode.shape[0]
        goal = self.goal[episode].copy()
        relabelled = rng.random(B) < self.relabel_prob
        length = self.length[episode]
        # future index uniform in [t+1, length]
        future_t = t + 1 + (rng.random(B) * (length - t)).astype(np.int64)
        future_t = np.minimum(future_t, length)
        goal[relabelled] = self.ag[episode[relabelled], future_t[relabelled]]
        goal_t = np.where(relabelled, future_t, -1)
        return goal, goal_t, relabelled

    def sample(self, batch_size: int, rng: np.random.Generator | None = None) -> TransitionBatch:
        """Uniform over stored transitions of valid episodes, HER-relabelled."""
        if self.size == 0:
            raise RuntimeError("cannot sample from an empty replay buffer")
        rng = self.rng if rng is None else rng
        # episodes weighted by length so transitions are uniform (all equal for env episodes)
        lengths = self.length[: self.size]
        if lengths.min() == lengths.max():
            episode = rng.integers(0, self.size, batch_size)
        else:
            episode = rng.choice(self.size, batch_size, p=lengths / lengths.sum())
        t = (rng.random(batch_size) * self.length[episode]).astype(np.int64)
        goal, goal_t, relabelled = self.her_relabel(episode, t, rng)
        reward, steps = self.n_step_return(episode, t, goal)
        return TransitionBatch(obs=self.obs[episode, t], action=self.actions[episode, t], reward=reward,
                               next_obs=self.obs[episode, t + steps], goal=goal.astype(np.float32),
                               episode=episode, t=t, goal_t=goal_t, relabelled=relabelled,
                               discount=(self.gamma ** steps).astype(np.float32))

    def n_step_return(self, episode: np.ndarray, t: np.ndarray, goal: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
        """(sum_{k<n'} gamma^k r_{t+k} [B] float32, n' [B]) with n' = min(n_step, length - t) and
        r_{t+k} = reward_fn(ag[e, t+k+1], goal)."""
        steps = np.minimum(self.n_step, self.length[episode] - t)
        if self.n_step == 1:
            return np.asarray(self.reward_fn(self.ag[episode, t + 1], goal), np.float32), steps
        k = np.arange(self.n_step)
        idx = np.minimum(t[:, None] + 1 + k[None], self.length[episode][:, None])  # [B, n]
        r = np.asarray(self.reward_fn(self.ag[episode[:, None], idx], goal[:, None]), np.float64)
        weights = np.where(k[None] < steps[:, None], self.gamma ** k[None], 0.0)
        return (r * weights).sum(1).astype(np.float32), steps

    # --- persistence (tensors + plain data, loadable with torch.load(weights_only=True)) ---
    def state_dict(self) -> dict:
        n = self.size
        return {"obs": torch.from_numpy(self.obs[:n].copy()), "ag": torch.from_numpy(self.ag[:n].copy()),
                "goal": torch.from_numpy(self.goal[:n].copy()), "actions": torch.from_numpy(self.actions[:n].copy()),
                "length": torch.from_numpy(self.length[:n].copy()), "task": torch.from_numpy(self.task[:n].copy()),
                "task_names": list(self.task_names), "ptr": self.ptr, "size": self.size,
                "n_slots": self.n_slots, "T": self.T, "n_transitions_added": self.n_transitions_added}

    def load_state_dict(self, state: dict) -> None:
        if int(state["n_slots"]) != self.n_slots or int(state["T"]) != self.T:
            raise ValueError(f"buffer geometry mismatch: checkpoint {state['n_slots']}x{state['T']}, "
                             f"buffer {self.n_slots}x{self.T}")
        n = int(state["size"])
        self.obs[:n] = state["obs"].numpy()
        self.ag[:n] = state["ag"].numpy()
        self.goal[:n] = state["goal"].numpy()
        self.actions[:n] = state["actions"].numpy()
        self.length[:n] = state["length"].numpy()
        self.task[:n] = state["task"].numpy()
        self.task_names = list(state["task_names"])
        self.ptr, self.size = int(state["ptr"]), n
        self.n_transitions_added = int(state["n_transitions_added"])

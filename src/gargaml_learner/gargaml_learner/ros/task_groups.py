"""Simulator nodes split into task groups: RosSimClient's side of core.env's TaskGroupedEnv.

`set_group_tasks` splits the nodes into runs (``core.env.split_evenly``: 4 nodes over 2 tasks
-> 2 each) and switches each run to its own task; until the next `set_task` the runs are reset
and stepped by group index, every group of a round sent before any reply is awaited, so the
groups' tasks step side by side. A group's instances are its nodes' in namespace order.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from fetch_sim_node.sim.actions import validate_action

from .lockstep import LockstepChannel, NodeLink, SimulatorError


def disagreement(links: list[NodeLink]) -> str | None:
    """Why `links` cannot be stepped as one env (different task, reward or obs size), or None."""
    first = links[0].meta
    for link in links[1:]:
        m = link.meta
        if (m.task, m.observation_size, m.reward_type) != (first.task, first.observation_size, first.reward_type):
            return (f"simulator nodes disagree: {links[0].ns} runs {first.task}/{first.reward_type} "
                    f"(obs {first.observation_size}), {link.ns} runs {m.task}/{m.reward_type} "
                    f"(obs {m.observation_size}); call set_task() to align them")
    return None


class TaskGroups:
    """The task groups of a channel's nodes (none until `form`; `dissolve` ends them)."""

    def __init__(self, channel: LockstepChannel):
        self._channel = channel
        self._groups: list[list[NodeLink]] | None = None

    def dissolve(self) -> None:
        """No groups any more: the nodes are one env again (set_task)."""
        self._groups = None

    def form(self, tasks, refresh_layout: Callable[[], None]) -> list[int]:
        """Group j's nodes <- tasks[j] = (task, goal_split, seed), all in one SET_TASK round, group
        j's instance i seeded seed + i; refresh_layout() then re-reads the nodes' sizes. A group
        whose nodes still disagree (task, reward, obs size) raises SimulatorError. Returns the
        groups' sizes."""
        from ..core.env import split_evenly  # lazily: the core imports torch, which only a learner has
        links = self._channel.links
        groups = [[links[k] for k in run] for run in split_evenly(len(links), len(tasks))]
        requests = []
        for group, (task, goal_split, seed) in zip(groups, tasks):
            first = group[0].offset
            requests += [(link, task, goal_split, None if seed is None else int(seed) + link.offset - first)
                         for link in group]
        self._groups = None
        self._channel.set_tasks(requests)   # every link: the replies say each node's task and sizes now
        refresh_layout()
        for group in groups:
            reason = disagreement(group)
            if reason:
                raise SimulatorError(reason)
        self._groups = groups
        return [sum(link.num_envs for link in group) for group in groups]

    def links(self, j: int) -> list[NodeLink]:
        """Group j's nodes."""
        if self._groups is None:
            raise SimulatorError("no task groups: call set_group_tasks() first (set_task() dissolves them)")
        return self._groups[j]

    def reset(self, groups) -> dict[int, list]:
        """New episodes on the nodes of `groups` in one round (seeds continue form's): group -> replies."""
        op = self._channel.command_type.RESET
        return self._send({j: (lambda link: link.command(op)) for j in groups})

    def step(self, actions) -> dict[int, list]:
        """One step of each given group (group -> actions [n_g, 4]), validated before anything is
        sent, in one round: group -> replies."""
        op = self._channel.command_type.STEP
        commands = {}
        for j, a in actions.items():
            group = self.links(j)
            a = np.asarray(a, dtype=np.float64)
            validate_action(a, batch=sum(link.num_envs for link in group))
            first = group[0].offset

            def make(link, a=a, first=first):
                return link.command(op, -1, a[link.offset - first:link.offset - first + link.num_envs])
            commands[j] = make
        return self._send(commands)

    def _send(self, commands: dict) -> dict[int, list]:
        """commands: group -> make_msg(link) for its links; one round for all of them; group -> replies."""
        links = [(j, link) for j, make in commands.items() for link in self.links(j)]
        makers = {id(link): commands[j] for j, link in links}
        replies = self._channel.send([link for _, link in links], lambda link: makers[id(link)](link))
        out: dict = {j: [] for j in commands}
        for (j, _), reply in zip(links, replies):
            out[j].append(reply)
        return out

"""Learner-side client of one or more simulator nodes, with the FetchVecEnv API.

    from gargaml_learner.ros.sim_client import RosSimClient
    from gargaml_learner.ros.sim_processes import start_sim_process, stop_process_groups
    procs = [start_sim_process("/sim0", task="FetchPush", num_envs=4, seed=0),
             start_sim_process("/sim1", task="FetchPush", num_envs=4, seed=4)]
    with RosSimClient(["/sim0", "/sim1"]) as env:        # env.num_envs == 8
        obs = env.reset()
        obs, rewards, successes = env.step(actions)      # actions [8, 4]
    stop_process_groups(procs)                           # SIGINT, SIGKILL after 5 s

`RosSimClient` is the VecGoalEnv (and core.env's TaskGroupedEnv) over the nodes: the global
instance layout, the observation arrays, one task or task groups. The lockstep protocol under it
(links, waiting, stalls, the session, typed refusals) is `lockstep.py`'s; the task groups are
`task_groups.py`'s; starting and stopping simulator processes is `sim_processes.py`'s. All
nodes are sent their command before any reply is awaited, so several nodes step in parallel, on
one task (`step`) or each group of nodes on its own (`set_group_tasks`, `step_groups`).
"""
from __future__ import annotations

import time
from typing import Iterable

import numpy as np

import fetch_sim_node.interface as iface
# the MuJoCo-free parts of the simulator package only: the learner never loads the physics
from fetch_sim_node.sim.actions import validate_action
from fetch_sim_node.sim.errors import GoalOutOfWorkspaceError
from fetch_sim_node.sim.reward import goal_reward

from .lockstep import (  # noqa: F401 - the client's errors and session constants, imported from here by users
    OWNER_GRACE_S,
    PROCESS_SESSION,
    ForeignTrafficError,
    LockstepChannel,
    NodeLink,
    SimulatorBusy,
    SimulatorError,
    SimulatorTimeout,
)
from .task_groups import TaskGroups, disagreement

__all__ = ["RosSimClient", "SimulatorTimeout", "SimulatorError", "SimulatorBusy", "ForeignTrafficError",
           "PROCESS_SESSION", "OWNER_GRACE_S"]


class RosSimClient:
    """FetchVecEnv-compatible lockstep client of simulator nodes.

    namespaces: one namespace or a list; the client's N envs are the union of
        the nodes' instances, in namespace order (node k's instance i is global
        index offset_k + i).
    timeout: seconds to wait for any reply before `SimulatorTimeout`.
    connect_timeout: seconds to wait for the nodes at construction.
    executor: "events" (rclpy.experimental.EventsExecutor) or "single".
    spin: "inline" (the calling thread spins the executor while it waits) or
        "thread" (a background thread spins; the caller waits on an Event).
    interrupt: optional callable run while waiting for any reply (connecting
        included); it may raise (e.g. KeyboardInterrupt on a stop request).
    session: the lockstep session id (default: this process's, PROCESS_SESSION). The client
        claims every node with its first QUERY; a node another session owns refuses it
        (SimulatorBusy), and traffic of another client on an owned node, or a task the
        client did not set, raises ForeignTrafficError (docs/ROS_INTERFACE.md).

    The nodes may run different tasks (obs sizes too): after `set_group_tasks`
    (the core's TaskGroupedEnv: a group of nodes per task, stepped side by side
    with `step_groups`), or when connecting to nodes left so. `reset`/`step` of
    all nodes as one env then raise SimulatorError until `set_task` aligns them.
    """

    goal_size = iface.GOAL_SIZE
    action_size = iface.ACTION_SIZE

    def __init__(self, namespaces: str | Iterable[str] = iface.SIM_NAMESPACE, *, timeout: float = 10.0,
                 connect_timeout: float = 30.0, executor: str = "events", spin: str = "inline",
                 node_name: str | None = None, interrupt=None, session: str | None = None):
        self._channel = LockstepChannel(namespaces, timeout=timeout, connect_timeout=connect_timeout,
                                        executor=executor, spin=spin, node_name=node_name,
                                        interrupt=interrupt, session=session)
        self._ops = self._channel.command_type   # STEP / RESET / QUERY
        self._mixed: str | None = None              # why the nodes cannot be stepped as one env
        self._groups = TaskGroups(self._channel)
        try:
            self._refresh_layout()
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------ the channel's settings
    @property
    def links(self) -> list[NodeLink]:
        """One link per simulator node, in namespace order."""
        return self._channel.links

    @property
    def session(self) -> str:
        """The lockstep session id that owns the nodes."""
        return self._channel.session

    @property
    def timeout(self) -> float:
        """Seconds to wait for any reply before `SimulatorTimeout`."""
        return self._channel.timeout

    @property
    def interrupt(self):
        """Called while waiting for replies (e.g. a stop request check that raises KeyboardInterrupt)."""
        return self._channel.interrupt

    @interrupt.setter
    def interrupt(self, check) -> None:
        self._channel.interrupt = check

    @property
    def on_message(self):
        """Optional tap `(topic, msg) -> None` seeing every command sent and every reply
        received (the learner records them in its bag). The command objects are reused
        from step to step: serialise (or copy) them inside the tap, do not keep them."""
        return self._channel.on_message

    @on_message.setter
    def on_message(self, tap) -> None:
        self._channel.on_message = tap

    # ------------------------------------------------------------ layout
    def _refresh_layout(self) -> None:
        offset = 0
        for link in self.links:
            link.offset = offset
            link.num_envs = int(link.meta.num_envs)
            offset += link.num_envs
        self._num_envs = offset
        # Nodes on different tasks are fine while they are stepped by group (set_group_tasks),
        # and at connection (a run re-attached after grouped collection: set_task aligns them);
        # stepping them all as one env is refused until set_task has aligned them.
        self._mixed = disagreement(self.links)

    def _require_one_task(self) -> None:
        if self._mixed:
            raise SimulatorError(self._mixed)

    # ------------------------------------------------------------ FetchVecEnv API
    @property
    def num_envs(self) -> int:
        return self._num_envs

    @property
    def namespaces(self) -> list[str]:
        return [link.ns for link in self.links]

    @property
    def task(self) -> str:
        return self.links[0].meta.task

    @property
    def goal_split(self) -> str:
        return self.links[0].meta.goal_split

    @property
    def reward_type(self) -> str:
        return self.links[0].meta.reward_type

    @property
    def observation_size(self) -> int:
        return int(self.links[0].meta.observation_size)

    @property
    def max_episode_steps(self) -> int:
        return int(self.links[0].meta.max_episode_steps)

    @property
    def episode_step(self) -> np.ndarray:
        return np.concatenate([np.frombuffer(l.meta.step, dtype=np.uint32) for l in self.links]).astype(np.int64)

    def compute_reward(self, achieved_goal, desired_goal, info=None):
        """The simulators' goal reward, computed here (gymnasium GoalEnv's signature; info unused)."""
        return goal_reward(achieved_goal, desired_goal, self.reward_type)

    @staticmethod
    def scripted_policy_for(task: str):
        """The scripted controller of ``task`` over a batch (numpy only, no MuJoCo)."""
        from fetch_sim_node.sim.scripted import batch_policy_for
        return batch_policy_for(task)

    def reset(self, seed: int | None = None) -> dict:
        """Reset every instance (global instance i seeded seed + i); obs dict of [N, ...]."""
        self._require_one_task()
        op = self._ops.RESET

        def make(link):
            return link.command(op, -1 if seed is None else int(seed) + link.offset)
        obs, _, _ = _gather(self._channel.send(self.links, make))
        return obs

    def step(self, actions):
        """Step every instance once: actions [N, 4] -> (obs dict [N, ...], rewards [N], successes [N])."""
        self._require_one_task()
        validate_action(actions, batch=self._num_envs)     # the simulator's own check, before sending
        # sent unclipped: the node clips, and counts it in status.commands_clipped
        a = np.asarray(actions, dtype=np.float64)
        op = self._ops.STEP
        if len(self.links) == 1:
            link = self.links[0]
            return _gather(self._channel.send(self.links, lambda _l: link.command(op, -1, a)))

        def make(link):
            return link.command(op, -1, a[link.offset:link.offset + link.num_envs])
        return _gather(self._channel.send(self.links, make))

    def query(self) -> dict:
        """The current observations without stepping (obs dict plus step/episode/is_first)."""
        op = self._ops.QUERY
        replies = self._channel.send(self.links, lambda link: link.command(op))
        from gargaml_common.ros_convert import observation_array_to_numpy
        parts = [observation_array_to_numpy(r, goal_size=iface.GOAL_SIZE) for r in replies]
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}

    def set_task(self, task: str, goal_split: str | None = None, seed: int | None = None) -> dict:
        """Switch every node to `task` (all instances reset); returns the obs dict.
        Unknown task / split: UnknownTaskError / UnknownGoalSplitError listing the valid values.
        Nodes that all run `task` on that split already are only reseeded and reset (op RESET
        with the same seeds: the same episodes, nothing rebuilt, no task switch on the nodes)."""
        self._groups.dissolve()
        if self._mixed is None and all(link.task_split == (task, goal_split or link.task_split[1])
                                       for link in self.links):
            return self.reset(seed)
        replies = self._channel.set_tasks([(link, task, goal_split, None if seed is None else int(seed) + link.offset)
                                           for link in self.links])
        self._refresh_layout()
        self._require_one_task()  # after set_task every node must run the task
        return _gather(replies)[0]

    def query_obs(self) -> dict:
        q = self.query()
        self._refresh_layout()
        self._require_one_task()  # after set_task every node must run the task
        return {k: q[k] for k in ("observation", "achieved_goal", "desired_goal")}

    # ------------------------------------------------------------ TaskGroupedEnv (core/env.py)
    @property
    def num_groups(self) -> int:
        """The most task groups: one per node (a node runs one task at a time)."""
        return len(self.links)

    def set_group_tasks(self, tasks) -> list[int]:
        """Split the nodes into len(tasks) runs (``core.env.split_evenly``: 4 nodes over 2 tasks
        -> 2 each) and switch group j's nodes to tasks[j] = (task, goal_split, seed) through
        their set_task services (all at once), group j's instance i seeded seed + i. Until the
        next set_task the nodes are stepped by group only. Returns the groups' sizes."""
        return self._groups.form(tasks, self._refresh_layout)

    def reset_groups(self, groups) -> dict[int, dict]:
        """New episodes on the nodes of `groups`, in one round (seeds continue the set_group_tasks ones)."""
        return {j: _gather(r)[0] for j, r in self._groups.reset(groups).items()}

    def step_groups(self, actions) -> dict[int, tuple]:
        """One step of each given group (group -> actions [n_g, 4]): every node's command is
        published before any reply is awaited, so the groups' tasks step side by side."""
        return {j: _gather(r) for j, r in self._groups.step(actions).items()}

    def set_goal(self, xyz) -> dict:
        """Set the goal of every instance by publishing on `<ns>/goal`; returns the obs dict
        once every node shows it (FetchVecEnv.set_goal's contract). A goal a node refuses (the
        node logs why) raises GoalOutOfWorkspaceError after `timeout`."""
        g = np.asarray(xyz, dtype=np.float64).reshape(-1)
        if g.shape != (iface.GOAL_SIZE,) or not np.all(np.isfinite(g)):
            raise GoalOutOfWorkspaceError(f"goal must be {iface.GOAL_SIZE} finite values, got {g.tolist()}")
        self._channel.publish_goal(tuple(float(v) for v in g))
        # the goal topic is not ordered with the command topic: query until every node shows it
        deadline = time.monotonic() + self.timeout
        while True:
            obs = self.query_obs()
            if np.array_equal(obs["desired_goal"], np.broadcast_to(g, obs["desired_goal"].shape)):
                return obs
            if time.monotonic() > deadline:
                raise GoalOutOfWorkspaceError(f"goal {g.tolist()} not applied by every simulator within "
                                              f"{self.timeout:g} s (refused: see the node's log)")

    # ------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Close the channel: the node destroyed, its private context shut down (idempotent)."""
        if getattr(self, "_channel", None) is not None:
            self._channel.close()

    def __enter__(self) -> "RosSimClient":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001
            pass


def _gather(replies) -> tuple[dict, np.ndarray, np.ndarray]:
    """Replies in global instance order -> (obs dict [N, ...], rewards [N], successes [N])."""
    from gargaml_common.ros_convert import observation_array_to_numpy
    parts = [observation_array_to_numpy(r, goal_size=iface.GOAL_SIZE) for r in replies]
    if len(parts) == 1:
        p = parts[0]
        obs = {k: p[k].copy() for k in ("observation", "achieved_goal", "desired_goal")}
        return obs, p["reward"].copy(), p["success"]
    obs = {k: np.concatenate([p[k] for p in parts]) for k in ("observation", "achieved_goal", "desired_goal")}
    return obs, np.concatenate([p["reward"] for p in parts]), np.concatenate([p["success"] for p in parts])

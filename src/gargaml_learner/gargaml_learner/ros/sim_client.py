"""Learner-side client of one or more simulator nodes, with the FetchVecEnv API.

    from gargaml_learner.ros.sim_client import RosSimClient
    from gargaml_learner.ros.sim_processes import start_sim_process, stop_process_groups
    procs = [start_sim_process("/sim0", task="FetchPush", num_envs=4, seed=0),
             start_sim_process("/sim1", task="FetchPush", num_envs=4, seed=4)]
    with RosSimClient(["/sim0", "/sim1"]) as env:        # env.num_envs == 8
        obs = env.reset()
        obs, rewards, successes = env.step(actions)      # actions [8, 4]
    stop_process_groups(procs)                           # SIGINT, SIGKILL after 5 s

Lockstep protocol (docs/ROS_INTERFACE.md): one `GripperCommandArray` per node
on `<ns>/command_batch` (seq, op STEP/RESET/QUERY, all of the node's actions),
answered by exactly one `ObservationArray` on `<ns>/observation_batch` echoing
the seq. All nodes are sent their command before any reply is awaited, so
several nodes step in parallel, on one task (`step`) or each group of nodes on its
own (`set_group_tasks`, `step_groups`). The waiting spins a private executor on a
private rclpy context (no `spin_until_future_complete`), so the client never
touches the process's default context or signal handlers. Starting and stopping
simulator processes is `sim_processes.py`'s.
"""
from __future__ import annotations

import array
import math
import os
import secrets
import threading
import time
from typing import Iterable

import numpy as np

import fetch_sim_node.interface as iface
# the MuJoCo-free parts of the simulator package only: the learner never loads the physics
from fetch_sim_node.sim.actions import validate_action
from fetch_sim_node.sim.errors import (
    GoalOutOfWorkspaceError,
    InvalidActionError,
    UnknownGoalSplitError,
    UnknownTaskError,
)
from fetch_sim_node.sim.reward import goal_reward


_EMPTY_F64 = array.array("d")
_CLIENTS = [0]     # clients made in this process (unique node names)
#: the lockstep session of this process's clients (one learner = one process): a client made
#: again after a simulator failure still owns the simulators its predecessor claimed
PROCESS_SESSION = f"{os.getpid()}x{secrets.token_hex(6)}"
#: seconds a connecting client keeps asking a simulator that another session owns: a learner
#: that just exited may still be in the node's view of the ROS graph for a moment
OWNER_GRACE_S = 2.0
# a gap this long between two turns of a wait loop (each turn waits at most 0.25 s) means the
# learner itself was stalled, and the gap is added to the deadline (see RosSimClient._wait)
LEARNER_STALL_S = 2.0
RESEND_S = 1.0  # after such a stall: how long to wait for the reply before asking again
# after such a stall past the DDS lease (~20 s), this process's participant has dropped the
# simulator's and sees no subscriber until discovery matches them again (seconds): for this
# long neither "nothing subscribes" nor the timeout is taken as the simulator's failure
STALL_REDISCOVERY_S = 15.0
#: monotonic time at which this process last resumed from a stall, wherever it was stopped
#: (inside a wait, or between two: in the updates); kept by one watcher thread per process
_STALL_ENDED = [-math.inf]
_STALL_WATCHER: list[threading.Thread] = []


def _watch_stalls() -> None:
    while True:
        before = time.monotonic()
        time.sleep(0.25)
        now = time.monotonic()
        if now - before > LEARNER_STALL_S:
            _STALL_ENDED[0] = now


def _start_stall_watcher() -> None:
    if not _STALL_WATCHER:
        thread = threading.Thread(target=_watch_stalls, name="learner_stall_watch", daemon=True)
        thread.start()
        _STALL_WATCHER.append(thread)


class SimulatorTimeout(TimeoutError):
    """A simulator node did not answer in time (the message names its namespace)."""


class SimulatorError(RuntimeError):
    """A simulator node answered with an error or inconsistent data."""


class SimulatorBusy(SimulatorError):
    """The simulator serves another learner (its lockstep session owns the node)."""


class ForeignTrafficError(SimulatorError):
    """Somebody else changed a simulator this client owns: its data can no longer be trusted."""


class _Link:
    """The client's view of one simulator node."""

    def __init__(self, ns: str):
        self.ns = ns
        self.pub = None
        self.frame = ""           # header.frame_id of the client's commands: its session frame
        self.claimed = False      # the node answered our session: foreign traffic is an error now
        self.foreign = None       # why another client's traffic was seen (raised at the next wait)
        self.task_split = None    # (task, goal_split) the node must report: the last one we set
        self.expect = -1          # seq awaited
        self.reply = None         # the ObservationArray answering `expect`
        self.meta = None          # the last reply (task, sizes, ...)
        self.offset = 0           # first global env index
        self.num_envs = 0
        self.cmd = None           # the reused GripperCommandArray (publish serialises at once)

    def topic(self, name: str) -> str:
        """The absolute name of the node's topic or service `name`."""
        return iface.sim_topic(self.ns, name)

    def command(self, op: int, seed: int = -1, actions=None, frame: str | None = None):
        from gargaml_common.ros_convert import f64
        msg = self.cmd
        msg.header.frame_id = frame or self.frame
        msg.op = op
        msg.seed = seed
        msg.actions = f64(actions) if actions is not None else _EMPTY_F64
        return msg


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
    #: optional tap `(topic, msg) -> None` seeing every command sent and every reply
    #: received (the learner records them in its bag). The command objects are reused
    #: from step to step: serialise (or copy) them inside the tap, do not keep them.
    on_message = None

    def __init__(self, namespaces: str | Iterable[str] = iface.SIM_NAMESPACE, *, timeout: float = 10.0,
                 connect_timeout: float = 30.0, executor: str = "events", spin: str = "inline",
                 node_name: str | None = None, interrupt=None, session: str | None = None):
        from rclpy.context import Context

        from gargaml_common.ros_session import RosSession
        from gargaml_msgs.msg import GripperCommandArray, ObservationArray

        if isinstance(namespaces, str):
            namespaces = [namespaces]
        names = [iface.normalize_namespace(ns) for ns in namespaces]
        if not names:
            raise ValueError("at least one simulator namespace is needed")
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate simulator namespaces: {names}")
        if spin not in ("inline", "thread"):
            raise ValueError(f"spin must be 'inline' or 'thread', got {spin!r}")
        self.timeout = float(timeout)
        #: called while waiting for replies (e.g. a stop request check that raises KeyboardInterrupt)
        self.interrupt = interrupt
        self._spin_mode = spin
        self.session = session or PROCESS_SESSION
        self._GripperCommandArray = GripperCommandArray
        # seqs never repeat within the process session: a node answers a repeated (session, seq)
        # again instead of applying it, and a client made after a failure continues the session
        self._seq = (_CLIENTS[0] + 1) << 32
        self._closed = False
        self._lock = threading.Lock()
        self._event = threading.Event()
        self._pending = 0
        self._mixed: str | None = None              # why the nodes cannot be stepped as one env
        self._groups: list[list[_Link]] | None = None  # the task groups of set_group_tasks

        _start_stall_watcher()
        # a private context, its executor, no signal handlers (the owner's StopSignals govern)
        self._ros = RosSession(context=Context(), executor=executor, signals=False).open()
        self._executor = self._ros.executor
        try:
            _CLIENTS[0] += 1
            self._node = self._ros.create_node(node_name or f"sim_client_{os.getpid()}_{_CLIENTS[0]}")
            self.links = [_Link(ns) for ns in names]
            reliable = iface.RELIABLE_10.to_rclpy()
            self._node_name = self._node.get_fully_qualified_name()   # the node checks it is alive
            self._frame = iface.session_frame(self.session, self._node_name)
            for link in self.links:
                link.frame = self._frame
                link.cmd = GripperCommandArray()
                link.pub = self._node.create_publisher(GripperCommandArray, link.topic(iface.SIM_COMMAND_BATCH),
                                                       reliable)
                self._node.create_subscription(ObservationArray, link.topic(iface.SIM_OBSERVATION_BATCH),
                                               self._make_callback(link), reliable)
            self._thread = None
            if spin == "thread":
                self._thread = threading.Thread(target=self._spin_forever, name="sim_client_spin", daemon=True)
                self._thread.start()
            self._connect(connect_timeout)
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------ plumbing
    def _make_callback(self, link: _Link):
        def on_reply(msg):
            if msg.header.frame_id != self.session:    # not an answer to us
                if link.claimed and link.foreign is None and _changed_the_node(msg):
                    link.foreign = (f"another client is using simulator {link.ns}: it answered a request that is "
                                    f"not this learner's (seq {msg.command_seq}, session "
                                    f"{msg.header.frame_id or 'none'}); this learner's data from it can no "
                                    "longer be trusted, so it stops (one learner per simulator)")
                return
            if msg.command_seq == link.expect and link.reply is None:
                link.reply = msg
                with self._lock:
                    self._pending -= 1
                    if self._pending <= 0:
                        self._event.set()
        return on_reply

    def _spin_forever(self) -> None:
        while not self._closed:
            try:
                self._executor.spin_once(timeout_sec=0.1)
            except Exception:  # noqa: BLE001 - context shut down while closing
                if self._closed:
                    return
                raise

    def _wait(self, done, timeout: float, what, gone=None, resend=None) -> None:
        """Spin (or wait for the spin thread) until done() or raise SimulatorTimeout.
        gone(): checked once a second while waiting; a message means the peer
        vanished (no subscriber left), raised at once instead of after `timeout`.
        resend(): after this process itself stalled, called every RESEND_S until done (a
        stall past the DDS lease can lose the reply; the node answers a repeat again)."""
        start = last = time.monotonic()
        next_resend = math.inf
        deadline = start + timeout
        next_check = start + 1.0
        inline = self._spin_mode == "inline"
        spin_once = self._executor.spin_once
        while not done():
            if self.interrupt is not None:
                self.interrupt()
            now = time.monotonic()
            if now - last > LEARNER_STALL_S:
                # this process did not run (SIGSTOP, a suspended laptop, swapping): its own pause
                # is not the simulator's silence, so it does not count against the timeout
                deadline += now - last
                _STALL_ENDED[0] = max(_STALL_ENDED[0], now)
            last = now
            grace_until = _STALL_ENDED[0] + STALL_REDISCOVERY_S
            if now < grace_until:  # just after a stall: the graph may still be matching again
                deadline = max(deadline, grace_until)
                next_check = max(next_check, grace_until)
                next_resend = min(next_resend, now + RESEND_S)
            if resend is not None and now >= next_resend:
                resend()
                next_resend = now + RESEND_S
            if now >= deadline:
                raise SimulatorTimeout(what() if callable(what) else what)
            if gone is not None and now >= next_check:
                next_check = now + 1.0
                reason = gone()
                if reason:
                    raise SimulatorTimeout(reason)
            if inline:
                spin_once(timeout_sec=min(deadline - now, 0.25))
            else:
                self._event.wait(min(deadline - now, 0.25))

    def _send(self, links, make_msg) -> list:
        """Publish one command per link (make_msg(link, seq)) and wait for all replies."""
        self._event.clear()
        with self._lock:
            self._pending = len(links)
        ops, sent = [], []
        for link in links:
            self._seq += 1
            link.expect = self._seq
            link.reply = None
            msg = make_msg(link)
            msg.seq = self._seq
            ops.append(msg.op)
            sent.append(msg)
            link.pub.publish(msg)
            if self.on_message is not None:
                self.on_message(link.topic(iface.SIM_COMMAND_BATCH), msg)
        self._wait(lambda: all(link.reply is not None for link in links), self.timeout,
                   lambda: "simulator not responding: no reply within "
                           f"{self.timeout:g} s from {', '.join(l.ns for l in links if l.reply is None)} "
                           "(is the node running, in lockstep mode, in this ROS_DOMAIN_ID?)",
                   gone=lambda: self._gone(links),
                   resend=lambda: [link.pub.publish(msg) for link, msg in zip(links, sent) if link.reply is None])
        self._raise_if_foreign()
        replies = []
        for link, op in zip(links, ops):
            reply = link.reply
            link.meta = reply
            if self.on_message is not None:
                self.on_message(link.topic(iface.SIM_OBSERVATION_BATCH), reply)
            if not reply.accepted:
                raise _rejection(link, reply)
            if op == iface.OP_SET_TASK:
                link.task_split = (reply.task, reply.goal_split)
            elif (reply.task, reply.goal_split) != link.task_split:
                raise ForeignTrafficError(
                    f"simulator {link.ns} now runs {reply.task} ({reply.goal_split}), not the "
                    f"{link.task_split[0]} ({link.task_split[1]}) this learner set: somebody else switched "
                    "its task; this learner stops (one learner per simulator)")
            replies.append(reply)
        return replies

    def _raise_if_foreign(self) -> None:
        for link in self.links:
            if link.foreign:
                raise ForeignTrafficError(link.foreign)

    @staticmethod
    def _gone(links) -> str | None:
        lost = [l.ns for l in links if l.reply is None and l.pub.get_subscription_count() == 0]
        if lost:
            return (f"simulator not responding: the node on {', '.join(lost)} went away "
                    "(nothing subscribes to its command_batch any more)")
        return None

    def _connect(self, timeout: float) -> None:
        """Claim every node: QUERY it until it answers ours (both directions matched). A node
        another session owns is asked again for OWNER_GRACE_S, then SimulatorBusy."""
        deadline = time.monotonic() + timeout
        for link in self.links:
            busy_until = None
            while True:
                reply = self._query_until_answered(link, deadline, timeout)
                if reply.accepted:
                    break
                if reply.error != reply.ERROR_OWNED:
                    raise _rejection(link, reply)
                now = time.monotonic()
                busy_until = busy_until or min(deadline, now + OWNER_GRACE_S)
                if now >= busy_until:
                    raise SimulatorBusy(f"{link.ns}: {reply.message}")
                time.sleep(0.1)
            link.meta = reply
            link.claimed = True
            link.task_split = (reply.task, reply.goal_split)
        self._refresh_layout()

    def _query_until_answered(self, link: _Link, deadline: float, timeout: float):
        """QUERY one node (again every 0.2 s: a message sent before matching is lost) until it answers."""
        self._seq += 1
        link.expect = self._seq
        link.reply = None
        with self._lock:
            self._pending = 1
        self._event.clear()
        msg = link.command(self._GripperCommandArray.QUERY)
        msg.seq = self._seq
        while link.reply is None:
            if time.monotonic() > deadline:
                raise SimulatorTimeout(
                    f"simulator not responding: no node answered on {link.topic(iface.SIM_COMMAND_BATCH)} within "
                    f"{timeout:g} s (start one with `gargaml sim --namespace {link.ns}` or "
                    "start_sim_process; same ROS_DOMAIN_ID?)")
            if link.pub.get_subscription_count() > 0:
                link.pub.publish(msg)
            try:
                self._wait(lambda: link.reply is not None, 0.2, "")
            except SimulatorTimeout:
                pass
        return link.reply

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
        self._mixed = self._disagreement(self.links)

    @staticmethod
    def _disagreement(links) -> str | None:
        """Why `links` cannot be stepped as one env (different task, reward or obs size), or None."""
        first = links[0].meta
        for link in links[1:]:
            m = link.meta
            if (m.task, m.observation_size, m.reward_type) != (first.task, first.observation_size, first.reward_type):
                return (f"simulator nodes disagree: {links[0].ns} runs {first.task}/{first.reward_type} "
                        f"(obs {first.observation_size}), {link.ns} runs {m.task}/{m.reward_type} "
                        f"(obs {m.observation_size}); call set_task() to align them")
        return None

    def _require_one_task(self) -> None:
        if self._mixed:
            raise SimulatorError(self._mixed)

    @staticmethod
    def _gather(replies) -> tuple[dict, np.ndarray, np.ndarray]:
        from gargaml_common.ros_convert import observation_array_to_numpy
        parts = [observation_array_to_numpy(r, goal_size=iface.GOAL_SIZE) for r in replies]
        if len(parts) == 1:
            p = parts[0]
            obs = {k: p[k].copy() for k in ("observation", "achieved_goal", "desired_goal")}
            return obs, p["reward"].copy(), p["success"]
        obs = {k: np.concatenate([p[k] for p in parts]) for k in ("observation", "achieved_goal", "desired_goal")}
        return obs, np.concatenate([p["reward"] for p in parts]), np.concatenate([p["success"] for p in parts])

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
        op = self._GripperCommandArray.RESET

        def make(link):
            return link.command(op, -1 if seed is None else int(seed) + link.offset)
        obs, _, _ = self._gather(self._send(self.links, make))
        return obs

    def step(self, actions):
        """Step every instance once: actions [N, 4] -> (obs dict [N, ...], rewards [N], successes [N])."""
        self._require_one_task()
        validate_action(actions, batch=self._num_envs)     # the simulator's own check, before sending
        # sent unclipped: the node clips, and counts it in status.commands_clipped
        a = np.asarray(actions, dtype=np.float64)
        op = self._GripperCommandArray.STEP
        if len(self.links) == 1:
            link = self.links[0]
            return self._gather(self._send(self.links, lambda _l: link.command(op, -1, a)))

        def make(link):
            return link.command(op, -1, a[link.offset:link.offset + link.num_envs])
        return self._gather(self._send(self.links, make))

    def query(self) -> dict:
        """The current observations without stepping (obs dict plus step/episode/is_first)."""
        op = self._GripperCommandArray.QUERY
        replies = self._send(self.links, lambda link: link.command(op))
        from gargaml_common.ros_convert import observation_array_to_numpy
        parts = [observation_array_to_numpy(r, goal_size=iface.GOAL_SIZE) for r in replies]
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}

    def set_task(self, task: str, goal_split: str | None = None, seed: int | None = None) -> dict:
        """Switch every node to `task` (all instances reset); returns the obs dict.
        Unknown task / split: UnknownTaskError / UnknownGoalSplitError listing the valid values.
        Nodes that all run `task` on that split already are only reseeded and reset (op RESET
        with the same seeds: the same episodes, nothing rebuilt, no task switch on the nodes)."""
        self._groups = None
        if self._mixed is None and all(link.task_split == (task, goal_split or link.task_split[1])
                                       for link in self.links):
            return self.reset(seed)
        replies = self._set_tasks([(link, task, goal_split, None if seed is None else int(seed) + link.offset)
                                   for link in self.links])
        self._refresh_layout()
        self._require_one_task()  # after set_task every node must run the task
        return self._gather(replies)[0]

    def _set_tasks(self, requests) -> list:
        """Switch each (link, task, goal_split, seed) in one lockstep round (op SET_TASK: ordered with
        the session's steps; the set_task service refuses everybody while a session owns the node)."""
        wanted = {id(link): (task, goal_split, seed) for link, task, goal_split, seed in requests}

        def make(link):
            task, goal_split, seed = wanted[id(link)]
            fields = {"task": task, **({"goal_split": goal_split} if goal_split else {})}
            try:
                frame = iface.session_frame(self.session, self._node_name, **fields)
            except ValueError:
                raise UnknownTaskError(f"unknown task {task!r} or goal split {goal_split!r} "
                                       "(names hold no ';' or '=')") from None
            return link.command(iface.OP_SET_TASK, -1 if seed is None else int(seed), frame=frame)
        return self._send([link for link, *_ in requests], make)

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
        from ..core.env import split_evenly  # lazily: the core imports torch, which only a learner has
        groups = [[self.links[k] for k in run] for run in split_evenly(len(self.links), len(tasks))]
        requests = []
        for group, (task, goal_split, seed) in zip(groups, tasks):
            first = group[0].offset
            requests += [(link, task, goal_split, None if seed is None else int(seed) + link.offset - first)
                         for link in group]
        self._groups = None
        self._set_tasks(requests)       # every link: the replies say each node's task and sizes now
        self._refresh_layout()
        for group in groups:
            reason = self._disagreement(group)
            if reason:
                raise SimulatorError(reason)
        self._groups = groups
        return [sum(link.num_envs for link in group) for group in groups]

    def _group(self, j: int) -> list[_Link]:
        if self._groups is None:
            raise SimulatorError("no task groups: call set_group_tasks() first (set_task() dissolves them)")
        return self._groups[j]

    def _send_by_group(self, commands: dict) -> dict:
        """commands: group -> make_msg(link) for its links; one round for all of them; group -> replies."""
        links = [(j, link) for j, make in commands.items() for link in self._group(j)]
        makers = {id(link): commands[j] for j, link in links}
        replies = self._send([link for _, link in links], lambda link: makers[id(link)](link))
        out: dict = {j: [] for j in commands}
        for (j, _), reply in zip(links, replies):
            out[j].append(reply)
        return out

    def reset_groups(self, groups) -> dict[int, dict]:
        """New episodes on the nodes of `groups`, in one round (seeds continue the set_group_tasks ones)."""
        op = self._GripperCommandArray.RESET
        replies = self._send_by_group({j: (lambda link: link.command(op)) for j in groups})
        return {j: self._gather(r)[0] for j, r in replies.items()}

    def step_groups(self, actions) -> dict[int, tuple]:
        """One step of each given group (group -> actions [n_g, 4]): every node's command is
        published before any reply is awaited, so the groups' tasks step side by side."""
        op = self._GripperCommandArray.STEP
        commands = {}
        for j, a in actions.items():
            group = self._group(j)
            a = np.asarray(a, dtype=np.float64)
            validate_action(a, batch=sum(link.num_envs for link in group))
            first = group[0].offset

            def make(link, a=a, first=first):
                return link.command(op, -1, a[link.offset - first:link.offset - first + link.num_envs])
            commands[j] = make
        return {j: self._gather(r) for j, r in self._send_by_group(commands).items()}

    def set_goal(self, xyz) -> dict:
        """Set the goal of every instance by publishing on `<ns>/goal`; returns the obs dict
        once every node shows it (FetchVecEnv.set_goal's contract). A goal a node refuses (the
        node logs why) raises GoalOutOfWorkspaceError after `timeout`."""
        from geometry_msgs.msg import PointStamped
        if not hasattr(self, "_goal_pubs"):
            self._goal_pubs = [self._node.create_publisher(PointStamped, l.topic(iface.SIM_GOAL),
                                                           iface.RELIABLE_10.to_rclpy())
                               for l in self.links]
        g = np.asarray(xyz, dtype=np.float64).reshape(-1)
        if g.shape != (iface.GOAL_SIZE,) or not np.all(np.isfinite(g)):
            raise GoalOutOfWorkspaceError(f"goal must be {iface.GOAL_SIZE} finite values, got {g.tolist()}")
        # a message published before discovery has matched the node's subscription is lost
        self._wait(lambda: all(p.get_subscription_count() > 0 for p in self._goal_pubs), self.timeout,
                   "simulator not responding: nothing subscribes to the goal topic")
        for pub in self._goal_pubs:
            msg = PointStamped()
            msg.header.frame_id = self._frame   # our session (in the world frame): the owner's goal
            msg.point.x, msg.point.y, msg.point.z = (float(v) for v in g)
            pub.publish(msg)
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
        if self._closed:
            return
        self._closed = True
        if getattr(self, "_thread", None) is not None:
            self._thread.join(timeout=2.0)
        if getattr(self, "_ros", None) is not None:
            self._ros.close()   # the node out of the executor, then destroyed; the context shut down

    def __enter__(self) -> "RosSimClient":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001
            pass


def _changed_the_node(msg) -> bool:
    """Whether a reply addressed to somebody else shows that it changed the node: an accepted
    command of another client (or another session's goal); not a refusal, not a realtime tick."""
    return bool(msg.accepted) and (msg.command_seq != 0 or msg.header.frame_id != iface.WORLD_FRAME)


def _rejection(link: _Link, reply) -> Exception:
    """The exception for a refused command, typed by the reply's error code (ObservationArray's
    ERROR_*); the node's `message` is only the human text."""
    text, code = reply.message, reply.error
    if code == reply.ERROR_OWNED:
        return SimulatorBusy(f"{link.ns}: {text}")
    if code == reply.ERROR_UNKNOWN_TASK:
        return UnknownTaskError(f"simulator {link.ns}: {text}")
    if code == reply.ERROR_UNKNOWN_GOAL_SPLIT:
        return UnknownGoalSplitError(f"simulator {link.ns}: {text}")
    if code == reply.ERROR_BAD_REQUEST:
        return InvalidActionError(f"simulator {link.ns} rejected the command: {text}")
    if code == reply.ERROR_INTERNAL:
        return SimulatorError(f"simulator {link.ns} failed applying the command: {text}")
    return SimulatorError(f"simulator {link.ns} refused the command with error code {code}, unknown to this "
                          f"learner (a newer simulator?): {text}")


"""The lockstep request/reply channel to one or more simulator nodes (docs/ROS_INTERFACE.md).

    channel = LockstepChannel(["/sim0", "/sim1"], timeout=10.0)   # connected: every node claimed
    replies = channel.send(channel.links, lambda link: link.command(RESET_OP, seed))
    channel.close()

One `GripperCommandArray` per node on `<ns>/command_batch` (seq, op STEP/RESET/QUERY/SET_TASK,
all of the node's actions), answered by exactly one `ObservationArray` on
`<ns>/observation_batch` echoing the seq. `send` publishes every node's command before it
awaits any reply, so several nodes work in parallel. The waiting spins a private executor on
a private rclpy context (no `spin_until_future_complete`), so the channel never touches the
process's default context or signal handlers.

What this module owns, and `RosSimClient` (sim_client.py, the VecGoalEnv over it) does not:
the per-node links, the session (claiming nodes at connection, refusing foreign traffic), the
waiting with its stall handling (a stall of this process moves the deadline and makes it ask
again), and the mapping of a refused reply's error code to a typed exception.
"""
from __future__ import annotations

import array
import math
import os
import secrets
import threading
import time
from typing import Callable, Iterable

import fetch_sim_node.interface as iface
# the MuJoCo-free parts of the simulator package only: the learner never loads the physics
from fetch_sim_node.sim.errors import InvalidActionError, UnknownGoalSplitError, UnknownTaskError


_EMPTY_F64 = array.array("d")
_CLIENTS = [0]     # channels made in this process (unique node names)
#: the lockstep session of this process's clients (one learner = one process): a client made
#: again after a simulator failure still owns the simulators its predecessor claimed
PROCESS_SESSION = f"{os.getpid()}x{secrets.token_hex(6)}"
#: seconds a connecting client keeps asking a simulator that another session owns: a learner
#: that just exited may still be in the node's view of the ROS graph for a moment
OWNER_GRACE_S = 2.0
# a gap this long between two turns of a wait loop (each turn waits at most 0.25 s) means the
# learner itself was stalled, and the gap is added to the deadline (see LockstepChannel.wait)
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


class NodeLink:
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
        self.offset = 0           # first global env index (RosSimClient's layout)
        self.num_envs = 0
        self.cmd = None           # the reused GripperCommandArray (publish serialises at once)

    def topic(self, name: str) -> str:
        """The absolute name of the node's topic or service `name`."""
        return iface.sim_topic(self.ns, name)

    def command(self, op: int, seed: int = -1, actions=None, frame: str | None = None):
        """The link's reused command, filled in (seq is set by `LockstepChannel.send`)."""
        from gargaml_common.ros_convert import f64
        msg = self.cmd
        msg.header.frame_id = frame or self.frame
        msg.op = op
        msg.seed = seed
        msg.actions = f64(actions) if actions is not None else _EMPTY_F64
        return msg


class LockstepChannel:
    """The lockstep session with simulator nodes: one link per node, claimed at construction.

    namespaces: one namespace or a list (normalised; empty or duplicate: ValueError).
    timeout: seconds to wait for any reply before `SimulatorTimeout`.
    connect_timeout: seconds to wait for the nodes at construction.
    executor: "events" (rclpy.experimental.EventsExecutor) or "single".
    spin: "inline" (the calling thread spins the executor while it waits) or
        "thread" (a background thread spins; the caller waits on an Event).
    interrupt: optional callable run while waiting for any reply (connecting included).
    session: the lockstep session id (default: this process's, PROCESS_SESSION).
    """

    #: optional tap `(topic, msg) -> None` seeing every command sent and every reply received
    on_message = None

    def __init__(self, namespaces: str | Iterable[str], *, timeout: float, connect_timeout: float,
                 executor: str, spin: str, node_name: str | None, interrupt, session: str | None):
        from rclpy.context import Context

        from gargaml_common.ros_session import RosSession
        from gargaml_msgs.msg import GripperCommandArray

        names = _normalized_namespaces(namespaces)
        if spin not in ("inline", "thread"):
            raise ValueError(f"spin must be 'inline' or 'thread', got {spin!r}")
        self.timeout = float(timeout)
        self.interrupt = interrupt
        self._spin_mode = spin
        self.session = session or PROCESS_SESSION
        #: the command message class: its STEP/RESET/QUERY op constants
        self.command_type = GripperCommandArray
        # seqs never repeat within the process session: a node answers a repeated (session, seq)
        # again instead of applying it, and a client made after a failure continues the session
        self._seq = (_CLIENTS[0] + 1) << 32
        self._closed = False
        self._lock = threading.Lock()
        self._event = threading.Event()
        self._pending = 0

        _start_stall_watcher()
        # a private context, its executor, no signal handlers (the owner's StopSignals govern)
        self._ros = RosSession(context=Context(), executor=executor, signals=False).open()
        self._executor = self._ros.executor
        try:
            _CLIENTS[0] += 1
            self._node = self._ros.create_node(node_name or f"sim_client_{os.getpid()}_{_CLIENTS[0]}")
            self._node_name = self._node.get_fully_qualified_name()   # the node checks it is alive
            self._frame = iface.session_frame(self.session, self._node_name)
            self.links = [self._open_link(ns) for ns in names]
            self._goal_pubs = None
            self._thread = None
            if spin == "thread":
                self._thread = threading.Thread(target=self._spin_forever, name="sim_client_spin", daemon=True)
                self._thread.start()
            self._connect(connect_timeout)
        except BaseException:
            self.close()
            raise

    def _open_link(self, ns: str) -> NodeLink:
        """The link to node `ns`: its command publisher and reply subscription on our node."""
        from gargaml_msgs.msg import GripperCommandArray, ObservationArray
        reliable = iface.RELIABLE_10.to_rclpy()
        link = NodeLink(ns)
        link.frame = self._frame
        link.cmd = GripperCommandArray()
        link.pub = self._node.create_publisher(GripperCommandArray, link.topic(iface.SIM_COMMAND_BATCH), reliable)
        self._node.create_subscription(ObservationArray, link.topic(iface.SIM_OBSERVATION_BATCH),
                                       self._make_callback(link), reliable)
        return link

    # ------------------------------------------------------------ requests
    def send(self, links: list[NodeLink], make_msg: Callable[[NodeLink], object]) -> list:
        """Publish one command per link (make_msg(link); the seq is set here) and wait for all
        replies; the replies in link order. A refused reply raises its typed error (`_rejection`),
        a task the client did not set ForeignTrafficError."""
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
        self.wait(lambda: all(link.reply is not None for link in links), self.timeout,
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

    def set_tasks(self, requests: list[tuple[NodeLink, str, str | None, int | None]]) -> list:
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
        return self.send([link for link, *_ in requests], make)

    def publish_goal(self, point: tuple[float, float, float]) -> None:
        """Publish `point` (world frame) on every node's `<ns>/goal`, in this session's frame (the
        owner's goal), once every node subscribes (a message sent before matching is lost)."""
        from geometry_msgs.msg import PointStamped
        if self._goal_pubs is None:
            self._goal_pubs = [self._node.create_publisher(PointStamped, l.topic(iface.SIM_GOAL),
                                                           iface.RELIABLE_10.to_rclpy())
                               for l in self.links]
        self.wait(lambda: all(p.get_subscription_count() > 0 for p in self._goal_pubs), self.timeout,
                  "simulator not responding: nothing subscribes to the goal topic")
        for pub in self._goal_pubs:
            msg = PointStamped()
            msg.header.frame_id = self._frame
            msg.point.x, msg.point.y, msg.point.z = point
            pub.publish(msg)

    # ------------------------------------------------------------ waiting
    def wait(self, done: Callable[[], bool], timeout: float, what, gone=None, resend=None) -> None:
        """Spin (or wait for the spin thread) until done() or raise SimulatorTimeout(what).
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
                # is not the simulator's silence, so it does not count against the timeout; seen
                # here too because the watcher thread may not have run yet since the resume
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

    def _make_callback(self, link: NodeLink):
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

    def _raise_if_foreign(self) -> None:
        for link in self.links:
            if link.foreign:
                raise ForeignTrafficError(link.foreign)

    @staticmethod
    def _gone(links: list[NodeLink]) -> str | None:
        lost = [l.ns for l in links if l.reply is None and l.pub.get_subscription_count() == 0]
        if lost:
            return (f"simulator not responding: the node on {', '.join(lost)} went away "
                    "(nothing subscribes to its command_batch any more)")
        return None

    # ------------------------------------------------------------ connection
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

    def _query_until_answered(self, link: NodeLink, deadline: float, timeout: float):
        """QUERY one node (again every 0.2 s: a message sent before matching is lost) until it answers."""
        self._seq += 1
        link.expect = self._seq
        link.reply = None
        with self._lock:
            self._pending = 1
        self._event.clear()
        msg = link.command(self.command_type.QUERY)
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
                self.wait(lambda: link.reply is not None, 0.2, "")
            except SimulatorTimeout:
                pass
        return link.reply

    # ------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Stop the spin thread, destroy the node, shut the private context down (idempotent)."""
        if self._closed:
            return
        self._closed = True
        if getattr(self, "_thread", None) is not None:
            self._thread.join(timeout=2.0)
        if getattr(self, "_ros", None) is not None:
            self._ros.close()   # the node out of the executor, then destroyed; the context shut down


def _normalized_namespaces(namespaces: str | Iterable[str]) -> list[str]:
    """One namespace or several, normalised; none or a duplicate: ValueError."""
    if isinstance(namespaces, str):
        namespaces = [namespaces]
    names = [iface.normalize_namespace(ns) for ns in namespaces]
    if not names:
        raise ValueError("at least one simulator namespace is needed")
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate simulator namespaces: {names}")
    return names


def _changed_the_node(msg) -> bool:
    """Whether a reply addressed to somebody else shows that it changed the node: an accepted
    command of another client (or another session's goal); not a refusal, not a realtime tick."""
    return bool(msg.accepted) and (msg.command_seq != 0 or msg.header.frame_id != iface.WORLD_FRAME)


def _rejection(link: NodeLink, reply) -> Exception:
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

"""Which learner a simulator node serves: one lockstep session at a time (no ROS here).

A learner's client sends a session frame (`interface.session_frame`) in `header.frame_id`
of everything it sends; its first message claims a free node. While a session owns the
node, every other sender (another session, or an anonymous one: `ros2 topic pub`,
`ros2 service call`, `gargaml goal`) is refused with `NotOwner`, whose message starts with
`interface.OWNED_REFUSAL`. Ownership lapses when the owner's client node is no longer in
the ROS graph (it exited, or its DDS lease expired after a kill or a freeze, ~20 s): the
node asks `alive(node_name)` only when somebody else knocks, so serving the owner costs
one string comparison per command (and a clock read until the owner is seen in the graph). A node's name reaches the graph through discovery,
which under load can lag its first messages by seconds: an owner not yet seen in the graph
stays the owner while it was heard from within `discovery_grace_s`. The node looks for a new
owner in the graph a few times a second (`watch`) until it is seen, so a learner that has
run for a moment and exits frees the node at once.
"""
from __future__ import annotations

import time
from typing import Callable

from .host import CommandRejected
from .interface import OWNED_REFUSAL, SESSION_KEY, parse_session_frame


class NotOwner(CommandRejected):
    """A request from somebody other than the session owning the node (nothing changed)."""


class Ownership:
    """The session a node serves, and the foreign requests it refused."""

    def __init__(self, log: Callable[[str], None] = lambda _text: None, discovery_grace_s: float = 15.0,
                 clock: Callable[[], float] = time.monotonic):
        self.session: str | None = None     # the owning session's id
        self.node: str | None = None        # its client's fully qualified node name
        self.refused = 0                    # foreign requests refused so far
        self.discovery_grace_s = float(discovery_grace_s)
        self._log, self._clock = log, clock
        self._seen_in_graph = False         # the owner's node has been in the ROS graph
        self._heard_at = 0.0                # clock() of the owner's last request
        self._frame = None                  # the owner's last frame_id (fast path)
        self._fields: dict | None = None

    def sender(self, frame_id: str) -> dict | None:
        """The session fields of a frame_id (None: anonymous); the owner's usual frame is cached."""
        if frame_id == self._frame:
            return self._fields
        return parse_session_frame(frame_id)

    def admit(self, frame_id: str, fields: dict | None, alive: Callable[[str], bool]) -> None:
        """Let the sender (`fields = sender(frame_id)`) change the node now, claiming a free node
        for a session; raises NotOwner for anybody but the owner while its node is alive."""
        session = fields[SESSION_KEY] if fields else None
        if self.session is not None and session != self.session:
            if self._owner_alive(alive):
                self.refused += 1
                raise NotOwner(self.refusal(fields))
            self._log(f"owner session {self.session} ({self.node}) left the ROS graph: simulator free")
            self.release()
        if session is not None:
            if self.session is None:       # free (never claimed, or released): _seen_in_graph is False
                self._log(f"claimed by learner session {session} ({fields['node']})")
            self.session, self.node = session, fields["node"]
            if not self._seen_in_graph:     # only the grace needs it: no clock read once seen
                self._heard_at = self._clock()
            if "task" not in fields:        # SET_TASK frames vary; the usual one is cached
                self._frame, self._fields = frame_id, fields

    def watch(self, alive: Callable[[str], bool]) -> None:
        """Look for the owner's node in the ROS graph until it is seen there once (then no more)."""
        if self.session is not None and not self._seen_in_graph and alive(self.node):
            self._seen_in_graph = True

    def _owner_alive(self, alive: Callable[[str], bool]) -> bool:
        """The owner's node is in the graph, or has not been seen there yet but spoke within the
        grace (discovery lags the first messages). Once seen, leaving the graph frees the node at once."""
        if alive(self.node):
            self._seen_in_graph = True
            return True
        return not self._seen_in_graph and self._clock() - self._heard_at < self.discovery_grace_s

    def refusal(self, fields: dict | None) -> str:
        who = f"session {fields[SESSION_KEY]} ({fields['node']})" if fields else "an anonymous sender"
        return (f"{OWNED_REFUSAL} (session {self.session}, node {self.node}); refused a request from {who}. "
                "A simulator serves one learner at a time: it is free again when that learner's node "
                "leaves the ROS graph (at once when it exits, ~20 s after a kill)")

    def release(self) -> None:
        self.session = self.node = self._frame = self._fields = None
        self._seen_in_graph = False

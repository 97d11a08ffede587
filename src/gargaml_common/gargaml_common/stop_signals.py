"""SIGINT / SIGTERM / SIGHUP as a stop request: the one handler every long-running command uses.

SIGHUP (the terminal closed, an ssh session dropped) stops like SIGTERM: at a safe point,
with the last checkpoint and bag split committed, instead of killing the process mid-write.

The handler only records the signal. Code in plain Python then looks at
`requested` (or calls `check()`) at a safe point: raising from the handler
itself could land inside rclpy's C++ executor, where pybind11 turns it into an
unrelated RuntimeError, and rclpy's own handlers would shut the context down
before a node has published its last message. So the rclpy context is always
initialised with `SignalHandlerOptions.NO` next to this: `ros_session.RosSession` does
both for an entry point. Standard library only (the experiment driver uses it without ROS).

    with StopSignals() as stop:
        while not stop.requested:
            executor.spin_once(timeout_sec=0.1)
"""
from __future__ import annotations

import signal

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class StopSignals:
    """Context manager: while inside, SIGINT/SIGTERM/SIGHUP set `requested` (and `signum`).

    second_raises: a second signal raises KeyboardInterrupt at once (for a
        loop that may wait long between its checks, e.g. on a silent peer).
    The previous handlers are restored on exit.
    """

    def __init__(self, second_raises: bool = False) -> None:
        self.second_raises = second_raises
        self.signum: int | None = None
        self._previous: dict = {}

    @property
    def requested(self) -> bool:
        return self.signum is not None

    @property
    def name(self) -> str:
        """'SIGINT' / 'SIGTERM' / 'SIGHUP' once requested, else ''."""
        return signal.Signals(self.signum).name if self.signum is not None else ""

    def check(self, _arg=None) -> None:
        """Raise KeyboardInterrupt if a stop was requested (usable as a callback)."""
        if self.requested:
            raise KeyboardInterrupt

    def _handle(self, signum, _frame) -> None:
        if self.requested and self.second_raises:
            raise KeyboardInterrupt
        self.signum = signum

    def __enter__(self) -> "StopSignals":
        for signum in STOP_SIGNALS:
            self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()

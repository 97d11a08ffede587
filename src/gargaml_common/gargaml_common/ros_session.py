"""The rclpy lifecycle of every entry point, written once: init, stop signals, executor, shutdown.

    with RosSession(args=sys.argv) as ros:            # rclpy's default context
        node = ros.add_node(MyNode())                 # or ros.create_node("name")
        while ros.ok():                               # no stop signal, context not shut down
            ros.spin_once(timeout_sec=0.1)
        if ros.stop.requested: ...                    # which signal: ros.stop.name

rclpy is initialised without its own signal handlers (`SignalHandlerOptions.NO`): they would
shut the context down on Ctrl-C before a node has published its last message or a bag its
last split (see stop_signals.py). SIGINT / SIGTERM / SIGHUP instead set `ros.stop` while the
session is open, and through its clean-up. Closing removes the nodes from the executor, shuts
the executor down, destroys the nodes and shuts the context down, in that order, and never
raises: not on a context rclpy or another owner shut down already, not when closed twice.
"""
from __future__ import annotations

from contextlib import ExitStack

from .stop_signals import StopSignals

#: executor kinds: rclpy.experimental.EventsExecutor (the fastest here) or SingleThreadedExecutor
EXECUTORS = ("events", "single")


def make_executor(kind: str = "events", context=None):
    """An executor of `kind` ("events" or "single") on `context` (None: the default context).
    ValueError names the valid kinds."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if kind == "single":
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor(context=context)
    raise ValueError(f"unknown executor {kind!r}; valid: {', '.join(EXECUTORS)}")


class RosSession:
    """One rclpy context in use, from init to shutdown (a context manager; or `open()` / `close()`).

    args: the process's command line for rclpy.init (`--ros-args -r __ns:=... -p k:=v`);
        None: no ROS arguments.
    context: an rclpy Context to initialise, e.g. a private `rclpy.context.Context()` of a
        client object; None: rclpy's default context (what `rclpy.ok()` and
        `rclpy.create_node` use).
    executor: "events", "single" or None (no executor: nodes that only publish).
    signals: True: SIGINT/SIGTERM/SIGHUP set `stop` while the session is open (an entry
        point); False: signal handlers are left alone (`stop` is None), for a session inside a
        command whose own StopSignals govern, or inside a library object.
    second_raises: with signals, a second signal raises KeyboardInterrupt at once.
    rclpy_signal_handlers: initialise rclpy with its default signal handlers, then let
        StopSignals take the signals over. Only for `gargaml run`: with SignalHandlerOptions.NO
        its first realtime observation arrived ~2.7 s later (measured, cause unknown).
    """

    def __init__(self, args: list[str] | None = None, *, context=None, executor: str | None = "single",
                 signals: bool = True, second_raises: bool = False, rclpy_signal_handlers: bool = False) -> None:
        if executor is not None and executor not in EXECUTORS:
            raise ValueError(f"unknown executor {executor!r}; valid: {', '.join(EXECUTORS)}")
        self._args = args
        self._context = context
        self._executor_kind = executor
        self._signals = signals
        self._second_raises = second_raises
        self._rclpy_signal_handlers = rclpy_signal_handlers
        self._cleanup: ExitStack | None = None
        self._nodes: list = []
        self.context = None
        self.executor = None
        self.stop: StopSignals | None = None

    # ------------------------------------------------------------ lifetime
    def open(self) -> "RosSession":
        """rclpy.init on the context, then the stop signals and the executor; returns self.
        An error of rclpy.init (bad --ros-args) propagates with nothing left to undo."""
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        if self._cleanup is not None:
            raise RuntimeError("this RosSession is open already")
        options = SignalHandlerOptions.ALL if self._rclpy_signal_handlers else SignalHandlerOptions.NO
        rclpy.init(args=self._args, context=self._context, signal_handler_options=options)
        self.context = self._context if self._context is not None else rclpy.get_default_context()
        stack = ExitStack()
        try:
            if self._signals:
                # entered after rclpy.init, so that with rclpy's handlers these take the signals
                # over; left last, so that the clean-up below runs under them too
                self.stop = stack.enter_context(StopSignals(second_raises=self._second_raises))
            stack.callback(self._shut_down)
            if self._executor_kind is not None:
                self.executor = make_executor(self._executor_kind, context=self.context)
        except BaseException:
            stack.close()
            raise
        self._cleanup = stack
        return self

    def close(self) -> None:
        """Remove and destroy the nodes, shut the executor and the context down; restore the
        signal handlers. Idempotent; never raises (the process is on its way out: a failure
        here must not replace its exit code or the exception that ended it)."""
        stack, self._cleanup = self._cleanup, None
        if stack is not None:
            stack.close()

    def _shut_down(self) -> None:
        ex, nodes = self.executor, self._nodes[::-1]
        self._nodes = []
        if ex is not None:
            # remove the nodes before destroying them, so that the EventsExecutor lets go of
            # their entities first: destroy_node after a plain executor shutdown segfaulted once
            # (a simulator client just after its simulator was SIGKILLed; cf. ros2/rclpy#1644)
            for node in nodes:
                _quietly(ex.remove_node, node)
            _quietly(ex.shutdown, timeout_sec=1.0)
        for node in nodes:
            _quietly(node.destroy_node)
        if self.context is not None:
            import rclpy
            # the default context through rclpy, which then replaces it: a later session (a
            # command run again in this process) initialises a fresh one
            _quietly(rclpy.try_shutdown, context=self._context)
        if self._rclpy_signal_handlers:
            from rclpy.signals import uninstall_signal_handlers
            _quietly(uninstall_signal_handlers)

    def __enter__(self) -> "RosSession":
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------ use
    def add_node(self, node):
        """Spin `node` in the session's executor (if any) and destroy it at close; returns it."""
        self._nodes.append(node)
        if self.executor is not None:
            self.executor.add_node(node)
        return node

    def create_node(self, name: str, **kwargs):
        """A new rclpy node on the session's context (kwargs: namespace=, ...), added as add_node."""
        import rclpy
        return self.add_node(rclpy.create_node(name, context=self.context, **kwargs))

    def ok(self) -> bool:
        """Neither a stop signal nor a shutdown of the context (by rclpy or another owner)."""
        return not (self.stop is not None and self.stop.requested) and self.context is not None \
            and self.context.ok()

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """One turn of the executor: at most one callback, waiting up to `timeout_sec`."""
        if self.executor is None:
            raise RuntimeError("this RosSession has no executor (executor=None)")
        self.executor.spin_once(timeout_sec=timeout_sec)


def _quietly(fn, *args, **kwargs) -> None:
    try:
        fn(*args, **kwargs)
    except Exception:  # noqa: BLE001 - see RosSession.close: shutting down must not raise
        pass

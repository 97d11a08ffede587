"""`gargaml bag`: record / info / play / repair / episodes, for setups without ros2cli.

The bags are standard rosbag2 (MCAP, metadata v9): on a full ROS 2 Jazzy install
`ros2 bag info/play` open them too. rclpy is imported only by record and play.
"""
from __future__ import annotations

import argparse
import importlib
import json
import re
import sys
import time
from datetime import datetime
from pathlib import Path

from fetch_sim_node.interface import CLOCK_TOPIC, RELIABLE_10, check_ros_domain
from gargaml_common.stop_signals import StopSignals

from .errors import BagError, BagNotEmpty

DEFAULT_CLOCK_HZ = 40.0  # `ros2 bag play --clock` without a value (rosbag2 Jazzy)


def _positive_float(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def _non_negative_float(text: str) -> float:
    value = float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "bag", help="record, inspect, replay and repair MCAP rosbag2 bags",
        description=__doc__.splitlines()[0])
    parser.set_defaults(func=lambda args: (parser.print_help(), 2)[1])
    sub = parser.add_subparsers(dest="bag_command", metavar="SUBCOMMAND")
    _add_record(sub)
    _add_info(sub)
    _add_play(sub)
    _add_repair(sub)
    _add_episodes(sub)


def _add_record(sub) -> None:
    p = sub.add_parser("record", help="record topics into a bag directory (like `ros2 bag record`)")
    p.add_argument("topics", nargs="*", metavar="TOPIC", help="topics to record")
    p.add_argument("-a", "--all", action="store_true", help="record every topic of the graph")
    p.add_argument("-x", "--exclude", metavar="REGEX", help="with --all: skip topics matching REGEX")
    p.add_argument("-o", "--output", metavar="DIR",
                   help="bag directory (default rosbag2_YYYY_MM_DD-HH_MM_SS)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing bag in DIR (refused otherwise)")
    p.add_argument("-d", "--max-bag-duration", type=_positive_float, metavar="SECONDS",
                   help="split into a new file every SECONDS")
    p.add_argument("--max-duration", type=_positive_float, metavar="SECONDS",
                   help="stop recording after SECONDS")
    p.add_argument("--depth", type=int, default=1000, help="subscription queue depth (default 1000)")
    p.set_defaults(func=cmd_record)


def _add_info(sub) -> None:
    p = sub.add_parser("info", help="summarise a bag, with a recovery report for damaged ones")
    p.add_argument("bag", metavar="DIR", help="bag directory or .mcap file")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--strict", action="store_true", help="exit 3 when the bag is damaged")
    p.set_defaults(func=cmd_info)


def _add_play(sub) -> None:
    p = sub.add_parser("play", help="republish a bag with its timing and QoS (like `ros2 bag play`)")
    p.add_argument("bag", metavar="DIR", help="bag directory or .mcap file")
    p.add_argument("-r", "--rate", type=_positive_float, default=1.0, help="playback rate (default 1)")
    p.add_argument("-l", "--loop", action="store_true", help="play in a loop until interrupted")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="play only these topics")
    p.add_argument("--start-offset", type=_non_negative_float, default=0.0, metavar="SECONDS",
                   help="start SECONDS after the beginning of the bag")
    p.add_argument("--clock", type=_positive_float, nargs="?", const=DEFAULT_CLOCK_HZ, default=0.0,
                   metavar="HZ", help=f"publish rosgraph_msgs/Clock on {CLOCK_TOPIC} at HZ "
                   f"(default {DEFAULT_CLOCK_HZ:g} when given without a value, as ros2 bag play)")
    p.add_argument("--delay", type=_non_negative_float, default=0.0, metavar="SECONDS",
                   help="sleep SECONDS before playing (each loop)")
    p.add_argument("--wait-for-subscribers", type=_non_negative_float, default=0.0,
                   metavar="SECONDS", help="wait up to SECONDS for every played topic to have "
                   "a subscriber before starting")
    p.set_defaults(func=cmd_play)


def _add_repair(sub) -> None:
    p = sub.add_parser("repair", help="rewrite metadata.yaml and truncated files (like reindex)")
    p.add_argument("bag", metavar="DIR", help="bag directory")
    p.add_argument("--no-keep-damaged", action="store_true",
                   help="delete truncated originals instead of keeping them as *.mcap.damaged")
    p.set_defaults(func=cmd_repair)


def _add_episodes(sub) -> None:
    p = sub.add_parser("episodes", help="count the complete episodes of the Transition topic")
    p.add_argument("bags", nargs="+", metavar="DIR")
    p.set_defaults(func=cmd_episodes)


def _error(msg: str) -> int:
    print(f"gargaml bag: error: {msg}", file=sys.stderr)
    return 1


# --- info / repair / episodes ----------------------------------------------------------
def cmd_info(args) -> int:
    from .reader import open_bag

    try:
        # --strict promises "not damaged": read every chunk, not only the summaries
        bag = open_bag(args.bag, verify=args.strict)
    except BagError as exc:
        return _error(str(exc))
    if args.json:
        print(json.dumps({
            "path": str(bag.path),
            "files": [{"path": f.path.name, "status": f.status, "listed": f.listed,
                       "message_count": f.message_count, "size": f.size,
                       "truncated_at": f.truncated_at, "problem": f.problem,
                       "chunks": f.chunks, "topics": f.topic_counts} for f in bag.files],
            "message_count": bag.message_count, "start_ns": bag.start_ns, "end_ns": bag.end_ns,
            "duration_ns": bag.duration_ns, "compression": bag.compression,
            "topics": {t.name: {"type": t.type, "message_count": t.message_count,
                                "serialization_format": t.serialization_format}
                       for t in bag.topics.values()},
            "damaged": bag.damaged, "problems": bag.problems,
        }, indent=2))
    else:
        print(bag.report())
    return 3 if (args.strict and bag.damaged) else 0


def cmd_repair(args) -> int:
    from .repair import repair

    try:
        result = repair(args.bag, keep_damaged=not args.no_keep_damaged)
    except BagError as exc:
        return _error(str(exc))
    except OSError as exc:  # metadata.yaml on a full disk (atomic: the old one is kept)
        return _error(f"cannot write {exc.filename or args.bag}: {exc.strerror or exc}")
    print(result.describe())
    return 0


def cmd_episodes(args) -> int:
    from .transitions import read_transitions

    try:
        eps = read_transitions(args.bags)
    except BagError as exc:
        return _error(str(exc))
    print(eps.summary())
    for d in eps.dropped[:20]:
        print(f"  dropped {d.key}: {d.reason}")
    return 0


# --- shared ROS helpers -------------------------------------------------------------------
def import_message_class(msgtype: str):
    """'pkg/msg/Type' -> the rclpy message class (importlib.import_module('pkg.msg').Type)."""
    parts = msgtype.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3:
        raise BagError(f"invalid message type {msgtype!r}")
    pkg, ns, name = parts
    try:
        return getattr(importlib.import_module(f"{pkg}.{ns}"), name)
    except (ImportError, AttributeError) as exc:
        raise BagError(f"message type {msgtype} is not available in this Python environment "
                       f"({exc}); source the workspace that provides {pkg}") from None


# --- record ------------------------------------------------------------------------------
class _Recorder:
    """Subscribes to the wanted topics as they appear and writes what arrives to the bag."""

    def __init__(self, node, writer, args) -> None:
        from .definitions import default_registry

        self.node, self.writer, self.args = node, writer, args
        self.registry = default_registry()
        self.exclude = re.compile(args.exclude) if args.exclude else None
        self.wanted = set(args.topics)
        self.subscriptions: dict = {}
        self.skipped: set[str] = set()
        self.counts: dict[str, int] = {}

    def _wants(self, name: str) -> bool:
        if name in self.subscriptions or name in self.skipped:
            return False
        if self.args.all:
            return self.exclude is None or not self.exclude.search(name)
        return name in self.wanted

    def subscribe_new(self) -> None:
        from .qos import compatible_qos, normalize_qos

        for name, types in self.node.get_topic_names_and_types():
            if not self._wants(name):
                continue
            msgtype = types[0]
            try:
                cls = import_message_class(msgtype)
                self.registry.ensure(msgtype)
            except BagError as exc:
                print(f"warning: not recording {name}: {exc}", file=sys.stderr, flush=True)
                self.skipped.add(name)
                continue
            offers = [normalize_qos(i.qos_profile) for i in self.node.get_publishers_info_by_topic(name)]
            handle = self.writer.add_topic(name, msgtype, qos=offers or None)

            def callback(data, handle=handle, name=name):
                self.writer.write(handle, data, time.time_ns())
                self.counts[name] = self.counts.get(name, 0) + 1

            self.subscriptions[name] = self.node.create_subscription(
                cls, name, callback, compatible_qos(offers, self.args.depth), raw=True)
            print(f"Subscribed to {name} [{msgtype}] ({len(offers)} publishers)", flush=True)


def _record_until_stopped(recorder: _Recorder, ros, args) -> None:
    """Discover, record and split until a stop signal (ros.stop) or --max-duration."""
    start = time.monotonic()
    last_split = start
    last_discovery = 0.0
    while not ros.stop.requested:
        now = time.monotonic()
        if now - last_discovery >= 0.2:
            recorder.subscribe_new()
            last_discovery = now
        ros.spin_once(timeout_sec=0.05)
        if args.max_bag_duration and now - last_split >= args.max_bag_duration:
            recorder.writer.split()
            last_split = now
        if args.max_duration and now - start >= args.max_duration:
            break
    # drain what is already queued, then stop
    for _ in range(100):
        ros.spin_once(timeout_sec=0)


def cmd_record(args) -> int:
    from .writer import BagWriter

    if not args.topics and not args.all:
        return _error("give topics to record, or --all")
    if args.topics and args.all:
        return _error("give either topics or --all, not both")
    bad = [t for t in args.topics if not t.startswith("/")]
    if bad:
        return _error(f"topic names must be absolute: {', '.join(bad)}")
    try:
        check_ros_domain()  # before the bag directory is made
    except ValueError as exc:
        return _error(str(exc))
    output = Path(args.output or datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S"))
    try:
        writer = BagWriter(output, overwrite=args.overwrite,
                           custom_data={"recorded_by": "gargaml bag record"})
    except BagNotEmpty as exc:
        return _error(f"{exc}; --overwrite replaces it")
    except BagError as exc:
        return _error(str(exc))

    from gargaml_common.ros_session import RosSession

    with RosSession() as ros:   # Ctrl-C / SIGTERM / SIGHUP stop at the next turn: the bag is closed
        try:
            recorder = _Recorder(ros.create_node("gargaml_bag_recorder"), writer, args)
            print(f"Recording to {output} ({'all topics' if args.all else ', '.join(args.topics)}); "
                  f"Ctrl-C stops", flush=True)
            _record_until_stopped(recorder, ros, args)
        finally:
            writer.close()
    counts = recorder.counts
    print(f"Recorded {sum(counts.values())} messages on {len(counts)} topics to {output}"
          + "".join(f"\n  {k}: {v}" for k, v in sorted(counts.items())), flush=True)
    return 0


# --- play --------------------------------------------------------------------------------
class _Clock:
    """Publishes rosgraph_msgs/Clock on /clock with the bag time, `hz` times per wall second."""

    def __init__(self, node, hz: float) -> None:
        from rosgraph_msgs.msg import Clock

        self.pub = node.create_publisher(Clock, CLOCK_TOPIC, RELIABLE_10.to_rclpy())
        self.msg = Clock()
        self.period = 1.0 / hz
        self.next = 0.0  # wall time of the next tick

    def publish_due(self, now: float, bag_ns: int) -> None:
        if now >= self.next:
            self.msg.clock.sec, self.msg.clock.nanosec = divmod(bag_ns, 1_000_000_000)
            self.pub.publish(self.msg)
            self.next += self.period


def _wait_until(target: float, stop: StopSignals, clock: _Clock | None, bag_time) -> bool:
    """Sleep until wall time `target`, ticking the clock; False when a stop was requested."""
    while True:
        now = time.monotonic()
        if stop.requested:
            return False
        if now >= target:
            return True
        if clock is not None:
            clock.publish_due(now, bag_time(now))
        wake = target if clock is None else min(target, clock.next)
        time.sleep(max(0.0, min(wake - now, 0.05)))


def _play_once(bag, topics, pubs, clock: _Clock | None, args, stop: StopSignals) -> tuple[int, float]:
    """One pass over the bag with its timing; (messages played, seconds)."""
    first = bag.start_ns + int(args.start_offset * 1e9)
    wall0 = time.monotonic()
    if clock is not None:
        clock.next = wall0
    played = 0
    for topic, _type, ts, data in bag.messages(topics=topics, raw=True):
        if ts < first:
            continue
        if not _wait_until(wall0 + (ts - first) / 1e9 / args.rate, stop, clock,
                           lambda now: first + int((now - wall0) * args.rate * 1e9)):
            break
        if clock is not None:
            clock.publish_due(time.monotonic(), ts)
        pubs[topic].publish(data)
        played += 1
    return played, time.monotonic() - wall0


def _play(bag, topics, pubs, clock: _Clock | None, args, stop: StopSignals) -> tuple[int, float, bool]:
    """Play (looping if asked) until done or stopped; (played, seconds, interrupted)."""
    played, t_play = 0, 0.0
    if args.wait_for_subscribers:
        deadline = time.monotonic() + args.wait_for_subscribers
        while time.monotonic() < deadline and not stop.requested and \
                not all(p.get_subscription_count() > 0 for p in pubs.values()):
            time.sleep(0.02)
    while not stop.requested:
        if args.delay:
            time.sleep(args.delay)
        n, seconds = _play_once(bag, topics, pubs, clock, args, stop)
        played, t_play = played + n, t_play + seconds
        if not args.loop:
            break
    if not stop.requested:
        time.sleep(0.2)  # let the middleware deliver the last messages
    return played, t_play, stop.requested


def _stale_layouts(bag, topics) -> list[str]:
    """'topic: why' for each topic whose recorded definition lays its messages out otherwise than
    the installed type (play publishes the recorded bytes as they are)."""
    from .definitions import default_registry
    registry = default_registry()
    stale = []
    for t in topics:
        info = bag.topics[t]
        if info.schema_encoding == "ros2msg" and info.definition:
            why = registry.layout_mismatch(info.type, info.definition)
            if why:
                stale.append(f"topic {t}: {why}")
    return stale


def cmd_play(args) -> int:
    from .qos import to_rclpy_qos
    from .reader import open_bag

    try:
        check_ros_domain()
    except ValueError as exc:
        return _error(str(exc))
    try:
        bag = open_bag(args.bag)
    except BagError as exc:
        return _error(str(exc))
    if bag.damaged:
        print("warning: damaged bag, playing what could be recovered:\n  "
              + "\n  ".join(bag.problems), file=sys.stderr)
    topics = args.topics or sorted(bag.topics)
    unknown = [t for t in topics if t not in bag.topics]
    if unknown:
        return _error(f"{bag.path}: no topic {', '.join(unknown)} in the bag "
                      f"(topics: {', '.join(sorted(bag.topics)) or 'none'})")
    try:
        classes = {t: import_message_class(bag.topics[t].type) for t in topics}
    except BagError as exc:
        return _error(str(exc))
    if bag.message_count == 0:
        return _error(f"{bag.path}: the bag holds no messages")
    stale = _stale_layouts(bag, topics)
    if stale:
        return _error(f"{bag.path}: not played: " + "; ".join(stale) + ". Its bytes would not decode as the "
                      "installed types (this bag is from an older version of the messages). Leave those topics "
                      "out with --topics; `gargaml bag info` and `gargaml train --from-bag` read them with the "
                      "bag's own definitions")

    from gargaml_common.ros_session import RosSession

    with RosSession(executor=None) as ros:   # publishers only: nothing to spin
        node = ros.create_node("gargaml_bag_player")
        pubs = {t: node.create_publisher(classes[t], t, to_rclpy_qos(bag.topics[t].qos)) for t in topics}
        clock = _Clock(node, args.clock) if args.clock else None
        t_start = time.monotonic()
        try:
            played, t_play, interrupted = _play(bag, topics, pubs, clock, args, ros.stop)
        except BagError as exc:
            return _error(str(exc))
    print(f"Played {played} messages in {t_play:.3f} s of playback "
          f"({time.monotonic() - t_start:.2f} s in all)"
          + (" (interrupted)" if interrupted else ""), flush=True)
    return 130 if interrupted else 0

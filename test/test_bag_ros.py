"""`gargaml bag record` / `gargaml bag play` against a live ROS 2 graph (child processes)."""
from __future__ import annotations

import os
import queue
import re
import signal
import sys
import threading
import time
from pathlib import Path

import pytest

import gargaml_learner
from gargaml_learner.bag import BagWriter, open_bag
from gargaml_learner.bag.definitions import default_registry
from fetch_sim_node.interface import TRANSITION_TOPIC, TRANSITION_TYPE

pytestmark = pytest.mark.ros

STRING = "std_msgs/msg/String"


def child_env() -> dict:
    env = dict(os.environ)
    src = str(Path(gargaml_learner.__file__).resolve().parents[1])
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    env["PYTHONUNBUFFERED"] = "1"
    return env


class Lines:
    """Collects a child's stdout lines in a thread, so tests can wait with a timeout."""

    def __init__(self, proc) -> None:
        self.q: queue.Queue = queue.Queue()
        self.all: list[str] = []
        threading.Thread(target=self._pump, args=(proc,), daemon=True).start()

    def _pump(self, proc) -> None:
        for line in proc.stdout:
            self.q.put(line.rstrip("\n"))
        self.q.put(None)

    def wait_for(self, pattern: str, timeout: float) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = self.q.get(timeout=max(0.01, deadline - time.monotonic()))
            except queue.Empty:
                break
            if line is None:
                break
            self.all.append(line)
            if re.search(pattern, line):
                return line
        raise AssertionError(f"no line matching {pattern!r} within {timeout} s; got:\n"
                             + "\n".join(self.all[-30:]))

    def rest(self, timeout: float = 5.0) -> list[str]:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = self.q.get(timeout=0.1)
            except queue.Empty:
                continue
            if line is None:
                break
            self.all.append(line)
        return self.all


def gargaml(children, *args: str):
    return children.start([sys.executable, "-m", "gargaml_learner.cli", *args], env=child_env())


PUBLISHER = r"""
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from gargaml_msgs.msg import Transition
rclpy.init()
node = Node('bag_test_publisher')
chatter = node.create_publisher(String, '/chatter', QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT))
trans = node.create_publisher(Transition, '/gargaml/transition', 10)
n = [0]
def tick():
    s = String(); s.data = str(n[0]); chatter.publish(s)
    t = Transition(); t.step = n[0]; t.task = 'FetchReach'; t.observation = [1.0] * 10
    trans.publish(t)
    n[0] += 1
node.create_timer(0.01, tick)
print('PUBLISHING', flush=True)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
    pass
"""


def test_record_topics_until_sigint(tmp_path, children):
    out = tmp_path / "rec"
    pub = children.python("-c", PUBLISHER, env=child_env())
    Lines(pub).wait_for("PUBLISHING", 30)
    rec = gargaml(children, "bag", "record", "/chatter", TRANSITION_TOPIC, "-o", str(out))
    lines = Lines(rec)
    lines.wait_for("Subscribed to /", 30)
    lines.wait_for("Subscribed to /", 10)
    time.sleep(1.0)
    os.killpg(rec.pid, signal.SIGINT)
    assert rec.wait(timeout=20) == 0, "\n".join(lines.rest())
    assert any("Recorded" in line for line in lines.rest())

    bag = open_bag(out)
    assert not bag.damaged, bag.report()
    assert bag.topics["/chatter"].type == STRING
    assert bag.topics[TRANSITION_TOPIC].type == TRANSITION_TYPE
    assert bag.topics["/chatter"].message_count >= 20
    assert bag.topics[TRANSITION_TOPIC].message_count >= 20
    assert bag.topics["/chatter"].qos[0]["reliability"] == "best_effort"
    assert bag.topics[TRANSITION_TOPIC].qos[0]["reliability"] == "reliable"
    values = [int(m.message.data) for m in bag.messages(topics=["/chatter"])]
    assert values == sorted(values)
    steps = [m.message.step for m in bag.messages(topics=[TRANSITION_TOPIC])]
    assert steps == list(range(steps[0], steps[0] + len(steps)))  # reliable: nothing lost

    # an existing non-empty directory is refused (nothing overwritten)
    again = gargaml(children, "bag", "record", "/chatter", "-o", str(out))
    assert again.wait(timeout=30) == 1
    assert "not empty" in again.stdout.read()


SUBSCRIBER = r"""
import sys, time
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile
from std_msgs.msg import String
from gargaml_msgs.msg import Transition
from rosgraph_msgs.msg import Clock
want = int(sys.argv[1])
rclpy.init()
node = Node('bag_test_subscriber')
got = []
clocks = [0]
node.create_subscription(String, '/chatter', lambda m: got.append(('chatter', m.data)), QoSProfile(depth=1000))
node.create_subscription(Transition, '/gargaml/transition', lambda m: got.append(('transition', str(m.step))), QoSProfile(depth=1000))
node.create_subscription(Clock, '/clock', lambda m: clocks.__setitem__(0, clocks[0] + 1), QoSProfile(depth=1000))
print('READY', flush=True)
deadline = time.monotonic() + 60
while len(got) < want and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.1)
types = dict(node.get_topic_names_and_types())
for kind, value in got:
    print('GOT', kind, value, flush=True)
print('TYPES', types.get('/chatter'), types.get('/gargaml/transition'), flush=True)
print('CLOCKS', clocks[0], flush=True)
print('DONE', len(got), flush=True)
"""


def _play_bag(path: Path, n_chatter=30, n_trans=10, spacing_ns=20_000_000) -> None:
    reg = default_registry()
    reg.ensure(TRANSITION_TYPE)
    S = reg.typestore.types[STRING]
    T = reg.typestore.types[TRANSITION_TYPE]
    H = reg.typestore.types["std_msgs/msg/Header"]
    Tm = reg.typestore.types["builtin_interfaces/msg/Time"]
    import numpy as np

    w = BagWriter(path)
    c = w.add_topic("/chatter", STRING)
    t = w.add_topic(TRANSITION_TOPIC, TRANSITION_TYPE)
    ts = 1_000_000_000_000
    k = 0
    for i in range(n_chatter):
        w.write(c, S(data=str(i)), ts)
        ts += spacing_ns
        if i % (n_chatter // n_trans) == 0 and k < n_trans:
            f = np.zeros(3, np.float32)
            w.write(t, T(header=H(stamp=Tm(sec=0, nanosec=0), frame_id=""), run_id="r", task="FetchReach",
                         env_index=0, episode=0, step=k, observation=np.zeros(10, np.float32),
                         achieved_goal=f, desired_goal=f, action=np.zeros(4, np.float32), reward=0.0,
                         next_observation=np.zeros(10, np.float32), next_achieved_goal=f,
                         success=False, done=False, is_eval=False), ts)
            k += 1
        if i == n_chatter // 2:
            w.split()
    w.close()


def test_play_in_order_with_types_and_clock(tmp_path, children):
    bag = tmp_path / "play"
    _play_bag(bag)
    sub = children.python("-c", SUBSCRIBER, "40", env=child_env())
    sub_lines = Lines(sub)
    sub_lines.wait_for("READY", 30)
    play = gargaml(children, "bag", "play", str(bag), "--clock", "50", "--wait-for-subscribers", "20")
    play_lines = Lines(play)
    assert play.wait(timeout=60) == 0, "\n".join(play_lines.rest())
    assert sub.wait(timeout=60) == 0
    lines = sub_lines.rest()
    got = [line.split()[1:] for line in lines if line.startswith("GOT ")]
    chatter = [v for k, v in got if k == "chatter"]
    trans = [v for k, v in got if k == "transition"]
    assert chatter == [str(i) for i in range(30)]
    assert trans == [str(i) for i in range(10)]
    # (the order across topics at the receiver is up to its executor, so only per topic)
    types = next(line for line in lines if line.startswith("TYPES"))
    assert "std_msgs/msg/String" in types and "gargaml_msgs/msg/Transition" in types
    clocks = int(next(line for line in lines if line.startswith("CLOCKS")).split()[1])
    assert clocks >= 5  # ~0.6 s of playback at 50 Hz

    # bad input: clear error, non-zero exit
    bad = gargaml(children, "bag", "play", str(bag), "--topics", "/nope")
    assert bad.wait(timeout=30) == 1 and "no topic /nope" in bad.stdout.read()


def test_play_refuses_a_topic_recorded_with_an_older_message_layout(tmp_path, children):
    """A bag recorded before ObservationArray gained `error`: its bytes are not published as the
    installed type (a subscriber would misread them); one clear line, and --topics plays the rest."""
    from mcap.writer import Writer
    obs_type = "gargaml_msgs/msg/ObservationArray"
    text = default_registry().definition(obs_type)[1]
    old = "\n".join(line for line in text.splitlines() if not line.startswith("uint8 error "))
    bag = tmp_path / "old" / "old_0.mcap"
    bag.parent.mkdir()
    with open(bag, "wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="test")
        obs = w.register_channel("/sim/observation_batch", "cdr", w.register_schema(obs_type, "ros2msg", old.encode()))
        chat = w.register_channel("/chatter", "cdr", w.register_schema(STRING, "ros2msg", b"string data"))
        w.add_message(obs, 1, b"\x00\x01\x00\x00" + bytes(64), 1)
        w.add_message(chat, 2, b"\x00\x01\x00\x00\x03\x00\x00\x00hi\x00", 2)
        w.finish()
    proc = gargaml(children, "bag", "play", str(bag.parent))
    out = proc.communicate(timeout=60)[0]
    assert proc.returncode == 1, out
    assert "topic /sim/observation_batch: gargaml_msgs/msg/ObservationArray was recorded with another layout " \
           "(fields only installed: error)" in out and "--topics" in out and "Traceback" not in out
    assert _play(children, bag.parent, "--topics", "/chatter")[0] == 1


def _play(children, bag: Path, *args: str) -> tuple[int, float]:
    proc = gargaml(children, "bag", "play", str(bag), *args)
    out = proc.communicate(timeout=60)[0]
    assert proc.returncode == 0, out
    m = re.search(r"Played (\d+) messages in ([0-9.]+) s of playback", out)
    return int(m.group(1)), float(m.group(2))


def _playback_seconds(children, bag: Path, rate: str) -> float:
    return _play(children, bag, "--rate", rate)[1]


def test_play_rate_two_takes_half_the_time(tmp_path, children):
    bag = tmp_path / "rate"
    _play_bag(bag, n_chatter=21, n_trans=3, spacing_ns=60_000_000)  # 1.2 s of recording
    t1 = _playback_seconds(children, bag, "1")
    t2 = _playback_seconds(children, bag, "2")
    assert 1.1 < t1 < 2.0, t1
    assert 0.35 < t2 / t1 < 0.7, (t1, t2)


def test_play_start_offset_and_loop(tmp_path, children):
    bag = tmp_path / "offset"
    _play_bag(bag, n_chatter=20, n_trans=2, spacing_ns=50_000_000)  # 0.95 s, 22 messages
    stamps = [m.timestamp for m in open_bag(bag).messages(raw=True)]
    start = stamps[0]
    n, t = _play(children, bag, "--start-offset", "0.5", "--rate", "4")
    assert n == sum(1 for s in stamps if s >= start + 500_000_000)
    # stopped once a subscriber has had more than one pass (a fixed sleep raced the player's start-up
    # under load: CI once stopped it before its first message)
    want = len(stamps) + 8
    sub = children.python("-c", SUBSCRIBER, str(want), env=child_env())
    sub_lines = Lines(sub)
    sub_lines.wait_for("READY", 30)
    loop = gargaml(children, "bag", "play", str(bag), "--loop", "--rate", "4")
    done = sub_lines.wait_for(r"^DONE \d+", 90)
    assert int(done.split()[1]) >= want, "\n".join(sub_lines.all[-5:])
    os.killpg(loop.pid, signal.SIGINT)
    out = loop.communicate(timeout=30)[0]
    assert loop.returncode == 130, out
    played = int(re.search(r"Played (\d+) messages", out).group(1))
    assert played >= want > len(stamps)  # went round at least once

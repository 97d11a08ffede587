"""`gargaml train` over ROS end to end: run directory, bag contents, replay, offline training."""
from __future__ import annotations

import json
import math
import re
import threading
import time
from collections import Counter
from pathlib import Path

import pytest
import yaml

from fetch_sim_node.interface import (EPISODE_TOPIC, EPISODE_TYPE, STATUS_TOPIC, STATUS_TYPE,
                                        TRANSITION_TOPIC, TRANSITION_TYPE)

from train_support import (TINY, child_env, descendants, gargaml_argv, metrics_rows, run_gargaml,  # noqa: F401
                                sim_pids, trained, unique_ns, _cmdline)

pytestmark = pytest.mark.ros

COMMAND_BATCH = "gargaml_msgs/msg/GripperCommandArray"
OBSERVATION_BATCH = "gargaml_msgs/msg/ObservationArray"


def _rosidl_hash(msgtype: str) -> str:
    """The type hash rosidl generated for the installed interface (share/<pkg>/msg/<T>.json)."""
    from ament_index_python.packages import get_package_share_directory
    pkg, _, name = msgtype.split("/")
    data = json.loads((Path(get_package_share_directory(pkg)) / "msg" / f"{name}.json").read_text())
    return next(h["hash_string"] for h in data["type_hashes"] if h["type_name"] == msgtype)


def _eval_episodes_per_epoch(cfg: dict) -> int:
    n, envs = int(cfg["eval_episodes"]), int(cfg["num_envs"])
    return math.ceil(n / envs) * envs


# --------------------------------------------------------------------------------------- end to end
def test_train_end_to_end_run_dir_and_bag(trained):
    from gargaml_learner.core import load_checkpoint
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    res, run_dir, bag_dir, ns = trained.result, trained.run_dir, trained.bag_dir, trained.namespace
    assert "Traceback" not in res.out
    assert f"[train] simulators: {ns} (started as child processes)" in res.out
    assert trained.leftover_sims == [], "a simulator outlived its training run"

    # run directory: config, one metrics row per epoch, a checkpoint at the last epoch
    cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert cfg["epochs"] == trained.epochs and cfg["seed"] == 7 and cfg["algorithm"] == "sac_her"
    rows = metrics_rows(run_dir)
    assert [int(r["epoch"]) for r in rows] == list(range(1, trained.epochs + 1))
    last = rows[-1]
    env_steps, train_episodes = int(last["env_steps"]), int(last["episodes"])
    assert env_steps == trained.epochs * 4 * 50 and train_episodes == trained.epochs * 4
    for r in rows:
        assert math.isfinite(float(r["critic_loss"])) and math.isfinite(float(r["actor_loss"]))
    state = load_checkpoint(run_dir / "checkpoints" / "last.pt")
    assert state["trainer"]["epoch"] == trained.epochs and state["trainer"]["env_steps"] == env_steps
    run_info = yaml.safe_load((run_dir / "run.yaml").read_text())
    assert run_info["namespaces"] == [ns] and Path(run_info["bag_dir"]) == bag_dir.resolve()

    # metadata.yaml: rosbag2 v9, MCAP, every file listed, counts adding up, topics with QoS + hashes
    meta = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    files = sorted((p.name for p in bag_dir.glob("*.mcap")), key=lambda n: int(n.rsplit("_", 1)[1][:-5]))
    assert files == [f"e2e_{k}.mcap" for k in range(trained.epochs)]  # one file per epoch
    assert meta["relative_file_paths"] == files == [f["path"] for f in meta["files"]]
    assert meta["message_count"] == sum(f["message_count"] for f in meta["files"]) > 0
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert meta["message_count"] == sum(t["message_count"] for t in topics.values())
    expected_types = {TRANSITION_TOPIC: TRANSITION_TYPE, EPISODE_TOPIC: EPISODE_TYPE, STATUS_TOPIC: STATUS_TYPE,
                      f"{ns}/command_batch": COMMAND_BATCH, f"{ns}/observation_batch": OBSERVATION_BATCH}
    assert {k: t["topic_metadata"]["type"] for k, t in topics.items()} == expected_types
    for name, t in topics.items():
        tm = t["topic_metadata"]
        assert tm["serialization_format"] == "cdr"
        assert tm["type_description_hash"] == _rosidl_hash(tm["type"]), name
        (qos,) = tm["offered_qos_profiles"]
        assert qos["reliability"] == "reliable" and qos["history"] == "keep_last" and qos["depth"] >= 1
    assert topics[STATUS_TOPIC]["topic_metadata"]["offered_qos_profiles"][0]["durability"] == "transient_local"
    assert meta["custom_data"]["run_id"] == "e2e" and meta["custom_data"]["algorithm"] == "sac_her"

    # the bag's counts match the metrics
    eval_eps = _eval_episodes_per_epoch(cfg) * trained.epochs
    with AnyReader([bag_dir]) as reader:
        assert reader.message_count == meta["message_count"]
        counts, train_tr, eval_tr, phases, states = Counter(), 0, 0, Counter(), []
        for conn, _stamp, raw in reader.messages():
            counts[conn.topic] += 1
            assert conn.msgtype == expected_types[conn.topic]
            if conn.topic == TRANSITION_TOPIC:
                msg = reader.deserialize(raw, conn.msgtype)
                if msg.is_eval:
                    eval_tr += 1
                else:
                    train_tr += 1
                assert msg.run_id == "e2e" and msg.task == "FetchReach" and len(msg.observation) == 10
            elif conn.topic == EPISODE_TOPIC:
                phases[reader.deserialize(raw, conn.msgtype).phase] += 1
            elif conn.topic == STATUS_TOPIC:
                states.append(reader.deserialize(raw, conn.msgtype).state)
    assert dict(counts) == {k: t["message_count"] for k, t in topics.items()}
    assert train_tr == env_steps
    assert eval_tr == eval_eps * 50
    assert counts[EPISODE_TOPIC] == train_episodes + eval_eps
    assert phases == Counter({"train": train_episodes, "eval": eval_eps})
    assert states == ["training"] * (trained.epochs - 1) + ["finished"]
    # every env step is one command and one reply (plus resets / queries)
    assert counts[f"{ns}/command_batch"] == counts[f"{ns}/observation_batch"] >= (train_tr + eval_tr) // 2

    # the mcap reader with the mcap_ros2 decoder, file by file (embedded schemas only)
    listed = {f["path"]: f["message_count"] for f in meta["files"]}
    for name in files:
        per_topic = Counter()
        train_in_file = 0
        with open(bag_dir / name, "rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            assert reader.get_header().profile == "ros2"
            for schema, channel, _message, decoded in reader.iter_decoded_messages():
                assert schema.name == expected_types[channel.topic]
                per_topic[channel.topic] += 1
                if channel.topic == TRANSITION_TOPIC and not decoded.is_eval:
                    train_in_file += 1
        assert sum(per_topic.values()) == listed[name]
        assert per_topic[STATUS_TOPIC] == 1  # the file closes right after the epoch's status
        assert train_in_file == env_steps // trained.epochs  # exactly one epoch's experience


# --------------------------------------------------------------------------------------- replay
SUBSCRIBER = r"""
import hashlib, json, sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from gargaml_learner.bag.cli import import_message_class
topics = json.loads(sys.argv[1]); want = int(sys.argv[2])
rclpy.init()
node = rclpy.create_node('train_replay_subscriber')
got = {t: [] for t in topics}
last = [time.monotonic()]
from rclpy.serialization import deserialize_message
classes = {n: import_message_class(t) for n, t in topics.items()}
def cb(topic):
    def f(data):  # CDR padding bytes are not deterministic: compare the decoded content
        got[topic].append(hashlib.sha1(repr(deserialize_message(data, classes[topic])).encode()).hexdigest())
        last[0] = time.monotonic()
    return f
qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
subs = [node.create_subscription(import_message_class(t), n, cb(n), qos, raw=True) for n, t in topics.items()]
print('READY', flush=True)
deadline = time.monotonic() + 90
while sum(map(len, got.values())) < want and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.1)
types = {n: ts for n, ts in node.get_topic_names_and_types() if n in topics}
print('RESULT ' + json.dumps({'got': got, 'types': types}), flush=True)
"""


def test_bag_play_of_training_bag_in_order_and_rate(trained, tmp_path, children):
    import hashlib

    from rclpy.serialization import deserialize_message

    from gargaml_learner.bag.cli import import_message_class
    from gargaml_learner.bag.reader import open_bag

    bag = open_bag(trained.bag_dir)
    assert not bag.damaged
    topics = {name: t.type for name, t in bag.topics.items()}
    expected = {name: [] for name in topics}
    classes = {name: import_message_class(t) for name, t in topics.items()}
    for topic, _type, _ts, data in bag.messages(raw=True):
        msg = deserialize_message(bytes(data), classes[topic])
        expected[topic].append(hashlib.sha1(repr(msg).encode()).hexdigest())
    total = sum(map(len, expected.values()))
    duration = bag.duration_ns / 1e9

    sub = children.python("-c", SUBSCRIBER, json.dumps(topics), str(total), env=child_env(), cwd=tmp_path)
    ready = sub.stdout.readline()
    assert ready.strip() == "READY", ready
    play = children.start(gargaml_argv("bag", "play", str(trained.bag_dir), "--wait-for-subscribers", "30"),
                          env=child_env(), cwd=tmp_path)
    out = play.communicate(timeout=120)[0]
    assert play.returncode == 0, out
    t1 = float(re.search(r"Played (\d+) messages in ([0-9.]+) s of playback", out).group(2))
    sub_out = sub.communicate(timeout=120)[0]
    result = json.loads(next(line for line in sub_out.splitlines() if line.startswith("RESULT "))[7:])
    for name in topics:  # every message, in the recorded order, with its content, per topic
        assert result["got"][name] == expected[name], (name, len(result["got"][name]), len(expected[name]))
    assert {n: ts for n, ts in result["types"].items()} == {n: [t] for n, t in topics.items()}

    fast = children.start(gargaml_argv("bag", "play", str(trained.bag_dir), "--rate", "2"),
                          env=child_env(), cwd=tmp_path)
    out2 = fast.communicate(timeout=120)[0]
    assert fast.returncode == 0, out2
    played, t2 = re.search(r"Played (\d+) messages in ([0-9.]+) s of playback", out2).groups()
    assert int(played) == total
    assert 0.8 * duration < t1 < 1.5 * duration + 1.0, (t1, duration)
    assert 0.35 < float(t2) / t1 < 0.7, (t1, t2)


# --------------------------------------------------------------------------------------- offline
GRAPH_WATCHER = r"""
import os, sys, time
import rclpy
rclpy.init()
node = rclpy.create_node('train_graph_watcher')
seen = set()
print('READY', flush=True)
end = time.monotonic() + 120
while time.monotonic() < end and not os.path.exists(sys.argv[1]):
    rclpy.spin_once(node, timeout_sec=0.1)
    seen.update(f"{ns.rstrip('/')}/{n}" for n, ns in node.get_node_names_and_namespaces())
print('NODES ' + ' '.join(sorted(seen)), flush=True)
"""


def test_train_from_bag_offline_without_simulator(trained, tmp_path, children):
    ns = unique_ns("offline")
    stop_file = tmp_path / "stop-watcher"
    watcher = children.python("-c", GRAPH_WATCHER, str(stop_file), env=child_env(), cwd=tmp_path)
    assert watcher.stdout.readline().strip() == "READY"
    sims_seen: list[list[str]] = []

    def watch(proc):
        for pid in descendants(proc.pid):
            cmd = _cmdline(pid)
            if any("fetch_sim_node" in a for a in cmd):
                sims_seen.append(cmd)

    res = run_gargaml("train", "--from-bag", str(trained.bag_dir), "--epochs", "2", "--run-dir", "runs/off",
                      "--sim-namespace", ns, *TINY, cwd=tmp_path, namespace=ns, watch=watch)
    assert res.rc == 0, res.out
    assert "Traceback" not in res.out and "[train] simulators:" not in res.out
    m = re.search(r"offline data: (\d+) episodes", res.out)
    assert m and int(m.group(1)) == trained.epochs * 4  # the bag's training episodes (eval ones left out)
    assert sims_seen == [] and sim_pids(ns) == []
    run_dir = tmp_path / "runs" / "off"
    rows = metrics_rows(run_dir)
    assert [int(r["epoch"]) for r in rows] == [1, 2]
    for r in rows:
        assert int(r["env_steps"]) == 0 and int(r["grad_updates"]) > 0
        assert math.isfinite(float(r["critic_loss"])) and math.isfinite(float(r["actor_loss"]))
    assert (run_dir / "checkpoints" / "last.pt").is_file() and (run_dir / "config.yaml").is_file()
    assert not list(run_dir.glob("sim*.log"))
    assert yaml.safe_load((run_dir / "run.yaml").read_text())["ros"] is False
    assert not (tmp_path / "bags").exists()  # offline runs record nothing
    # the ROS graph never had a simulator node (nor any node) under the run's namespace
    stop_file.touch()
    nodes = next(line for line in watcher.communicate(timeout=60)[0].splitlines() if line.startswith("NODES"))
    assert not any(n.startswith(ns + "/") for n in nodes.split()[1:]), nodes


def test_in_process_run_learns_exactly_as_over_ros(trained, tmp_path):
    """The same config and seed with --in-process (no ROS): the same metrics, every column but
    wall time (the simulator behind ROS is the same simulation, re-seeded the same way)."""
    res = run_gargaml("train", "--in-process", "--no-bag", "--epochs", str(trained.epochs), "--seed", "7",
                      "--run-dir", "runs/e2e", *TINY, cwd=tmp_path)
    assert res.rc == 0, res.out
    assert "[train] simulators:" not in res.out
    strip = [{k: v for k, v in r.items() if k != "wall_time_s"} for r in metrics_rows(tmp_path / "runs" / "e2e")]
    ref = [{k: v for k, v in r.items() if k != "wall_time_s"} for r in metrics_rows(trained.run_dir)]
    assert strip == ref

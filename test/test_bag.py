"""Bag writer/reader/recovery/transitions (no ROS graph needed)."""
from __future__ import annotations

import json
import os
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

import gargaml_learner
from gargaml_learner.bag import BagError, BagWriter, open_bag
from gargaml_learner.bag.definitions import default_registry, find_interface_file
from fetch_sim_node.interface import TRANSITION_TOPIC, TRANSITION_TYPE
from gargaml_learner.bag.transitions import Episode, episode_to_transitions, read_transitions
from yaml_bomb import alias_bomb

STRING = "std_msgs/msg/String"


def child_env() -> dict:
    env = dict(os.environ)
    src = str(Path(gargaml_learner.__file__).resolve().parents[1])
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    return env


def string_type():
    return default_registry().typestore.types[STRING]


def write_strings(directory, files=3, per_file=100, chunk_size=4096, **kw):
    S = string_type()
    w = BagWriter(directory, chunk_size=chunk_size, **kw)
    t = w.add_topic("/chatter", STRING)
    n = 0
    for _ in range(files):
        for _ in range(per_file):
            w.write(t, S(data=f"msg {n}"), 1_000_000_000 + n * 1000)
            n += 1
        w.split()
    return w, t, n


def random_episode(rng, task="FetchPush", env_index=0, episode=0, T=50, obs_dim=25,
                   run_id="run", is_eval=False) -> Episode:
    return Episode(
        run_id=run_id, task=task, env_index=env_index, episode=episode, is_eval=is_eval,
        obs=rng.standard_normal((T + 1, obs_dim)).astype(np.float32),
        achieved_goal=rng.standard_normal((T + 1, 3)).astype(np.float32),
        desired_goal=rng.standard_normal(3).astype(np.float32),
        actions=rng.uniform(-1, 1, (T, 4)).astype(np.float32),
        rewards=rng.integers(0, 2, T).astype(np.float32),
        successes=rng.integers(0, 2, T).astype(bool))


# --------------------------------------------------------------------------------------------
def test_round_trip_rosbags_mcap_and_metadata(tmp_path):
    from gargaml_msgs.msg import Transition as RclpyTransition
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from rosbags.highlevel import AnyReader

    bag = tmp_path / "run"
    S = string_type()
    w = BagWriter(bag, custom_data={"run_id": "r42"})
    tt = w.add_topic(TRANSITION_TOPIC, TRANSITION_TYPE,
                     qos=QoSProfile(depth=7, reliability=ReliabilityPolicy.BEST_EFFORT))
    st = w.add_topic("/chatter", STRING)
    assert w.add_topic("/chatter", STRING) is st
    with pytest.raises(BagError):
        w.add_topic("/chatter", "std_msgs/msg/Int32")
    expected = []  # (topic, ts, step-or-text)
    ts = 1_700_000_000_000_000_000
    for f in range(3):
        for i in range(40):
            m = RclpyTransition()
            m.run_id, m.task, m.step, m.episode = "r42", "FetchReach", i, f
            m.observation = [float(i)] * 10
            m.next_observation = [float(i + 1)] * 10
            if i % 2:
                w.write(tt, serialize_message(m), ts)  # pre-serialised bytes
            else:
                w.write(tt, m, ts)  # rclpy object
            expected.append((TRANSITION_TOPIC, ts, i))
            ts += 1_000_000
            if i % 10 == 0:
                w.write(st, S(data=f"f{f} i{i}"), ts)  # rosbags object
                expected.append(("/chatter", ts, f"f{f} i{i}"))
                ts += 1_000_000
        assert w.split() == f + 1
    w.close()

    files = sorted(p.name for p in bag.glob("*.mcap"))
    assert files == ["run_0.mcap", "run_1.mcap", "run_2.mcap"]

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert list(meta) == ["version", "storage_identifier", "duration", "starting_time",
                          "message_count", "topics_with_message_count", "compression_format",
                          "compression_mode", "relative_file_paths", "files", "custom_data",
                          "ros_distro"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["ros_distro"] == "jazzy" and meta["custom_data"].pop("run_id") == "r42"
    assert list(meta["custom_data"]) == ["recording_id"]  # made by the writer: one per recording
    assert meta["compression_format"] == "" and meta["compression_mode"] == ""
    assert meta["relative_file_paths"] == files == [f["path"] for f in meta["files"]]
    assert meta["message_count"] == len(expected) == sum(f["message_count"] for f in meta["files"])
    assert meta["starting_time"]["nanoseconds_since_epoch"] == expected[0][1]
    assert meta["duration"]["nanoseconds"] == expected[-1][1] - expected[0][1]
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    tmeta = topics[TRANSITION_TOPIC]["topic_metadata"]
    assert topics[TRANSITION_TOPIC]["message_count"] == 120
    assert topics["/chatter"]["message_count"] == 12
    assert tmeta["type"] == TRANSITION_TYPE and tmeta["serialization_format"] == "cdr"
    qos = tmeta["offered_qos_profiles"]
    assert qos[0]["reliability"] == "best_effort" and qos[0]["history"] == "keep_last"
    assert qos[0]["depth"] == 7 and qos[0]["durability"] == "volatile"
    hashes = json.loads(find_interface_file("gargaml_msgs", "msg", "Transition", ".json").read_text())
    rosidl_hash = next(h["hash_string"] for h in hashes["type_hashes"] if h["type_name"] == TRANSITION_TYPE)
    assert tmeta["type_description_hash"] == rosidl_hash
    assert topics["/chatter"]["topic_metadata"]["type_description_hash"].startswith("RIHS01_")

    # rosbags AnyReader over the directory: counts, order, types, decoded values
    with AnyReader([bag]) as reader:
        assert reader.message_count == len(expected)
        got = []
        for conn, stamp, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            assert conn.msgtype == (TRANSITION_TYPE if conn.topic == TRANSITION_TOPIC else STRING)
            got.append((conn.topic, stamp, msg.step if conn.topic == TRANSITION_TOPIC else msg.data))
        assert got == expected
    for f in meta["files"]:  # and each .mcap file on its own
        with AnyReader([bag / f["path"]]) as reader:
            assert reader.message_count == f["message_count"]
            assert sum(1 for _ in reader.messages()) == f["message_count"]

    # the mcap reader with the mcap_ros2 decoder, file by file, uses only embedded schemas
    got = []
    for name in files:
        with open(bag / name, "rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            header = reader.get_header()
            assert header.profile == "ros2"
            summary = reader.get_summary()
            assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
            for ch in summary.channels.values():
                assert ch.message_encoding == "cdr"
                assert "offered_qos_profiles" in ch.metadata and ch.metadata["topic_type_hash"].startswith("RIHS01_")
            schemas = {s.name: s for s in summary.schemas.values()}
            assert schemas[TRANSITION_TYPE].encoding == "ros2msg"
            text = schemas[TRANSITION_TYPE].data.decode()
            assert "\n" + "=" * 80 + "\nMSG: std_msgs/Header\n" in text
            assert "\nMSG: builtin_interfaces/Time\n" in text
            meta_rec = {m.name: m.metadata for m in reader.iter_metadata()}
            assert "serialized_metadata" in meta_rec["rosbag2"]
            for _schema, channel, message, decoded in reader.iter_decoded_messages():
                got.append((channel.topic, message.log_time,
                            decoded.step if channel.topic == TRANSITION_TOPIC else decoded.data))
    assert got == expected

    # our reader
    b = open_bag(bag)
    assert not b.damaged and b.message_count == len(expected)
    assert [(m.topic, m.timestamp) for m in b.messages()] == [(t, s) for t, s, _ in expected]
    raw = next(iter(b.messages(topics=[TRANSITION_TOPIC], raw=True)))
    assert isinstance(raw.message, bytes) and raw.type == TRANSITION_TYPE
    assert "bag is complete" in b.report()


def test_layout_mismatch_ignores_comments_and_names_the_changed_fields():
    """A bag's definition differing only in comments plays; one without a field names it."""
    reg = default_registry()
    typ = "gargaml_msgs/msg/ObservationArray"
    text = reg.definition(typ)[1]
    without_comments = "\n".join(line.split("#")[0].rstrip() for line in text.splitlines())
    assert without_comments != text and reg.layout_mismatch(typ, without_comments) is None
    before_error_codes = "\n".join(line for line in text.splitlines() if not line.startswith("uint8 error "))
    why = reg.layout_mismatch(typ, before_error_codes)
    assert why.startswith(typ) and "fields only installed: error" in why
    retyped = text.replace("uint32 num_envs", "uint16 num_envs", 1)
    assert "fields of another type: num_envs" in reg.layout_mismatch(typ, retyped)
    nested = text.replace("string frame_id", "string frame", 1)   # in std_msgs/Header, held by the type
    assert reg.layout_mismatch(typ, nested).startswith("std_msgs/msg/Header")
    assert reg.layout_mismatch(typ, "this is not ) a definition [") is not None   # never "matches"


def test_definition_embedded_like_rosbag2():
    reg = default_registry()
    enc, text = reg.definition(TRANSITION_TYPE)
    own = find_interface_file("gargaml_msgs", "msg", "Transition").read_text()
    assert enc == "ros2msg" and text.startswith(own)
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(text, TRANSITION_TYPE))
    assert store.hash_rihs01(TRANSITION_TYPE) == reg.rihs01(TRANSITION_TYPE)


def test_writer_refuses_existing_bag(tmp_path):
    write_strings(tmp_path / "b", files=1)[0].close()
    with pytest.raises(BagError, match="not empty"):
        BagWriter(tmp_path / "b")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "results.csv").write_text("x")
    with pytest.raises(BagError):
        BagWriter(tmp_path / "other", overwrite=True)
    assert (tmp_path / "other" / "results.csv").exists()
    w = BagWriter(tmp_path / "b", overwrite=True)
    w.close()
    assert not list((tmp_path / "b").glob("*.mcap"))
    with pytest.raises(BagError, match="unknown message type"):
        BagWriter(tmp_path / "c").add_topic("/x", "nosuch_msgs/msg/Thing")


CHILD_WRITER = r"""
import sys, time
from gargaml_learner.bag import BagWriter
from gargaml_learner.bag.definitions import default_registry
S = default_registry().typestore.types['std_msgs/msg/String']
w = BagWriter(sys.argv[1], chunk_size=2048)
t = w.add_topic('/chatter', 'std_msgs/msg/String')
n = 0
for f in range(3):
    for i in range(300):
        w.write(t, S(data='msg %d' % n), 1_000_000_000 + n); n += 1
    w.split()
print('PARTIAL', flush=True)
while True:
    w.write(t, S(data='msg %d' % n), 1_000_000_000 + n); n += 1
    if n % 200 == 0:
        time.sleep(0.002)
"""


def _killed_bag(tmp_path, children) -> Path:
    bag = tmp_path / "killed"
    proc = children.start([sys.executable, "-c", CHILD_WRITER, str(bag)], env=child_env())
    assert proc.stdout.readline().strip() == "PARTIAL"
    partial = bag / "killed_3.mcap"
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and (not partial.exists() or partial.stat().st_size < 30_000):
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL
    return bag


def _check_prefix(messages) -> int:
    texts = [m.message.data for m in messages]
    assert texts == [f"msg {i}" for i in range(len(texts))]
    return len(texts)


def test_sigkill_mid_file_recovers_complete_files_and_chunks(tmp_path, children):
    from gargaml_learner.cli import main

    bag = _killed_bag(tmp_path, children)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == ["killed_0.mcap", "killed_1.mcap", "killed_2.mcap"]
    assert meta["message_count"] == 900
    b = open_bag(bag)
    assert b.damaged
    partial = [f for f in b.files if f.status == "truncated"]
    assert [f.path.name for f in partial] == ["killed_3.mcap"]
    assert not partial[0].listed and partial[0].message_count > 0 and partial[0].chunks > 0
    assert partial[0].truncated_at <= partial[0].size
    n = _check_prefix(list(b.messages()))
    assert n == 900 + partial[0].message_count
    report = b.report()
    assert "TRUNCATED" in report and "killed_3.mcap" in report and "DAMAGED" in report
    # the CLI reports it too (exit 0: readable; --strict: 3)
    assert main(["bag", "info", str(bag)]) == 0
    assert main(["bag", "info", "--strict", str(bag)]) == 3

    # cut the partial file in the middle (inside a chunk): everything before that chunk survives
    cut = bag / "killed_3.mcap"
    data = cut.read_bytes()
    cut.write_bytes(data[: partial[0].truncated_at // 2])
    b2 = open_bag(bag)
    p2 = next(f for f in b2.files if f.status == "truncated")
    assert "cut off" in p2.problem
    assert 0 < p2.message_count < partial[0].message_count
    assert _check_prefix(list(b2.messages())) == 900 + p2.message_count


def test_repair_after_kill_and_missing_metadata(tmp_path, children):
    from rosbags.highlevel import AnyReader

    from gargaml_learner.bag.repair import repair

    bag = _killed_bag(tmp_path, children)
    recovered = open_bag(bag).message_count
    result = repair(bag)
    assert result.rewritten == ["killed_3.mcap"] and result.set_aside == ["killed_3.mcap.damaged"]
    assert result.message_count == recovered
    b = open_bag(bag)
    assert not b.damaged and len(b.files) == 4
    with AnyReader([bag]) as reader:  # a healthy rosbag2 directory again
        assert reader.message_count == recovered
        assert sum(1 for _ in reader.messages()) == recovered
    # no metadata.yaml at all: recovered from the files, repair writes it again
    (bag / "metadata.yaml").unlink()
    b = open_bag(bag)
    assert b.damaged and b.message_count == recovered and "metadata.yaml missing" in b.report()
    repair(bag)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == recovered and len(meta["files"]) == 4
    # a listed file deleted: reported, repair drops it from metadata.yaml
    (bag / "killed_1.mcap").unlink()
    b = open_bag(bag)
    assert any(f.status == "missing" for f in b.files) and b.message_count == recovered - 300
    r = repair(bag)
    assert r.dropped_missing == ["killed_1.mcap"]
    assert open_bag(bag).message_count == recovered - 300 and not open_bag(bag).damaged


def test_open_for_resume_keeps_first_files_and_continues(tmp_path):
    S = string_type()
    bag = tmp_path / "res"
    w, t, n = write_strings(bag, files=3, per_file=50)
    for i in range(30):  # partial 4th file of the "killed" run
        w.write(t, S(data=f"lost {i}"), 2_000_000_000 + i)
    w.abort()
    assert sorted(p.name for p in bag.glob("*.mcap"))[-1] == "res_3.mcap"
    with pytest.raises(BagError, match="missing"):
        BagWriter.open_for_resume(bag, keep_files=5)
    with pytest.raises(BagError, match="incomplete"):
        BagWriter.open_for_resume(bag, keep_files=4)
    # the checkpoint was taken after 2 files: keep those, drop res_2 and the partial res_3
    w = BagWriter.open_for_resume(bag, keep_files=2)
    assert sorted(p.name for p in bag.glob("*.mcap")) == ["res_0.mcap", "res_1.mcap"]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == 100 and meta["relative_file_paths"] == ["res_0.mcap", "res_1.mcap"]
    t = w.add_topic("/chatter", STRING)  # re-registering is fine
    for i in range(100, 160):
        w.write(t, S(data=f"msg {i}"), 1_000_000_000 + i * 1000)
        if i == 129:
            assert w.split() == 3
    w.close()
    b = open_bag(bag)
    assert not b.damaged
    assert [f.path.name for f in b.files] == [f"res_{i}.mcap" for i in range(4)]
    assert _check_prefix(list(b.messages())) == 160


def test_foreign_types_and_garbage_give_bag_errors(tmp_path):
    from mcap.writer import Writer

    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(os.urandom(1000))
    with pytest.raises(BagError, match="garbage.mcap.*not an MCAP file"):
        open_bag(garbage)
    d = tmp_path / "gdir"
    d.mkdir()
    (d / "gdir_0.mcap").write_bytes(b"")
    with pytest.raises(BagError, match="gdir_0.mcap.*empty"):
        open_bag(d)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(BagError, match="no .mcap files"):
        open_bag(empty)
    with pytest.raises(BagError, match="no such bag"):
        open_bag(tmp_path / "nothing")

    # a foreign (JSON-encoded) MCAP file: opens, reports, refuses to decode, raw still works
    foreign = tmp_path / "foreign.mcap"
    with open(foreign, "wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="test")
        sid = w.register_schema("Thing", "jsonschema", b'{"type": "object"}')
        cid = w.register_channel("/thing", "json", sid)
        w.add_message(cid, 1, b'{"a": 1}', 1)
        w.finish()
    b = open_bag(foreign)
    assert "not ros2" in b.report()
    with pytest.raises(BagError, match="foreign.mcap.*/thing.*not cdr"):
        list(b.messages())
    assert [m.message for m in b.messages(raw=True)] == [b'{"a": 1}']

    # a definition that does not parse
    bad = tmp_path / "bad.mcap"
    with open(bad, "wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("odd_msgs/msg/Odd", "ros2msg", b"this is not ) a definition [")
        cid = w.register_channel("/odd", "cdr", sid)
        w.add_message(cid, 1, b"\x00\x01\x00\x00", 1)
        w.finish()
    with pytest.raises(BagError, match="bad.mcap"):
        list(open_bag(bad).messages())

    # the transition topic holding another type
    wrong = tmp_path / "wrong"
    w = BagWriter(wrong)
    t = w.add_topic(TRANSITION_TOPIC, STRING)
    w.write(t, string_type()(data="hello"), 5)
    w.close()
    with pytest.raises(BagError, match="expected gargaml_msgs/msg/Transition"):
        read_transitions(wrong)

    # garbage metadata.yaml: reported, bag recovered from its files
    ok = tmp_path / "okbag"
    write_strings(ok, files=2, per_file=10)[0].close()
    (ok / "metadata.yaml").write_text("{{{ not yaml")
    b = open_bag(ok)
    assert b.damaged and b.message_count == 20 and "metadata.yaml" in b.problems[0]


@pytest.mark.parametrize("where", ["metadata.yaml", "its QoS string"])
def test_aliased_metadata_is_refused_not_expanded(tmp_path, where):
    """An alias bomb as metadata.yaml, or inside its offered_qos_profiles string, is refused by
    the bounded reader (issue 22, item 4): reported in one short line, the bag recovered from
    its files."""
    bag = tmp_path / "bag"
    write_strings(bag, files=2, per_file=10)[0].close()
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    if where == "metadata.yaml":
        (bag / "metadata.yaml").write_text(alias_bomb("rosbag2_bagfile_information"))
    else:
        meta["rosbag2_bagfile_information"]["topics_with_message_count"][0]["topic_metadata"][
            "offered_qos_profiles"] = alias_bomb("profiles")
        (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
    b = open_bag(bag)
    assert b.damaged and b.message_count == 20
    problem = b.problems[0]
    assert "uses the alias" in problem and len(problem) < 400 and problem.count("lol") == 0, problem[:300]


def test_read_transitions_rebuilds_episodes_exactly(tmp_path):
    rng = np.random.default_rng(7)
    episodes = []
    for e in range(3):
        for env in range(2):
            episodes.append(random_episode(rng, "FetchPush", env, e, run_id="A"))
    episodes.append(random_episode(rng, "FetchReach", 0, 0, obs_dim=10, run_id="A", is_eval=True))
    bag = tmp_path / "tr"
    w = BagWriter(bag)
    t = w.add_topic(TRANSITION_TOPIC, TRANSITION_TYPE)
    ts = 10**9
    # two envs interleaved step by step, a split in the middle of episodes
    for e in range(3):
        a, b = episodes[2 * e], episodes[2 * e + 1]
        for ma, mb in zip(episode_to_transitions(a), episode_to_transitions(b)):
            w.write(t, ma, ts)
            w.write(t, mb, ts + 1)
            ts += 10
            if ma.step == 20:
                w.split()
    dup = episode_to_transitions(episodes[6])
    for m in dup:
        w.write(t, m, ts)
        ts += 10
    w.write(t, dup[5], ts)  # an identical duplicate: ignored
    partial = random_episode(rng, "FetchPush", 1, 9, run_id="A")
    for m in episode_to_transitions(partial)[:12]:  # cut off: no done
        w.write(t, m, ts)
        ts += 10
    gap = random_episode(rng, "FetchPush", 0, 9, run_id="A")
    for m in episode_to_transitions(gap):
        if m.step != 30:
            w.write(t, m, ts)
            ts += 10
    w.close()

    got = read_transitions(bag)
    assert len(got) == 7 and got.duplicates == 1
    assert {d.key: d.reason.split()[0] for d in got.dropped} == {
        ("A", "FetchPush", 1, 9): "no", ("A", "FetchPush", 0, 9): "missing"}
    for want, have in zip(episodes, got):
        assert have.key == want.key and have.complete and have.is_eval == want.is_eval
        assert have.obs.shape == (51, want.obs.shape[1]) and have.actions.shape == (50, 4)
        for f in ("obs", "achieved_goal", "desired_goal", "actions", "rewards", "successes"):
            np.testing.assert_array_equal(getattr(have, f), getattr(want, f), err_msg=f)
    assert len(read_transitions(bag, include_eval=False)) == 6
    assert len(read_transitions([bag], tasks=["FetchReach"])) == 1
    with_partial = read_transitions(bag, include_partial=True)
    assert len(with_partial) == 9 and sum(not e.complete for e in with_partial) == 2


#: Transition CDR as the project's hand-written encoder wrote it before rosbags' serialiser
#: replaced it (GOLDEN_FIELDS): the on-disk format must not change.
GOLDEN_CDR = bytes.fromhex(
    "0001000000f1536515cd5b0703000000616200000700000072756e2dc3bc00000a00000046657463685075736800"
    "000003000000110000002a00000019000000000000002549123e2549923eb76ddb3e2549123f6edb363fb76d5b3f"
    "0000803f2549923f4992a43f6edbb63f9224c93fb76ddb3fdbb6ed3f000000409224094025491240b76d1b404992"
    "2440dbb62d406edb3640000040409224494025495240b76d5b400000803f0000004000004040000080bf0000003f"
    "0000803ecdcccc3dcdcc4cbe9a99993ecdccccbe000080bf1900000000000000398ee33d398e633eabaaaa3e398e"
    "e33ee4380e3fabaa2a3f721c473f398e633f0000803fe4388e3fc7719c3fabaaaa3f8ee3b83f721cc73f5555d53f"
    "398ee33f1cc7f13f00000040721c0740e4380e4055551540c7711c40398e2340abaa2a40000080400000a0400000"
    "c040000101")
GOLDEN_FIELDS = dict(
    run_id="run-ü", task="FetchPush", env_index=3, episode=17, step=42,
    observation=np.arange(25, dtype=np.float32) / 7, achieved_goal=np.array([1, 2, 3], np.float32),
    desired_goal=np.array([-1, .5, .25], np.float32), action=np.array([.1, -.2, .3, -.4], np.float32),
    reward=-1.0, next_observation=np.arange(25, dtype=np.float32) / 9,
    next_achieved_goal=np.array([4, 5, 6], np.float32), success=False, done=True, is_eval=True,
    stamp_ns=1_700_000_000_123_456_789, frame_id="ab")


def test_transition_encoding_unchanged_and_old_bags_read(tmp_path):
    from gargaml_learner.bag.transitions import encode_transition_cdr

    assert encode_transition_cdr(**GOLDEN_FIELDS) == GOLDEN_CDR
    # a bag holding the old encoder's bytes reads back to the same values
    bag = tmp_path / "old"
    w = BagWriter(bag)
    t = w.add_topic(TRANSITION_TOPIC, TRANSITION_TYPE)
    w.write(t, GOLDEN_CDR, 5)
    w.close()
    (msg,) = [m.message for m in open_bag(bag).messages()]
    for k, v in GOLDEN_FIELDS.items():
        if k == "stamp_ns":
            assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == v
        elif k == "frame_id":
            assert msg.header.frame_id == v
        else:
            np.testing.assert_array_equal(getattr(msg, k), v, err_msg=k)
    with pytest.raises(BagError, match="cannot serialise a Transition.*array length"):
        encode_transition_cdr(**{**GOLDEN_FIELDS, "action": np.zeros(3, np.float32)})


def test_transition_encoder_matches_rclpy():
    from gargaml_msgs.msg import Transition
    from rclpy.serialization import deserialize_message, serialize_message

    from gargaml_learner.bag.transitions import encode_transition_cdr

    reg = default_registry()
    reg.ensure(TRANSITION_TYPE)
    rng = np.random.default_rng(5)
    for i in range(40):
        f = {k: rng.standard_normal(n).astype(np.float32) for k, n in (
            ("observation", i % 26), ("next_observation", i % 26), ("achieved_goal", 3),
            ("desired_goal", 3), ("next_achieved_goal", 3), ("action", 4))}
        kw = dict(run_id="r" * (i % 7), task="FetchPush"[: i % 10], env_index=i, episode=2 * i,
                  step=3 * i, reward=float(i % 2), success=bool(i % 2), done=i % 3 == 0,
                  is_eval=i % 5 == 0, stamp_ns=i * 10**9 + 5 * i, frame_id="f" * (i % 4), **f)
        data = encode_transition_cdr(**kw)
        m = deserialize_message(data, Transition)
        assert (m.run_id, m.task, m.step, m.done, m.is_eval) == (kw["run_id"], kw["task"], 3 * i,
                                                                 kw["done"], kw["is_eval"])
        assert (m.header.stamp.sec, m.header.stamp.nanosec) == (i, 5 * i)
        np.testing.assert_array_equal(np.asarray(m.observation, np.float32), f["observation"])
        np.testing.assert_array_equal(np.asarray(m.next_achieved_goal, np.float32), f["next_achieved_goal"])
        # rclpy's own bytes decode (rosbags) to the same message
        ref = reg.deserialize(serialize_message(m), TRANSITION_TYPE)
        assert bytes(reg.typestore.serialize_cdr(ref, TRANSITION_TYPE)) == data


def test_cli_info_repair_episodes(tmp_path, capsys):
    from gargaml_learner.cli import main

    bag = tmp_path / "cli"
    w, t, n = write_strings(bag, files=2, per_file=10)
    S = string_type()
    w.write(t, S(data="partial"), 5_000_000_000)
    w.abort()  # like a crash: the third file has no footer
    capsys.readouterr()
    assert main(["bag", "info", "--json", str(bag)]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["damaged"] and info["message_count"] == 20  # the unfinished chunk is lost
    assert [f["status"] for f in info["files"]] == ["ok", "ok", "truncated"]
    assert info["topics"]["/chatter"]["type"] == STRING
    assert main(["bag", "repair", str(bag)]) == 0
    assert "Repaired" in capsys.readouterr().out
    assert main(["bag", "info", "--strict", str(bag)]) == 0
    assert "bag is complete" in capsys.readouterr().out
    assert main(["bag", "episodes", str(bag)]) == 0
    assert "0 episodes" in capsys.readouterr().out
    assert main(["bag", "info", str(tmp_path / "missing")]) == 1
    assert "no such bag" in capsys.readouterr().err
    assert main(["bag", "repair", str(tmp_path / "missing")]) == 1
    assert main(["bag", "record", "-o", str(bag)]) == 1  # no topics given
    assert main(["bag", "record", "/x", "-o", str(bag)]) == 1  # existing bag: refused
    assert "not empty" in capsys.readouterr().err

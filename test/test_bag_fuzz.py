"""Structure fuzzing of bag bytes (issue 9): damaged bags either read as their intact part or
raise BagError, never another exception, never hang, and reading changes nothing on disk.

Each example copies a small valid bag (two splits of a few chunks, Transition messages) and
damages it the way files get damaged: cut at any offset, bytes flipped inside a record
(length fields included), a chunk duplicated or zeroed, metadata.yaml corrupted or removed,
a split deleted. GARGAML_FUZZ_EXAMPLES=N runs a hunt: N examples, new random ones each time.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from hypothesis import HealthCheck, event, given, note, settings, strategies as st

from gargaml_learner.bag import BagError, BagWriter, open_bag
from gargaml_learner.bag.mcapfile import MAGIC
from gargaml_learner.bag.repair import repair
from fetch_sim_node.interface import TRANSITION_TOPIC, TRANSITION_TYPE
from gargaml_learner.bag.transitions import Episode, episode_to_transitions, read_transitions
from test_bag import random_episode

EXAMPLES = int(os.environ.get("GARGAML_FUZZ_EXAMPLES", "100"))
HUNT = "GARGAML_FUZZ_EXAMPLES" in os.environ  # a hunt draws new cases; the suite the same ones
SPLITS, EPISODES, T = 2, 2, 5
OP_CHUNK = 0x06
FUZZ = settings(max_examples=EXAMPLES, deadline=5000, derandomize=not HUNT, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


def _episodes():
    rng = np.random.default_rng(1)
    for e in range(SPLITS * EPISODES):
        yield random_episode(rng, task="FetchReach", episode=e, T=T, obs_dim=4, run_id="fz")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """A valid bag, its messages per file (topic, time, CDR bytes) and its episodes."""
    bag = tmp_path_factory.mktemp("fuzz") / "ref"
    w = BagWriter(bag, chunk_size=600, fsync=False)
    topic = w.add_topic(TRANSITION_TOPIC, TRANSITION_TYPE)
    ts = 10**9
    episodes = list(_episodes())
    for i, ep in enumerate(episodes):
        for m in episode_to_transitions(ep):
            w.write(topic, m, ts)
            ts += 1000
        if i % EPISODES == EPISODES - 1:
            w.split()
    w.close()
    per_file = {}
    for p in sorted(bag.glob("*.mcap")):
        per_file[p.name] = [(m.topic, m.timestamp, m.message) for m in open_bag(p).messages(raw=True)]
    assert all(len(v) == EPISODES * T for v in per_file.values())
    return bag, per_file, episodes


def record_spans(data: bytes) -> list[tuple[int, int, int]]:
    """(opcode, start, end) of the top-level records of an intact MCAP file."""
    spans, pos = [], len(MAGIC)
    while pos + 9 <= len(data) - len(MAGIC):
        op, length = struct.unpack_from("<BQ", data, pos)
        spans.append((op, pos, pos + 9 + length))
        pos += 9 + length
    return spans


def snapshot(directory: Path) -> dict[str, tuple[str, int]]:
    return {p.name: (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns)
            for p in sorted(directory.iterdir())}


# --- damage -------------------------------------------------------------------------------
def _split_damage(draw, data: bytes) -> tuple[str, bytes]:
    spans = record_spans(data)
    chunks = [s for s in spans if s[0] == OP_CHUNK]
    kind = draw(st.sampled_from(["truncate", "flip", "flip_length", "duplicate_chunk", "zero_chunk"]))
    if kind == "truncate":
        at = draw(st.integers(0, len(data)))
        return f"truncate at {at}", data[:at]
    if kind in ("flip", "flip_length"):
        op, start, end = draw(st.sampled_from(spans))
        at = draw(st.integers(start + 1, start + 8)) if kind == "flip_length" else \
            draw(st.integers(start, end - 1))
        xor = draw(st.integers(1, 255))
        return f"{kind} byte {at} (opcode {op:#x}) ^ {xor:#x}", \
            data[:at] + bytes([data[at] ^ xor]) + data[at + 1:]
    _op, start, end = draw(st.sampled_from(chunks))
    if kind == "duplicate_chunk":
        return f"duplicate chunk {start}-{end}", data[:end] + data[start:end] + data[end:]
    body = draw(st.booleans())  # keep the record header: the chunk's contents are zero
    lo = start + 9 if body else start
    return f"zero chunk {'body ' if body else ''}{start}-{end}", data[:lo] + bytes(end - lo) + data[end:]


METADATA_DAMAGE = {
    "delete": None,
    "empty": b"",
    "random bytes": bytes(range(256)) * 2,
    "truncated yaml": "cut",
    "not a mapping": b"- just\n- a list\n",
    "files wrong type": "files",
    "count not a number": "count",
    "storage sqlite3": "storage",
}


def _metadata_damage(draw, text: str) -> tuple[str, bytes | None]:
    kind = draw(st.sampled_from(sorted(METADATA_DAMAGE)))
    how = METADATA_DAMAGE[kind]
    if how == "cut":
        at = draw(st.integers(0, len(text)))
        return f"metadata.yaml cut at {at}", text[:at].encode()
    if how == "files":
        return kind, text.replace("  files:\n", "  files: 7\n  unused:\n").encode()
    if how == "count":
        return kind, text.replace("message_count: 10", "message_count: ten", 1).encode()
    if how == "storage":
        return kind, text.replace("storage_identifier: mcap", "storage_identifier: sqlite3").encode()
    return f"metadata.yaml {kind}", how


# --- oracle -------------------------------------------------------------------------------
def check_messages(got: list, per_file: dict) -> None:
    """Every message is an original one, unaltered; from each file an intact prefix."""
    where = {(t, ts): (name, i, data) for name, msgs in per_file.items()
             for i, (t, ts, data) in enumerate(msgs)}
    seen: dict[str, list[int]] = {}
    for topic, _type, ts, data in got:
        assert (topic, ts) in where, f"message at {ts} on {topic} is not in the original bag"
        name, i, original = where[(topic, ts)]
        assert data == original, f"message {i} of {name} came back altered"
        seen.setdefault(name, []).append(i)
    for name, idx in seen.items():
        assert sorted(idx) == list(range(len(idx))), f"{name}: not an intact prefix: {idx}"


def check_episodes(episodes, originals: list[Episode]) -> None:
    by_key = {ep.key: ep for ep in originals}
    for ep in episodes:
        want = by_key[ep.key]
        for f in ("obs", "achieved_goal", "desired_goal", "actions", "rewards", "successes"):
            np.testing.assert_array_equal(getattr(ep, f), getattr(want, f), err_msg=f)


def read_everything(bag: Path, per_file: dict, originals: list[Episode]) -> str:
    """Run every reader; says what each gave: ok, or a BagError (one line naming the bag or
    its file)."""
    outcomes = []

    def attempt(name, read) -> None:
        try:
            read()
            outcomes.append(f"{name} ok")
        except BagError as exc:
            text = str(exc)
            assert "\n" not in text and str(bag) in text, f"unclear error: {text!r}"
            outcomes.append(f"{name} BagError")

    opened = []
    attempt("open", lambda: opened.append(open_bag(bag)))
    if opened:
        attempt("raw", lambda: check_messages(list(opened[0].messages(raw=True)), per_file))
        attempt("decoded", lambda: list(opened[0].messages()))
        opened[0].report()  # describes what opening found: never raises
    attempt("episodes", lambda: check_episodes(read_transitions(bag), originals))
    return ", ".join(outcomes)


def _damaged_copy(reference, tmp_path_factory, data) -> tuple[Path, str]:
    ref, per_file, _ = reference
    bag = tmp_path_factory.mktemp("case") / "ref"
    shutil.copytree(ref, bag)
    if data.draw(st.booleans(), label="damage a split"):
        name = data.draw(st.sampled_from(sorted(per_file)), label="split")
        what, damaged = _split_damage(data.draw, (bag / name).read_bytes())
        (bag / name).write_bytes(damaged)
        return bag, f"{name}: {what}"
    if data.draw(st.booleans(), label="delete a split"):
        name = data.draw(st.sampled_from(sorted(per_file)), label="split")
        (bag / name).unlink()
        return bag, f"{name} deleted"
    what, damaged = _metadata_damage(data.draw, (bag / "metadata.yaml").read_text())
    if damaged is None:
        (bag / "metadata.yaml").unlink()
    else:
        (bag / "metadata.yaml").write_bytes(damaged)
    return bag, what


@pytest.mark.timeout(300)
@FUZZ
@given(data=st.data())
def test_damaged_bags_read_their_intact_part_or_raise_bag_error(reference, tmp_path_factory, data):
    _ref, per_file, originals = reference
    bag, what = _damaged_copy(reference, tmp_path_factory, data)
    note(what)
    before = snapshot(bag)
    outcome = read_everything(bag, per_file, originals)
    assert snapshot(bag) == before, f"{what}: a read changed the bag on disk"
    event(what.split(": ")[-1].split(" byte")[0].split(" at ")[0].split(" chunk")[0])  # the kind
    event(f"readers: {outcome}")  # counts per kind: pytest --hypothesis-show-statistics
    shutil.rmtree(bag.parent)


@pytest.mark.timeout(300)
@settings(FUZZ, max_examples=max(10, EXAMPLES // 4))
@given(data=st.data())
def test_repair_of_a_damaged_bag_leaves_a_readable_bag(reference, tmp_path_factory, data):
    """What repair accepts it makes whole: afterwards the bag reads without damage, and only
    original messages (an intact prefix of each file) and episodes."""
    _ref, per_file, originals = reference
    bag, what = _damaged_copy(reference, tmp_path_factory, data)
    note(what)
    try:
        repair(bag)
    except BagError as exc:
        assert "\n" not in str(exc) and str(bag) in str(exc), f"unclear error: {exc}"
        return
    try:
        repaired = open_bag(bag)
    except BagError:
        raise AssertionError(f"{what}: repair succeeded but the bag does not open") from None
    # a header flipped to another profile is the file's own claim, not damage repair undoes
    left = [p for p in repaired.problems if "MCAP profile" not in p]
    assert not left, f"{what}: still damaged after repair: {left}"
    check_messages(list(repaired.messages(raw=True)), per_file)
    check_episodes(read_transitions(bag), originals)
    shutil.rmtree(bag.parent)


# --- the damage the fuzzing found, as fixed cases ------------------------------------------
def _walked_copy(reference, tmp_path, damage) -> tuple[Path, list]:
    """ref_0.mcap damaged by `damage(data, chunk_spans)`, alone in a bag directory."""
    ref, per_file, _ = reference
    data = (ref / "ref_0.mcap").read_bytes()
    chunks = [s for s in record_spans(data) if s[0] == OP_CHUNK]
    bag = tmp_path / "ref"
    bag.mkdir()
    (bag / "ref_0.mcap").write_bytes(damage(data, chunks))
    return bag, per_file["ref_0.mcap"]


@pytest.mark.parametrize("zeroed", ["record", "body", "aligned run"])
def test_a_zeroed_chunk_ends_the_intact_prefix(reference, tmp_path, zeroed):
    """Zeroed bytes read as empty records (opcode 0) or an empty chunk to the StreamReader; the
    walk must stop there rather than go on after a hole. The footer is cut so it walks."""
    def damage(data, chunks):
        _op, start, end = chunks[1]
        if zeroed == "aligned run":  # whole 9-byte record headers of zeros, then the next chunk
            zeros = bytes((end - start) // 9 * 9)
        else:
            start += 9 if zeroed == "body" else 0
            zeros = bytes(end - start)
        return (data[:start] + zeros + data[end:])[:-40]

    bag, original = _walked_copy(reference, tmp_path, damage)
    got = list(open_bag(bag).messages(raw=True))
    with open(reference[0] / "ref_0.mcap", "rb") as fh:
        indexes = sorted(make_reader(fh).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(indexes) > 2
    in_first = sum(1 for _t, ts, _d in original if ts <= indexes[0].message_end_time)
    assert [(m.topic, m.timestamp, m.message) for m in got] == original[:in_first]


def test_a_damaged_summary_is_not_trusted(reference, tmp_path):
    """A flipped byte in a chunk index (summary section) is caught by the footer's summary CRC:
    the file is read from its records, all of them intact."""
    def damage(data, chunks):
        op, start, end = next(s for s in record_spans(data) if s[0] == 0x08)  # a chunk index
        at = start + 9 + 8  # its chunk_start_offset
        return data[:at] + bytes([data[at] ^ 0x10]) + data[at + 1:]

    bag, original = _walked_copy(reference, tmp_path, damage)
    opened = open_bag(bag)
    assert "summary section does not read" in opened.report()
    assert [(m.topic, m.timestamp, m.message) for m in opened.messages(raw=True)] == original


def test_a_damaged_schema_in_the_summary_is_not_used(reference, tmp_path):
    """The summary repeats each schema; damaged there (its CRC fails), the file is walked and
    the walk keeps the data section's definitions rather than the summary's copies."""
    def damage(data, chunks):
        _op, start, end = next(s for s in record_spans(data) if s[0] == 0x03)  # summary schema
        at = data.index(b"desired_goal", start, end) + 11  # 'desired_goam'
        return data[:at] + bytes([data[at] ^ 0x01]) + data[at + 1:]

    bag, original = _walked_copy(reference, tmp_path, damage)
    assert [(m.topic, m.timestamp, m.message) for m in open_bag(bag).messages(raw=True)] == original
    check_episodes(read_transitions(bag), reference[2])
    assert len(read_transitions(bag)) == EPISODES


def test_a_transition_type_defined_without_a_field_is_a_bag_error(tmp_path):
    from mcap.writer import Writer

    path = tmp_path / "odd.mcap"
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="test")
        sid = w.register_schema(TRANSITION_TYPE, "ros2msg", b"string run_id\n")
        cid = w.register_channel(TRANSITION_TOPIC, "cdr", sid)
        w.add_message(cid, 7, b"\x00\x01\x00\x00\x02\x00\x00\x00r\x00", 7)
        w.finish()
    with pytest.raises(BagError, match="odd.mcap: the gargaml_msgs/msg/Transition message at 7 has no "
                                       "field 'task': the bag defines the type differently"):
        read_transitions(path)


@pytest.mark.parametrize("xor, problem", [(0x08, "SummaryOffset record inside the data section"),
                                           (0x10, "unknown opcode 0x16"), (0x80, "unknown opcode 0x86")])
def test_a_chunk_whose_opcode_flipped_ends_the_intact_prefix(reference, tmp_path, xor, problem):
    """A flipped chunk opcode reads as a SummaryOffset (parsed, then ignored) or as an unknown
    record (skipped) to the StreamReader; either ends the intact part instead."""
    def damage(data, chunks):
        _op, start, _end = chunks[1]
        return (data[:start] + bytes([data[start] ^ xor]) + data[start + 1:])[:-40]

    bag, original = _walked_copy(reference, tmp_path, damage)
    got = [(m.topic, m.timestamp, m.message) for m in open_bag(bag).messages(raw=True)]
    assert got and got == original[:len(got)] and len(got) < len(original)
    assert problem in open_bag(bag).report()

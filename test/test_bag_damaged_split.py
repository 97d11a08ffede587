"""A learner killed mid-epoch leaves a last split that is empty, headerless or cut mid-record
(issue 9, item 2). Every reader skips or recovers it with a warning; `bag repair` removes or
rewrites it. No ROS graph needed."""
from __future__ import annotations

import logging
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from gargaml_learner.bag import BagWriter, open_bag
from gargaml_learner.bag.mcapfile import MAGIC
from fetch_sim_node.interface import TRANSITION_TOPIC, TRANSITION_TYPE
from gargaml_learner.bag.transitions import Episode, episode_to_transitions, read_transitions
from test_bag import random_episode

T = 6  # steps per episode
EPISODES_PER_SPLIT = 2


def _episode(rng, episode: int) -> Episode:
    return random_episode(rng, task="FetchPush", episode=episode, T=T, obs_dim=25)


def write_epochs(directory: Path, splits: int) -> int:
    """`splits` closed files of EPISODES_PER_SPLIT episodes each; returns the message count."""
    rng = np.random.default_rng(0)
    w = BagWriter(directory, chunk_size=1024)
    topic = w.add_topic(TRANSITION_TOPIC, TRANSITION_TYPE)
    ts = 10**9
    for s in range(splits):
        for e in range(EPISODES_PER_SPLIT):
            for m in episode_to_transitions(_episode(rng, s * EPISODES_PER_SPLIT + e)):
                w.write(topic, m, ts)
                ts += 1000
        w.split()
    w.close()
    return splits * EPISODES_PER_SPLIT * T


def _cut_mid_record(bag: Path, last: Path) -> None:
    """The last split as a killed writer leaves it: a third epoch cut inside a record."""
    other = bag.parent / "third"
    write_epochs(other, 3)
    data = (other / "third_2.mcap").read_bytes()
    last.write_bytes(data[: len(data) * 2 // 3])
    shutil.rmtree(other)


DAMAGE = {
    "empty": lambda bag, last: last.write_bytes(b""),
    "magic_prefix": lambda bag, last: last.write_bytes(MAGIC[:3]),
    "header_cut": lambda bag, last: last.write_bytes(MAGIC + b"\x01\x40\x00\x00\x00\x00\x00\x00\x00ro"),
    "cut_mid_record": _cut_mid_record,
}


@pytest.fixture(params=sorted(DAMAGE))
def damaged(request, tmp_path):
    bag = tmp_path / "bag"
    n = write_epochs(bag, 2)
    last = bag / "bag_2.mcap"
    DAMAGE[request.param](bag, last)
    return SimpleNamespace(kind=request.param, bag=bag, last=last, complete_messages=n)


def test_readers_skip_or_recover_the_last_split(damaged, caplog):
    caplog.set_level(logging.WARNING)
    bag = open_bag(damaged.bag)
    assert bag.damaged and any("bag_2.mcap" in p for p in bag.problems)
    report = next(f for f in bag.files if f.path.name == "bag_2.mcap")
    if damaged.kind == "cut_mid_record":
        assert report.status == "truncated" and "cut off" in report.problem
        assert 0 < report.message_count < EPISODES_PER_SPLIT * T
    else:
        assert report.status == "skipped" and report.message_count == 0
        warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
        assert len(warnings) == 1 and "bag_2.mcap" in warnings[0] and "\n" not in warnings[0]
    steps = [m.message.step for m in bag.messages()]
    assert len(steps) == damaged.complete_messages + report.message_count
    assert steps[: damaged.complete_messages] == list(range(T)) * (2 * EPISODES_PER_SPLIT)

    episodes = read_transitions(damaged.bag)
    assert [ep.episode for ep in episodes][:4] == [0, 1, 2, 3]
    assert str(damaged.bag) in episodes.bag_reports


def test_offline_training_reads_the_complete_epochs(damaged, capsys):
    from gargaml_learner.ros.train_plan import read_offline_episodes

    episodes = read_offline_episodes([str(damaged.bag)], SimpleNamespace(tasks=["FetchPush"]))
    assert [ep.episode for ep in episodes.items][:4] == [0, 1, 2, 3]
    assert "bag_2.mcap" in capsys.readouterr().err


def test_cli_info_episodes_and_repair(damaged, capsys):
    from gargaml_learner.cli import main

    capsys.readouterr()
    assert main(["bag", "info", str(damaged.bag)]) == 0
    out = capsys.readouterr().out
    assert "bag_2.mcap" in out and "DAMAGED" in out
    assert main(["bag", "episodes", str(damaged.bag)]) == 0
    # the cut split keeps its first episode whole and the second one's first steps
    expected = "5 episodes (FetchPush: 5) from 34 transitions; dropped 1" \
        if damaged.kind == "cut_mid_record" else "4 episodes (FetchPush: 4) from 24 transitions; dropped 0"
    assert capsys.readouterr().out.startswith(expected)

    assert main(["bag", "repair", str(damaged.bag)]) == 0
    repaired = capsys.readouterr().out
    if damaged.kind == "cut_mid_record":
        assert damaged.last.exists() and "rewrote truncated bag_2.mcap" in repaired
    else:
        assert not damaged.last.exists() and "deleted bag_2.mcap" in repaired
        assert sorted(p.name for p in damaged.bag.iterdir()) == ["bag_0.mcap", "bag_1.mcap", "metadata.yaml"]
    bag = open_bag(damaged.bag)
    assert not bag.damaged and bag.message_count >= damaged.complete_messages
    assert main(["bag", "info", "--strict", str(damaged.bag)]) == 0


def test_only_a_headerless_split_and_no_metadata_is_not_a_bag(tmp_path):
    from gargaml_learner.bag import BagError

    d = tmp_path / "d"
    d.mkdir()
    (d / "d_0.mcap").write_bytes(MAGIC[:5])
    with pytest.raises(BagError, match="no readable .mcap files.*d_0.mcap.*5 bytes of the MCAP magic"):
        open_bag(d)
    with pytest.raises(BagError, match="only 5 bytes of the MCAP magic"):
        open_bag(d / "d_0.mcap")  # a file named on its own is not skipped


def test_a_split_with_a_killed_first_epoch_reads_as_an_empty_bag(tmp_path, caplog):
    bag = tmp_path / "b"
    BagWriter(bag).split()  # metadata.yaml of a run that has not closed a file yet
    (bag / "b_0.mcap").write_bytes(b"")
    opened = open_bag(bag)
    assert opened.message_count == 0 and opened.damaged
    assert len(read_transitions(bag)) == 0


# ---------------------------------------------------------------------------- issue 22, item 10
def _corrupt_middle_of_first_chunk(path: Path) -> None:
    """Flip bytes inside the compressed data of the file's first chunk (summary and footer intact)."""
    from gargaml_learner.bag.mcapfile import scan
    data = bytearray(path.read_bytes())
    start = len(MAGIC) + 64  # past the magic and the header record, inside the first chunk
    end = min(start + 64, scan(path).size // 2)
    for i in range(start, end):
        data[i] ^= 0xFF
    path.write_bytes(bytes(data))


def test_info_strict_reads_every_chunk(tmp_path, capsys):
    from gargaml_learner import cli
    bag = tmp_path / "bag"
    write_epochs(bag, 2)
    _corrupt_middle_of_first_chunk(bag / "bag_0.mcap")
    assert cli.main(["bag", "info", str(bag), "--strict"]) == 3
    out = capsys.readouterr().out
    assert "DAMAGED" in out and "bag_0.mcap" in out, out


def test_splits_of_two_recordings_with_one_run_id_are_not_one_bag(tmp_path, capsys):
    from gargaml_learner import cli
    first, second = tmp_path / "a" / "run", tmp_path / "b" / "run"
    for d in (first, second):  # two runs, same run id and name, same message counts
        w = BagWriter(d, custom_data={"run_id": "run"})
        topic = w.add_topic(TRANSITION_TOPIC, TRANSITION_TYPE)
        rng = np.random.default_rng(0)
        for s in range(2):
            for m in episode_to_transitions(_episode(rng, s)):
                w.write(topic, m, 10**9 + s)
            w.split()
        w.close()
    shutil.copyfile(second / "run_1.mcap", first / "run_1.mcap")  # stitched
    assert cli.main(["bag", "info", str(first), "--strict"]) == 3
    out = capsys.readouterr().out
    assert "different recordings" in out and "run_1.mcap" in out, out
    assert cli.main(["bag", "info", str(second), "--strict"]) == 0  # untouched: one recording


def test_a_resumed_bag_stays_one_recording(tmp_path, capsys):
    from gargaml_learner import cli
    bag = tmp_path / "bag"
    write_epochs(bag, 2)
    w = BagWriter.open_for_resume(bag, keep_files=1)
    topic = w.topics[TRANSITION_TOPIC]
    for m in episode_to_transitions(_episode(np.random.default_rng(1), 9)):
        w.write(topic, m, 2 * 10**9)
    w.close()
    assert cli.main(["bag", "info", str(bag), "--strict"]) == 0, capsys.readouterr().out

"""Multi-task runs switch the one simulator's task through its set_task service (no restart)."""
from __future__ import annotations

import re
from collections import Counter

import pytest

from train_support import TINY, metrics_rows, run_gargaml, sim_pids, unique_ns

pytestmark = pytest.mark.ros

TASKS = ("FetchReach", "FetchPush")


@pytest.mark.parametrize("algo,epochs,extra", [
    # mtl draws one task per epoch: with seed 1 the two epochs train FetchReach, then FetchPush
    ("mtl", 2, ["--seed", "1"]),
    # gargaml visits every training task each epoch
    ("gargaml", 1, ["--seed", "1", "--set", "inner_updates=2", "--set", "meta_batch_size=32"]),
])
def test_multi_task_run_switches_simulator_task(tmp_path, algo, epochs, extra):
    from gargaml_learner.bag.reader import open_bag

    ns = unique_ns(algo)
    pids: set[int] = set()

    def watch(_proc):
        pids.update(sim_pids(ns))

    res = run_gargaml("train", "--algo", algo, "--tasks", *TASKS, "--epochs", str(epochs), "--run-dir", "runs/mt",
                      "--sim-namespace", ns, *TINY, *extra, cwd=tmp_path, namespace=ns, watch=watch)
    assert res.rc == 0, res.out
    assert "Traceback" not in res.out
    assert len(pids) == 1, f"expected one simulator process for the whole run, saw {pids}"
    assert sim_pids(ns) == []
    rows = metrics_rows(tmp_path / "runs" / "mt")
    assert len(rows) == epochs

    # the simulator was started once and switched by set_task (its log), ...
    log = (tmp_path / "runs" / "mt" / "sim0.log").read_text()
    assert len(re.findall(r"mode lockstep", log)) == 1, log
    assert re.search(r"task set: FetchPush", log) and re.search(r"task set: FetchReach", log), log

    # ... which the bag shows: both tasks in the simulator's replies, stepped (not just probed)
    bag = open_bag(tmp_path / "bags" / "mt")
    obs_topic = f"{ns}/observation_batch"
    assert bag.topics[obs_topic].type == "gargaml_msgs/msg/ObservationArray"
    replies = Counter(msg.task for _t, _type, _ts, msg in bag.messages(topics=[obs_topic]))
    assert set(replies) == set(TASKS), replies
    for task in TASKS:
        assert replies[task] >= 50, replies  # at least one whole episode of steps per task
    trained_tasks = Counter(msg.task for _t, _type, _ts, msg in bag.messages(topics=["/gargaml/transition"])
                            if not msg.is_eval)
    assert set(trained_tasks) == set(TASKS), trained_tasks
    sizes = {msg.task: len(msg.observation) for _t, _type, _ts, msg in bag.messages(topics=["/gargaml/transition"])}
    assert sizes == {"FetchReach": 10, "FetchPush": 25}  # each task's own observation size in the bag


def _concurrent_steps(bag, sims: list[str]) -> int:
    """Lockstep rounds that stepped FetchReach on sims[0] and FetchPush on sims[1] together: the
    client taps a round's replies one after the other, in node order, with consecutive seqs."""
    topics = [f"{ns}/observation_batch" for ns in sims]
    replies = [(topic, msg.command_seq, msg.task, min(msg.step))
               for topic, _type, _ts, msg in bag.messages(topics=topics)]
    return sum(1 for a, b in zip(replies, replies[1:])
               if (a[0], a[2], b[0], b[2]) == (topics[0], "FetchReach", topics[1], "FetchPush")
               and b[1] == a[1] + 1 and a[3] > 0 and b[3] > 0)  # step > 0: a STEP's reply, not a reset's


def test_gargaml_collects_two_tasks_at_once_on_two_simulators_and_resumes(tmp_path):
    from gargaml_learner.bag.reader import open_bag
    from gargaml_learner.bag.transitions import read_transitions

    ns = unique_ns("par")
    sims = [f"{ns}0", f"{ns}1"]
    args = ["--set", "inner_updates=2", "--set", "meta_batch_size=32"]
    first = run_gargaml("train", "--algo", "gargaml", "--tasks", *TASKS, "--epochs", "1", "--run-dir", "runs/par",
                        "--num-sims", "2", "--sim-namespace", ns, "--seed", "3", *TINY, *args,
                        cwd=tmp_path, namespace=ns)
    assert first.rc == 0, first.out
    line = f"[train] tasks collected in parallel: FetchReach on {sims[0]}; FetchPush on {sims[1]}"
    assert line in first.out, first.out
    again = run_gargaml("train", "--resume", "runs/par", "--epochs", "2", "--no-progress", cwd=tmp_path, namespace=ns)
    assert again.rc == 0 and "Traceback" not in again.out, again.out
    assert line in again.out and "resuming" in again.out, again.out

    # per epoch and task: 4 train + 2 post-adaptation episodes of 50 steps, as one after the other gives
    rows = metrics_rows(tmp_path / "runs" / "par")
    assert [int(r["epoch"]) for r in rows] == [1, 2]
    assert [int(r["env_steps"]) for r in rows] == [600, 1200] and [int(r["episodes"]) for r in rows] == [12, 24]

    bag = open_bag(tmp_path / "bags" / "par")
    # every training step stepped both simulators in one round, each on its own task:
    # (4 train + 2 meta batches of 1 episode per simulator) x 50 steps x 2 epochs
    assert _concurrent_steps(bag, sims) == 6 * 50 * 2
    episodes = read_transitions(tmp_path / "bags" / "par", include_eval=False)
    by_task = Counter(ep.task for ep in episodes.items)
    assert by_task == {"FetchReach": 12, "FetchPush": 12} and not episodes.dropped, episodes.summary()
    assert len({ep.episode for ep in episodes.items}) == 24  # numbered apart across the two groups
    sizes = {ep.task: ep.obs.shape[-1] for ep in episodes.items}
    assert sizes == {"FetchReach": 10, "FetchPush": 25}

"""Multi-task runs switch the one simulator's task through its set_task service (no restart)."""
from __future__ import annotations

import re
from collections import Counter

import pytest

from test_train_support import TINY, metrics_rows, run_gargaml, sim_pids, unique_ns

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

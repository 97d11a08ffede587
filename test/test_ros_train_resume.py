"""`gargaml train --resume` after a SIGKILL mid-epoch: same epochs, bag continued, exact metrics."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time

import numpy as np
import pytest
import yaml

from train_support import (TINY, child_env, gargaml_argv, kill_sims, metrics_rows, run_gargaml, sim_pids,
                                unique_ns)

pytestmark = pytest.mark.ros

EPOCHS = 3
# a little more per epoch than TINY, so that the kill lands well inside epoch 2
ARGS = ["--epochs", str(EPOCHS), "--seed", "11", "--run-dir", "runs/det", *TINY, "--set", "episodes_per_epoch=8"]


def _episodes(bag_dir):
    from gargaml_learner.bag.transitions import read_transitions
    return read_transitions(bag_dir)


def test_resume_after_sigkill_mid_epoch_matches_uninterrupted_run(tmp_path, children):
    killed_cwd, ref_cwd = tmp_path / "killed", tmp_path / "reference"
    killed_cwd.mkdir()
    ref_cwd.mkdir()
    ns = unique_ns("resume")
    run_dir, bag_dir = killed_cwd / "runs" / "det", killed_cwd / "bags" / "det"

    # 1. train, and SIGKILL the whole process group once epoch 1 is committed and epoch 2's file is open
    proc = children.start(gargaml_argv("train", *ARGS, "--sim-namespace", ns), env=child_env(), cwd=killed_cwd,
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while not (len(metrics_rows(run_dir)) >= 1 and (bag_dir / "det_1.mcap").exists()):
            assert proc.poll() is None, "the run ended before it could be killed"
            assert time.monotonic() < deadline, "epoch 1 did not finish in time"
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        rows_at_kill = len(metrics_rows(run_dir))
        # the simulator runs in its own session: SIGKILL of the train group orphans it, and it
        # shuts itself down when it sees its parent gone (start_sim_process's parent watch, 0.5 s)
        orphans = sim_pids(ns)
        deadline = time.monotonic() + 5.0
        while sim_pids(ns) and time.monotonic() < deadline:
            time.sleep(0.05)
        left = sim_pids(ns)
    finally:
        kill_sims(ns)  # whatever is left: a test stops what it started
    assert len(orphans) <= 1, orphans
    assert left == [], "the orphaned simulator did not exit after its learner was killed"
    assert rows_at_kill == 1, "killed after epoch 2 had completed (machine too slow?)"
    from gargaml_learner.core import load_checkpoint
    assert load_checkpoint(run_dir / "checkpoints" / "last.pt")["trainer"]["epoch"] == 1
    meta = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == ["det_0.mcap"]  # only the committed epoch is listed

    # 2. resume: the run's own simulator namespace again, epochs 2..3
    res = run_gargaml("train", "--resume", "runs/det", "--no-progress", cwd=killed_cwd, namespace=ns)
    assert res.rc == 0, res.out
    assert "Traceback" not in res.out
    assert f"[train] simulators: {ns} (started" in res.out
    assert f"resuming runs/det at epoch 1/{EPOCHS}" in res.out
    rows = metrics_rows(run_dir)
    assert [int(r["epoch"]) for r in rows] == list(range(1, EPOCHS + 1))  # each epoch exactly once

    # the bag continued: one file per epoch, nothing duplicated or dropped
    files = sorted(p.name for p in bag_dir.glob("*.mcap"))
    assert files == [f"det_{k}.mcap" for k in range(EPOCHS)]
    meta = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == files
    assert meta["message_count"] == sum(f["message_count"] for f in meta["files"])
    eps = _episodes(bag_dir)
    assert eps.duplicates == 0 and eps.dropped == [], (eps.duplicates, eps.dropped[:3])
    assert not eps.bag_reports  # not damaged
    env_steps = int(rows[-1]["env_steps"])
    train_eps = [e for e in eps if not e.is_eval]
    assert sum(e.T for e in train_eps) == env_steps
    assert len(train_eps) == int(rows[-1]["episodes"])
    assert sorted(e.episode for e in train_eps if e.env_index == 0) == list(range(0, len(train_eps), 2))
    # the simulator topics of the resumed epochs went under the same namespace
    assert {t["topic_metadata"]["name"] for t in meta["topics_with_message_count"]} >= {
        f"{ns}/command_batch", f"{ns}/observation_batch"}
    assert not any(t["topic_metadata"]["name"].startswith("/fetch_sim/") for t in meta["topics_with_message_count"])

    # 3. the same config uninterrupted: identical metrics (all but wall time) and identical experience
    ref_ns = unique_ns("reference")
    ref = run_gargaml("train", *ARGS, "--sim-namespace", ref_ns, cwd=ref_cwd, namespace=ref_ns)
    assert ref.rc == 0, ref.out
    ref_rows = metrics_rows(ref_cwd / "runs" / "det")
    strip = [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]
    ref_strip = [{k: v for k, v in r.items() if k != "wall_time_s"} for r in ref_rows]
    assert strip == ref_strip
    ref_eps = {e.key: e for e in _episodes(ref_cwd / "bags" / "det")}
    assert set(ref_eps) == {e.key for e in eps}
    for e in eps:
        r = ref_eps[e.key]
        assert np.array_equal(e.obs, r.obs) and np.array_equal(e.actions, r.actions), e.key
        assert np.array_equal(e.desired_goal, r.desired_goal) and np.array_equal(e.rewards, r.rewards), e.key
    assert sim_pids(ns) == [] and sim_pids(ref_ns) == []


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupt_stops_simulator_and_resumes(tmp_path, children, sig):
    """Ctrl-C / SIGTERM mid-epoch: exit 130 with the resume hint, simulator stopped, bag closed
    (the partial epoch listed), and --resume then drops that partial epoch and finishes the run."""
    from gargaml_learner.bag.reader import open_bag

    ns = unique_ns("interrupt")
    run_dir, bag_dir = tmp_path / "runs" / "det", tmp_path / "bags" / "det"
    args = ["--epochs", "2", "--seed", "3", "--run-dir", "runs/det", *TINY, "--set", "episodes_per_epoch=8"]
    proc = children.start(gargaml_argv("train", *args, "--sim-namespace", ns), env=child_env(), cwd=tmp_path)
    try:
        deadline = time.monotonic() + 120
        while not (len(metrics_rows(run_dir)) >= 1 and (bag_dir / "det_1.mcap").exists()):
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.01)
        time.sleep(0.3)  # well inside epoch 2 (~2 s), its file has messages
        os.kill(proc.pid, sig)  # the train process only: it must stop its simulator itself
        out = proc.communicate(timeout=60)[0]
        leftover = sim_pids(ns)
    finally:
        kill_sims(ns)
    assert proc.returncode == 130, out
    assert "Traceback" not in out
    assert "interrupted at epoch 1/2; continue with `gargaml train --resume runs/det`" in out
    assert leftover == []
    bag = open_bag(bag_dir)
    assert not bag.damaged and [f.path.name for f in bag.files] == ["det_0.mcap", "det_1.mcap"]

    res = run_gargaml("train", "--resume", "runs/det", "--no-progress", cwd=tmp_path, namespace=ns)
    assert res.rc == 0, res.out
    assert [int(r["epoch"]) for r in metrics_rows(run_dir)] == [1, 2]
    eps = _episodes(bag_dir)
    assert eps.duplicates == 0 and eps.dropped == []
    assert sum(e.T for e in eps if not e.is_eval) == int(metrics_rows(run_dir)[-1]["env_steps"])
    assert sorted(p.name for p in bag_dir.glob("*.mcap")) == ["det_0.mcap", "det_1.mcap"]


def test_run_heals_from_simulator_killed_twice(tmp_path):
    """SIGKILL the run's simulator in epoch 2 and again in epoch 4: the learner notices at once
    (a child exit, not a timeout), starts it again, continues from the last checkpoint, and the
    run ends with every epoch once, a complete bag, and the metrics of an uninterrupted run."""
    epochs = 5
    args = ["--epochs", str(epochs), "--seed", "11", "--run-dir", "runs/heal", *TINY, "--set", "episodes_per_epoch=8"]
    ns = unique_ns("heal")
    run_dir, bag_dir = tmp_path / "runs" / "heal", tmp_path / "bags" / "heal"
    kills: list[tuple[int, int]] = []

    def kill_in_epoch(proc):
        rows = len(metrics_rows(run_dir))
        if len(kills) < 2 and rows in (1, 3) and rows not in [r for r, _ in kills]:
            if (bag_dir / f"heal_{rows}.mcap").exists():  # the next epoch's file is open: mid-epoch
                pids = sim_pids(ns)
                if pids:
                    os.kill(pids[0], signal.SIGKILL)
                    kills.append((rows, pids[0]))

    res = run_gargaml("train", *args, "--sim-namespace", ns, cwd=tmp_path, namespace=ns, watch=kill_in_epoch,
                      timeout=240)
    assert [r for r, _ in kills] == [1, 3], kills
    assert res.rc == 0, res.out
    assert "Traceback" not in res.out
    assert res.out.count("restarting the simulators and resuming from the last checkpoint") == 2, res.out
    assert "was killed by signal 9" in res.out
    assert "no reply within" not in res.out  # noticed as an exit, not after --sim-timeout
    rows = metrics_rows(run_dir)
    assert [int(r["epoch"]) for r in rows] == list(range(1, epochs + 1))
    eps = _episodes(bag_dir)
    assert eps.duplicates == 0 and eps.dropped == [] and not eps.bag_reports
    train_eps = [e for e in eps if not e.is_eval]
    assert sum(e.T for e in train_eps) == int(rows[-1]["env_steps"]) == epochs * 8 * 50
    assert sorted(p.name for p in bag_dir.glob("*.mcap")) == [f"heal_{k}.mcap" for k in range(epochs)]

    ref_ns = unique_ns("healref")
    (tmp_path / "ref").mkdir()
    ref = run_gargaml("train", *args, "--sim-namespace", ref_ns, cwd=tmp_path / "ref", namespace=ref_ns)
    assert ref.rc == 0, ref.out
    strip = [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]
    ref_strip = [{k: v for k, v in r.items() if k != "wall_time_s"} for r in metrics_rows(tmp_path / "ref" / "runs" / "heal")]
    assert strip == ref_strip


def test_learner_sigkilled_at_random_points_resumes_to_a_complete_run(tmp_path):
    """SIGKILL the learner's whole process group at 6 random points (fixed seed): while a
    resume is still starting (opening the bag, restoring the checkpoint, connecting), or a
    random time into an epoch; each time continue with --resume. The run ends with every epoch
    once and a bag holding exactly epochs x episodes x steps training transitions."""
    import random
    rng = random.Random(20261215)
    epochs, episodes = 8, 4
    # (epochs to finish first: 0 = kill during start-up, delay in s after that)
    plan = [(1, rng.uniform(0.0, 1.0))] + [(rng.choice([0, 1]), rng.uniform(0.0, 1.5)) for _ in range(5)]
    args = ["--epochs", str(epochs), "--seed", "3", "--run-dir", "runs/kill", *TINY]
    run_dir, bag_dir = tmp_path / "runs" / "kill", tmp_path / "bags" / "kill"
    ns = unique_ns("kills")
    for k, (advance, delay) in enumerate(plan + [(None, None)]):
        argv = ["train", *args, "--sim-namespace", ns] if k == 0 else ["train", "--resume", "runs/kill", "--no-progress"]
        done_before = len(metrics_rows(run_dir))
        proc = subprocess.Popen(gargaml_argv(*argv), cwd=tmp_path, env=child_env(), stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, start_new_session=True)
        try:
            if advance is None:  # the last resume runs to the end
                assert proc.wait(timeout=180) == 0, f"the final resume failed after {k} kills"
                break
            deadline = time.monotonic() + 120
            while len(metrics_rows(run_dir)) < done_before + advance:
                assert proc.poll() is None, f"attempt {k} ended before its kill"
                assert time.monotonic() < deadline
                time.sleep(0.01)
            time.sleep(delay)
            assert proc.poll() is None, f"attempt {k} ended before its kill"
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
            deadline = time.monotonic() + 10
            while sim_pids(ns) and time.monotonic() < deadline:  # the orphaned simulator exits by itself
                time.sleep(0.05)
        finally:
            kill_sims(ns)
    rows = metrics_rows(run_dir)
    assert [int(r["epoch"]) for r in rows] == list(range(1, epochs + 1))
    eps = _episodes(bag_dir)
    assert eps.duplicates == 0 and eps.dropped == [], (eps.duplicates, eps.dropped[:3])
    train_eps = [e for e in eps if not e.is_eval]
    assert len(train_eps) == epochs * episodes
    assert sum(e.T for e in train_eps) == epochs * episodes * 50 == int(rows[-1]["env_steps"])
    meta = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == [f"kill_{k}.mcap" for k in range(epochs)]

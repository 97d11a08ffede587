"""`gargaml train` under faults (issue 22, items 7-10): a full disk, stdout that fails,
offline resumes, checks made before a simulator starts, signals and a stalled learner.

A full disk is made real where it can be: `/dev/full` (every write fails with ENOSPC)
as stdout, and as the target of a checkpoint's temporary file (a symlink). The free-space
check before a run is driven through `shutil.disk_usage`, the one place it asks.
"""
from __future__ import annotations

import collections
import errno
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from train_support import (TINY, assert_clean_error, child_env, existing, file_hashes, gargaml_argv,  # noqa: F401
                                kill_sims, metrics_rows, run_gargaml, sim_pids, trained, unique_ns,
                                write_string_bag)

pytestmark = pytest.mark.ros

IN_PROCESS = ["--in-process", "--no-bag", *TINY]


def _checkpoint_epoch(run_dir: Path) -> int:
    from gargaml_learner.core import load_checkpoint
    return int(load_checkpoint(run_dir / "checkpoints" / "last.pt")["trainer"]["epoch"])


def _leftover_tmp(*dirs: Path) -> list[Path]:
    return [p for d in dirs for p in Path(d).rglob("*.tmp")]


# ---------------------------------------------------------------------------- item 7: a full disk
def test_checkpoint_write_on_a_full_disk_keeps_the_old_one_and_no_tmp(tmp_path):
    from gargaml_learner.core.checkpoint import load_checkpoint, save_checkpoint
    path = tmp_path / "last.pt"
    save_checkpoint(path, {"trainer": {"epoch": 1}})
    (tmp_path / "last.pt.tmp").symlink_to("/dev/full")  # the next write lands on a full "disk"
    with pytest.raises(OSError) as e:
        save_checkpoint(path, {"trainer": {"epoch": 2}})
    assert e.value.errno == errno.ENOSPC and e.value.filename == str(path)
    assert not os.path.lexists(tmp_path / "last.pt.tmp")
    assert load_checkpoint(path)["trainer"]["epoch"] == 1


def test_train_on_a_full_disk_stops_with_an_error_line_and_resumes_once_freed(tmp_path):
    first = run_gargaml("train", "--epochs", "1", "--run-dir", "runs/full", *IN_PROCESS, cwd=tmp_path)
    assert first.rc == 0, first.out
    run_dir = tmp_path / "runs" / "full"
    tmp = run_dir / "checkpoints" / "last.pt.tmp"
    tmp.symlink_to("/dev/full")
    full = run_gargaml("train", "--resume", "runs/full", "--epochs", "2", "--in-process", cwd=tmp_path)
    assert_clean_error(full, "error: cannot write", "last.pt", "No space left on device", "--resume runs/full",
                       rc=1)
    assert not os.path.lexists(tmp) and not _leftover_tmp(run_dir)
    assert _checkpoint_epoch(run_dir) == 1  # the committed epoch is intact
    again = run_gargaml("train", "--resume", "runs/full", "--epochs", "2", "--in-process", cwd=tmp_path)
    assert again.rc == 0, again.out
    assert [int(r["epoch"]) for r in metrics_rows(run_dir)] == [1, 2]
    assert _checkpoint_epoch(run_dir) == 2


def _no_space_under(monkeypatch, root: Path, free: int = 64 * 1024) -> None:
    """shutil.disk_usage reports `free` bytes for paths under `root` (the real figures elsewhere)."""
    real = shutil.disk_usage
    usage = collections.namedtuple("usage", "total used free")

    def disk_usage(path):
        if Path(path).resolve().is_relative_to(root.resolve()):
            return usage(10 * free, 9 * free, free)
        return real(path)
    monkeypatch.setattr(shutil, "disk_usage", disk_usage)


def test_new_run_without_room_is_refused_before_anything_is_written(tmp_path, monkeypatch, capsys):
    from gargaml_learner import cli
    _no_space_under(monkeypatch, tmp_path)
    monkeypatch.chdir(tmp_path)
    rc = cli.main(["train", "--epochs", "1", "--run-dir", "runs/new", *IN_PROCESS])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "error: not enough disk space" in err and "64.0 KB free" in err, err
    assert list(tmp_path.iterdir()) == []


def test_resume_without_room_is_refused_before_anything_changes(tmp_path, existing, monkeypatch, capsys):
    from gargaml_learner import cli
    dirs, before = existing
    _no_space_under(monkeypatch, tmp_path)
    monkeypatch.chdir(tmp_path)
    rc = cli.main(["train", "--resume", "runs/e2e", "--epochs", "3", "--in-process"])
    err = capsys.readouterr().err
    assert rc == 2 and "error: not enough disk space" in err, err
    assert file_hashes(*dirs) == before


def test_bag_repair_on_a_full_disk_is_an_error_line_and_changes_nothing(tmp_path, monkeypatch, capsys):
    from gargaml_learner import cli
    from gargaml_learner.bag import repair as repair_module
    bag = write_string_bag(tmp_path / "b", "/t", n=200)
    split = next(bag.glob("*.mcap"))
    split.write_bytes(split.read_bytes()[:-200])  # truncated: repair rewrites it
    before = file_hashes(bag)

    def fsync(_fd):  # what a full disk does to delayed allocation: the data cannot be placed
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    monkeypatch.setattr(repair_module.os, "fsync", fsync)
    rc = cli.main(["bag", "repair", str(bag)])
    err = capsys.readouterr().err
    assert rc == 1 and "error: cannot write" in err and "No space left on device" in err, err
    assert not list(bag.glob("*.tmp")) and file_hashes(bag) == before


def _experiment_dir(tmp_path: Path) -> Path:
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    (sweep / "manifest.yaml").write_text("name: s\nexperiment: goals\nruns: []\nstate: {}\n")
    return sweep


@pytest.mark.parametrize("command", ["bag info", "bag episodes", "experiment status"])
def test_stdout_on_a_full_disk_is_one_error_line(tmp_path, command):
    target = write_string_bag(tmp_path / "b", "/t", n=50) if command.startswith("bag") else _experiment_dir(tmp_path)
    with open("/dev/full", "w") as full:
        res = subprocess.run(gargaml_argv(*command.split(), target), stdout=full, stderr=subprocess.PIPE, text=True,
                             env=child_env(), cwd=tmp_path, timeout=120)
    assert res.returncode == 1, res.stderr
    assert res.stderr.strip().splitlines() == ["error: cannot write to standard output: No space left on device"]


# ---------------------------------------------------------------------------- item 8: offline resumes
def test_offline_run_with_eval_sim_resumes_exactly(trained, tmp_path):
    ns = unique_ns("offres")
    args = ["--from-bag", str(trained.bag_dir), "--offline-updates", "7", "--eval-sim", "--sim-namespace", ns]
    first = run_gargaml("train", "--epochs", "1", "--run-dir", "runs/off", *args, *TINY, cwd=tmp_path,
                        namespace=ns)
    assert first.rc == 0, first.out
    res = run_gargaml("train", "--resume", "runs/off", "--epochs", "2", "--no-progress", cwd=tmp_path, namespace=ns)
    assert res.rc == 0 and "Traceback" not in res.out, res.out
    assert f"[train] simulators: {ns}" in res.out  # evaluated on a simulator again
    rows = metrics_rows(tmp_path / "runs" / "off")
    updates = [int(r["grad_updates"]) for r in rows]
    assert len(rows) == 2 and updates[1] - updates[0] == updates[0] == 7, updates
    assert rows[1]["test_success"] not in ("", "nan")


def test_resume_may_not_change_the_offline_updates(tmp_path, existing):
    dirs, before = existing
    res = run_gargaml("train", "--resume", "runs/e2e", "--epochs", "3", "--offline-updates", "9", cwd=tmp_path)
    assert_clean_error(res, "drop --offline-updates", rc=2)
    assert file_hashes(*dirs) == before


@pytest.mark.parametrize("extra", [["--offline-updates", "0", "--from-bag", "BAG"], ["--offline-updates", "5"]])
def test_offline_updates_need_a_positive_count_and_from_bag(trained, tmp_path, extra):
    extra = [str(trained.bag_dir) if a == "BAG" else a for a in extra]
    res = run_gargaml("train", "--epochs", "1", "--run-dir", "runs/o", *extra, *TINY, cwd=tmp_path)
    assert_clean_error(res, "--offline-updates", "with --from-bag", rc=2)
    assert not (tmp_path / "runs").exists()


# ---------------------------------------------------------------------------- item 9: checks up front
@pytest.mark.parametrize("damage", ["missing", "truncated"])
def test_bag_that_does_not_match_the_checkpoint_is_refused_before_a_simulator_starts(tmp_path, existing, damage):
    dirs, _ = existing
    bag = tmp_path / "bags" / "e2e"
    if damage == "missing":  # the checkpoint says 2 epochs, the bag holds 1
        (bag / "e2e_1.mcap").unlink()
    else:                    # a middle split cut short
        data = (bag / "e2e_0.mcap").read_bytes()
        (bag / "e2e_0.mcap").write_bytes(data[:len(data) // 2])
    before = file_hashes(*dirs)
    ns = unique_ns("mismatch")
    res = run_gargaml("train", "--resume", "runs/e2e", "--epochs", "3", "--sim-namespace", ns, cwd=tmp_path,
                      namespace=ns)
    assert_clean_error(res, "the checkpoint is at epoch 2", "e2e_1.mcap is missing" if damage == "missing"
                       else "e2e_0.mcap: incomplete", rc=2)
    assert "[train] simulators:" not in res.out
    assert file_hashes(*dirs) == before


def test_run_dir_equal_to_bag_dir_is_refused_before_anything_is_written(tmp_path):
    res = run_gargaml("train", "--epochs", "1", "--run-dir", "out", "--bag-dir", "out", *TINY, cwd=tmp_path)
    assert_clean_error(res, "--bag-dir out and --run-dir out", rc=2)
    assert "--overwrite" not in res.out and "[train] simulators:" not in res.out
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------- item 10: signals, pipes, stalls
def _wait_for_rows(run_dir: Path, n: int, proc: subprocess.Popen, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while len(metrics_rows(run_dir)) < n:
        assert proc.poll() is None, "the run ended early"
        assert time.monotonic() < deadline, f"{n} epoch(s) did not finish in time"
        time.sleep(0.05)


def test_sighup_stops_at_a_safe_point_like_sigterm(tmp_path, children):
    log = tmp_path / "train.log"
    with open(log, "w") as out:
        proc = children.start(gargaml_argv("train", "--epochs", "50", "--run-dir", "runs/hup", *IN_PROCESS),
                              env=child_env(), cwd=tmp_path, stdout=out, stderr=subprocess.STDOUT)
    run_dir = tmp_path / "runs" / "hup"
    _wait_for_rows(run_dir, 1, proc)
    proc.send_signal(signal.SIGHUP)
    assert proc.wait(timeout=60) == 130, log.read_text()
    assert "[train] interrupted at epoch" in log.read_text()
    assert _checkpoint_epoch(run_dir) == len(metrics_rows(run_dir)) >= 1  # committed, resumable


def test_train_piped_into_head_goes_on_training(tmp_path):
    cmd = " ".join(gargaml_argv("train", "--epochs", "2", "--run-dir", "runs/head", *IN_PROCESS))
    res = subprocess.run(["bash", "-c", f"{cmd} | head -1; exit ${{PIPESTATUS[0]}}"], capture_output=True,
                         text=True, env=child_env(), cwd=tmp_path, timeout=300)
    assert res.returncode == 0, res.stderr
    assert len(res.stdout.splitlines()) == 1 and "Traceback" not in res.stderr, res.stderr
    run_dir = tmp_path / "runs" / "head"
    assert [int(r["epoch"]) for r in metrics_rows(run_dir)] == [1, 2] and _checkpoint_epoch(run_dir) == 2


STALL_S = 30.0


def test_learner_stopped_longer_than_the_sim_timeout_is_not_a_simulator_failure(tmp_path, children):
    ns = unique_ns("stall")
    log = tmp_path / "train.log"
    with open(log, "w") as out:
        proc = children.start(gargaml_argv("train", "--epochs", "3", "--run-dir", "runs/stall", "--sim-namespace",
                                           ns, "--sim-timeout", "5", *TINY), env=child_env(), cwd=tmp_path,
                              stdout=out, stderr=subprocess.STDOUT)
    try:
        run_dir = tmp_path / "runs" / "stall"
        _wait_for_rows(run_dir, 1, proc)
        time.sleep(0.3)  # inside epoch 2: stepping the simulator, waiting for its replies
        os.kill(proc.pid, signal.SIGSTOP)
        time.sleep(STALL_S)  # past the simulator timeout and the DDS lease (~20 s)
        os.kill(proc.pid, signal.SIGCONT)
        rc = proc.wait(timeout=120)
    finally:
        kill_sims(ns)
    out = log.read_text()
    assert rc == 0, out
    assert "simulator failure" not in out and "recovery" not in out, out
    assert [int(r["epoch"]) for r in metrics_rows(run_dir)] == [1, 2, 3]


def test_run_attached_to_a_lockstep_simulator_says_so_at_once(trained, tmp_path, children):
    ns = unique_ns("lockrun")
    sim = children.start(gargaml_argv("sim", "--namespace", ns, "--seed", "0"), env=child_env(), cwd=tmp_path)
    for line in sim.stdout:  # the node is up once it says its mode
        if "mode lockstep" in line:
            break
    assert sim.poll() is None
    res = run_gargaml("run", "--attach", "--namespace", ns, "--checkpoint", str(trained.run_dir / "policy.pt"),
                      cwd=tmp_path, timeout=120)
    assert_clean_error(res, "lockstep mode", "--mode realtime", rc=1)
    assert res.wall_s < 45, "waited for the first-observation timeout instead of reading the simulator's mode"


def test_a_stall_inside_the_wait_for_a_reply_is_not_a_timeout_and_a_lost_reply_is_asked_again():
    """The learner's own stall (here: 3 s inside the client's wait loop, past its 2 s timeout) moves
    the deadline; the reply that arrived meanwhile is dropped once (as a DDS lease expiry can lose
    it), so the client asks again and the node answers the repeat without stepping twice: the
    states stay equal to an in-process FetchVecEnv's."""
    import numpy as np
    from fetch_sim_node.sim import FetchVecEnv
    from gargaml_learner.ros.sim_client import RosSimClient
    from gargaml_learner.ros.sim_processes import start_sim_process, stop_sim_process

    ns = unique_ns("stallwait")
    proc = start_sim_process(ns, task="FetchReach", num_envs=1, seed=0)
    stall = {"armed": False, "restore_at": None, "expect": None, "dropped": 0}

    def learner_stalls(*_):
        if stall["armed"]:
            stall["armed"] = False
            link = env.links[0]
            time.sleep(3.0)
            stall["expect"], link.expect = link.expect, 0  # the reply that arrived is lost
            stall["restore_at"] = time.monotonic() + 0.5
        elif stall["restore_at"] is not None and time.monotonic() > stall["restore_at"]:
            env.links[0].expect, stall["restore_at"] = stall["expect"], None

    try:
        with RosSimClient([ns], timeout=2.0, connect_timeout=60, interrupt=learner_stalls) as env:
            ref = FetchVecEnv(1, "FetchReach", seed=0)
            o1, o2 = env.reset(seed=5), ref.reset(seed=5)
            rng = np.random.default_rng(0)
            for t in range(6):
                stall["armed"] = t in (1, 4)
                a = rng.uniform(-1, 1, size=(1, 4))
                (o1, _, _), (o2, _, _) = env.step(a), ref.step(a)
                for k in o2:
                    np.testing.assert_array_equal(o1[k], o2[k])
            np.testing.assert_array_equal(env.episode_step, ref.episode_step)
    finally:
        stop_sim_process(proc)

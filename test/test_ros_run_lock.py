"""One process per run directory and per bag directory (issue 22, item 3).

`gargaml train` holds an flock on its run and bag directories for its whole life
(ros/run_lock.py). A second process on either exits 2 with one line naming the
holder's pid and writes nothing; a lock whose holder died does not block.
"""
from __future__ import annotations

import os
import signal
import subprocess
import time
from contextlib import ExitStack

import pytest

from gargaml_learner.ros.run_lock import DirectoryInUse, lock_holder, locked_directory
from train_support import (TINY, assert_clean_error, child_env, existing, file_hashes,  # noqa: F401
                                gargaml_argv, kill_sims, metrics_rows, run_gargaml, stop_group, trained,
                                unique_ns)

HOLD = ("import sys, time\n"
        "from gargaml_learner.ros.run_lock import locked_directory\n"
        "with locked_directory(sys.argv[1]):\n"
        "    print('held', flush=True)\n"
        "    time.sleep(600)\n")


def hold(children, path) -> subprocess.Popen:
    """A process holding the lock of `path` (as a running `gargaml train` does) until killed."""
    proc = children.python("-c", HOLD, str(path), env=child_env())
    assert proc.stdout.readline().strip() == "held", proc.stdout.read()
    return proc


def kill(proc: subprocess.Popen) -> None:
    """SIGKILL: no clean-up of its own, the kernel drops its lock."""
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)


# ---------------------------------------------------------------------------- the lock itself
def test_lock_is_exclusive_names_its_holder_and_dies_with_it(tmp_path, children):
    d = tmp_path / "run"
    holder = hold(children, d)
    assert lock_holder(d) == holder.pid
    with pytest.raises(DirectoryInUse, match=f"is in use by pid {holder.pid}$"):
        with locked_directory(d):
            pass
    kill(holder)
    assert lock_holder(d) is None
    with locked_directory(d):  # the dead holder does not block
        assert lock_holder(d) == os.getpid()
    assert lock_holder(d) is None
    assert list(d.iterdir()) == []  # no lock file: an empty run directory stays empty


def test_the_lock_is_not_inherited_by_child_processes(tmp_path):
    """A simulator child that outlives its learner must not keep the run locked."""
    d = tmp_path / "run"
    with locked_directory(d):
        child = subprocess.Popen(["sleep", "60"])
    try:
        assert lock_holder(d) is None
        with locked_directory(d):
            pass
    finally:
        child.kill()
        child.wait()


# ---------------------------------------------------------------------------- gargaml train
def test_second_resume_of_a_running_run_exits_2_naming_its_pid(tmp_path, existing):
    """Two `--resume` of one run: the second is refused while the first trains, and the first
    ends with each epoch once (both exited 0 before, with wrong metrics and a mixed bag)."""
    ns = unique_ns("lock")
    log = tmp_path / "first.log"
    with open(log, "w") as out:
        # 8 epochs: time for the second process to start and reach the lock while the first trains
        first = subprocess.Popen(gargaml_argv("train", "--resume", "runs/e2e", "--epochs", "8", "--sim-namespace", ns,
                                              "--no-progress"),
                                 cwd=tmp_path, env=child_env(), stdout=out, stderr=subprocess.STDOUT,
                                 start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while "[train] resuming runs/e2e" not in log.read_text():
            assert first.poll() is None and time.monotonic() < deadline, log.read_text()
            time.sleep(0.05)
        second = run_gargaml("train", "--resume", "runs/e2e", "--epochs", "8", "--sim-namespace", unique_ns("lock2"),
                             "--no-progress", cwd=tmp_path, timeout=60)
        assert_clean_error(second, f"error: run directory runs/e2e is in use by pid {first.pid}", rc=2)
        assert len(second.out.strip().splitlines()) == 1 and "[train] simulators:" not in second.out
        assert first.wait(timeout=180) == 0, log.read_text()
    finally:
        stop_group(first)
        kill_sims(ns)
    assert [int(r["epoch"]) for r in metrics_rows(tmp_path / "runs" / "e2e")] == list(range(1, 9))


def test_new_run_on_a_directory_in_use_is_refused_and_writes_nothing(tmp_path, children):
    """The probe before the emptiness check: "in use by pid N", not "not empty" (and an empty
    directory held by another run is refused, not trained into)."""
    held = tmp_path / "runs" / "new"
    holder = hold(children, held)
    ns = unique_ns("lock")
    res = run_gargaml("train", "--epochs", "1", "--run-dir", "runs/new", "--sim-namespace", ns, *TINY,
                      cwd=tmp_path, namespace=ns)
    assert_clean_error(res, f"run directory runs/new is in use by pid {holder.pid}", rc=2)
    assert "[train] simulators:" not in res.out
    assert list(held.iterdir()) == [] and not (tmp_path / "bags").exists()


def test_resume_with_its_bag_directory_in_use_is_refused(tmp_path, existing, children):
    dirs, before = existing
    holder = hold(children, tmp_path / "bags" / "e2e")
    ns = unique_ns("lock")
    res = run_gargaml("train", "--resume", "runs/e2e", "--epochs", "3", "--sim-namespace", ns, "--no-progress",
                      cwd=tmp_path, namespace=ns)
    assert_clean_error(res, f"bags/e2e is in use by pid {holder.pid}", "bag directory", rc=2)
    assert "[train] simulators:" not in res.out
    assert file_hashes(*dirs) == before


def test_a_killed_holder_does_not_block_and_the_plan_holds_the_locks(tmp_path, existing, children):
    """After the holder is SIGKILLed the run resolves (its plan taken under the locks, here in
    this process); while this process holds them, a `gargaml train --resume` names this pid."""
    from gargaml_learner.cli import build_parser
    from gargaml_learner.ros.train_plan import resolve_plan
    run_dir = tmp_path / "runs" / "e2e"
    kill(hold(children, run_dir))
    args = build_parser(only="train").parse_args(["train", "--resume", str(run_dir), "--epochs", "3"])
    with ExitStack() as locks:
        plan = resolve_plan(args, locks)
        assert plan.resume_epoch == 2
        assert lock_holder(run_dir) == lock_holder(tmp_path / "bags" / "e2e") == os.getpid()
        res = run_gargaml("train", "--resume", "runs/e2e", "--epochs", "3", "--no-progress", cwd=tmp_path, timeout=60)
        assert_clean_error(res, f"run directory runs/e2e is in use by pid {os.getpid()}", rc=2)
    assert lock_holder(run_dir) is None


def test_experiment_runner_locks_do_not_conflict(tmp_path):
    """The experiment runner's per-run lock is a file under experiments/<sweep>/locks/, passed
    to its `gargaml train` child: another file than the run directory the child locks."""
    from gargaml_learner.experiment.runner import try_lock
    run_dir = tmp_path / "experiments" / "s" / "runs" / "r"
    fd = try_lock(tmp_path / "experiments" / "s" / "locks" / "r.lock")
    try:
        with locked_directory(run_dir):
            pass
    finally:
        os.close(fd)

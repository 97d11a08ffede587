"""`gargaml goal` against a running `gargaml sim`, and `gargaml run` of a trained checkpoint."""
from __future__ import annotations

import queue
import re
import threading
import time

import pytest

from train_support import (assert_clean_error, child_env, gargaml_argv, run_gargaml, sim_pids,  # noqa: F401
                                trained, unique_ns)

pytestmark = pytest.mark.ros


def _wait_for_line(proc, pattern: str, timeout: float) -> list[str]:
    lines: queue.Queue = queue.Queue()

    def pump():
        for line in proc.stdout:
            lines.put(line)
    threading.Thread(target=pump, daemon=True).start()
    seen: list[str] = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            line = lines.get(timeout=0.1)
        except queue.Empty:
            if proc.poll() is not None:
                break
            continue
        seen.append(line)
        if re.search(pattern, line):
            return seen
    raise AssertionError(f"no {pattern!r} within {timeout} s:\n{''.join(seen)}")


def test_goal_set_and_refused_against_gargaml_sim(tmp_path, children):
    ns = unique_ns("goal")
    sim = children.start(gargaml_argv("sim", "--namespace", ns, "--seed", "0"), env=child_env(), cwd=tmp_path)
    _wait_for_line(sim, r"mode lockstep", 60)

    ok = run_gargaml("goal", "1.30", "0.75", "0.60", "--namespace", ns, cwd=tmp_path, timeout=60)
    assert ok.rc == 0, ok.out
    assert re.search(r"goal set: \(1\.3, 0\.75, 0\.6\) \(task FetchReach, distance [0-9.]+ m\)", ok.out), ok.out

    far = run_gargaml("goal", "5", "5", "5", "--namespace", ns, "--timeout", "10", cwd=tmp_path, timeout=60)
    assert_clean_error(far, "refused", "outside the FetchReach workspace", rc=1)
    assert far.wall_s < 9, "the refusal should be reported at once, not after the timeout"

    # a goal in the workspace still works after a refusal
    again = run_gargaml("goal", "1.25", "0.70", "0.50", "--namespace", ns, cwd=tmp_path, timeout=60)
    assert again.rc == 0 and "goal set" in again.out, again.out

    nan = run_gargaml("goal", "nan", "0.7", "0.5", "--namespace", ns, cwd=tmp_path, timeout=60)
    assert nan.rc == 2 and "not finite" in nan.out, nan.out
    assert sim.poll() is None  # the simulator survived all of it


def test_run_policy_of_trained_checkpoint_live(trained, tmp_path):
    ns = unique_ns("run")
    ckpt = trained.run_dir / "checkpoints" / "last.pt"
    res = run_gargaml("run", "--checkpoint", str(ckpt), "--duration", "4", "--namespace", ns,
                      cwd=tmp_path, timeout=90, namespace=ns)
    assert res.rc == 0, res.out
    assert "Traceback" not in res.out
    assert f"via {ns} (realtime 25 Hz)" in res.out
    assert re.search(r"\[run\] new goal \(", res.out), res.out
    distances = re.findall(r"\[run\] step +(\d+) distance ([0-9.]+) m success (True|False)", res.out)
    assert len(distances) >= 2, res.out  # printed once per second
    steps = int(re.search(r"\[run\] (\d+) steps, \d+/\d+ goals reached", res.out).group(1))
    assert steps >= 25, res.out  # ~25 Hz for ~4 s (generous: the simulator starts meanwhile)
    assert sim_pids(ns) == []  # the realtime simulator it started is stopped


def test_run_with_corrupt_checkpoint_is_a_clear_error(trained, tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes((trained.run_dir / "checkpoints" / "last.pt").read_bytes()[:5000])
    ns = unique_ns("runbad")
    res = run_gargaml("run", "--checkpoint", str(bad), "--duration", "4", "--namespace", ns,
                      cwd=tmp_path, timeout=60, namespace=ns)
    assert_clean_error(res, "not a readable GARGAML checkpoint", rc=2)
    missing = run_gargaml("run", "--checkpoint", "nope.pt", "--duration", "1", cwd=tmp_path, timeout=60)
    assert_clean_error(missing, "nope.pt", rc=2)


def test_train_attached_to_gargaml_sim_and_resume_reattaches(tmp_path, children):
    """The walk-through: `gargaml sim` in one terminal, `gargaml train --attach NS` in another.
    The attached simulator is used (its env count), not stopped; --resume attaches again."""
    import yaml

    from train_support import TINY, metrics_rows

    ns = unique_ns("attach")
    sim = children.start(gargaml_argv("sim", "--namespace", ns, "--num-envs", "2", "--seed", "5"),
                         env=child_env(), cwd=tmp_path)
    _wait_for_line(sim, r"mode lockstep", 60)
    res = run_gargaml("train", "--attach", ns, "--epochs", "1", "--run-dir", "runs/att", *TINY, cwd=tmp_path)
    assert res.rc == 0, res.out
    assert f"[train] simulators: {ns} (attached)" in res.out
    assert sim.poll() is None  # still running: not the run's to stop
    info = yaml.safe_load((tmp_path / "runs" / "att" / "run.yaml").read_text())
    assert info["attached"] is True and info["namespaces"] == [ns]
    assert not list((tmp_path / "runs" / "att").glob("sim*.log"))

    again = run_gargaml("train", "--resume", "runs/att", "--epochs", "2", "--no-progress", cwd=tmp_path)
    assert again.rc == 0, again.out
    assert f"[train] simulators: {ns} (attached)" in again.out
    assert [int(r["epoch"]) for r in metrics_rows(tmp_path / "runs" / "att")] == [1, 2]
    assert sim.poll() is None


def test_attached_simulator_that_goes_away_is_waited_for(tmp_path, children):
    """An attached simulator killed mid-run and started again by its owner: the learner says it
    waits for it, re-attaches, and continues from the last checkpoint to the end of the run."""
    from train_support import TINY, metrics_rows, stop_group

    ns = unique_ns("reattach")
    sim_args = gargaml_argv("sim", "--namespace", ns, "--num-envs", "2", "--seed", "5")
    sim = children.start(sim_args, env=child_env(), cwd=tmp_path)
    _wait_for_line(sim, r"mode lockstep", 60)
    run_dir = tmp_path / "runs" / "re"
    state = {"killed": False, "restarted": False, "t": 0.0}

    def owner(proc):  # kills its simulator once epoch 1 is done, starts it again 3 s later
        if not state["killed"] and len(metrics_rows(run_dir)) >= 1:
            stop_group(sim, timeout=0.0)
            state.update(killed=True, t=time.monotonic())
        elif state["killed"] and not state["restarted"] and time.monotonic() - state["t"] > 3.0:
            children.start(sim_args, env=child_env(), cwd=tmp_path)
            state["restarted"] = True

    res = run_gargaml("train", "--attach", ns, "--epochs", "3", "--run-dir", "runs/re", "--sim-timeout", "2",
                      *TINY, cwd=tmp_path, watch=owner, timeout=240)
    assert state["killed"] and state["restarted"]
    assert res.rc == 0, res.out
    assert "Traceback" not in res.out
    assert "waiting for the attached simulators and resuming from the last checkpoint (recovery 1/3)" in res.out
    assert [int(r["epoch"]) for r in metrics_rows(run_dir)] == [1, 2, 3]

"""`gargaml experiment`: sweeps of real (tiny) `gargaml train` runs on FetchReach.

Each sweep is a child process of the test (the `children` fixture stops it); its
train processes die with it (parent-death signal), which one test checks by
SIGKILLing the runner. Runs are in-process (no ROS) except in the ROS test.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from conftest import ChildProcesses
from train_support import EXPERIMENT_CLI, csv_rows, run_experiment
from gargaml_learner.experiment.stats import GRID_POINTS

# --allow-dirty: these tests run the code under test, the working tree as is, not a pinned worktree of
# this repository (test_experiment_pin.py tests the pinning, in a scratch repository)
TINY = ["--preset", "fast", "--epochs", "1", "--set", "episodes_per_epoch=4", "--set", "gradient_updates=5",
        "--set", "eval_episodes=2", "--reps", "200", "--allow-dirty"]


def _manifest(work: Path) -> dict:
    return yaml.safe_load((work / "manifest.yaml").read_text())


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state not in ("Z", "X")


@pytest.fixture(scope="module")
def reach_sweep(tmp_path_factory):
    """Experiment 1 on FetchReach, 2 seeds x {sac_her, gargaml}, 1 tiny epoch, 2 jobs, in-process."""
    base = tmp_path_factory.mktemp("goals")
    work, results = base / "work", base / "results"
    args = ["goals", "--tasks", "FetchReach", "--seeds", "1", "2", *TINY, "--jobs", "2", "--in-process",
            "--sweep-dir", str(work), "--results-dir", str(results), "--name", "reach-tiny"]
    group = ChildProcesses()
    try:
        t0 = time.monotonic()
        rc, out = run_experiment(group, *args)
        wall = time.monotonic() - t0
    finally:
        group.stop_all()
    return {"args": args, "work": work, "results": results, "rc": rc, "out": out, "wall": wall}


def _p_of_improvement(x: list[float], y: list[float]) -> float:
    """P(X > Y) by its definition: over every pair, 1 where x wins, 1/2 where they tie."""
    return sum((a > b) + 0.5 * (a == b) for a in x for b in y) / (len(x) * len(y))


# ---------------------------------------------------------------------------- experiment 1
def test_evaluate_gives_gargamls_probability_of_improvement_on_the_finals():
    """P(GARGAML > SAC+HER) on the 100-episode finals, the way improvement.csv orders the pair, whatever
    order the sweep lists its runs in (goals-fair's PickAndPlace finals: P = 17.5 / 25)."""
    from gargaml_learner.experiment.evaluate import final_eval_improvement, improvement_table
    finals = {"sac_her": [0.88, 0.85, 0.92, 0.93, 0.94], "gargaml": [0.99, 0.99, 0.75, 0.92, 0.97]}
    rows = [{"figure": "fig2", "panel": "FetchPickAndPlace", "method": m, "seed": 101 + i, "success": v}
            for i in range(5) for m in ("sac_her", "gargaml") for v in [finals[m][i]]]
    (imp,) = final_eval_improvement(rows, reps=200)
    assert (imp["x"], imp["y"], imp["n_x"], imp["n_y"]) == ("gargaml", "sac_her", 5, 5)
    assert imp["p"] == pytest.approx(_p_of_improvement(finals["gargaml"], finals["sac_her"])) == pytest.approx(0.70)
    assert imp["ci_low"] <= imp["p"] <= imp["ci_high"]
    assert "| fig2 | PickAndPlace | P(GARGAML > SAC+HER) = 0.70 | [" in improvement_table([imp])
    (kept,) = final_eval_improvement(rows, reps=200, order=None)       # compare's arms: the rows' order
    assert (kept["x"], kept["y"], kept["p"]) == ("sac_her", "gargaml", pytest.approx(0.30))


def test_evaluate_recomputes_the_final_table_from_the_committed_policies(reach_sweep, children):
    """`gargaml experiment evaluate results/<sweep>` restores each run's committed policy.pt (no
    checkpoint needed) and gives the same success on fresh episodes as the run's own training
    checkpoint; rerun, it reproduces final_eval.csv and the printed table exactly."""
    from gargaml_learner.envs import resume_in_process
    assert reach_sweep["rc"] == 0, reach_sweep["out"]
    results, work = reach_sweep["results"], reach_sweep["work"]
    outs = []
    for _ in range(2):
        rc, out = run_experiment(children, "evaluate", str(results), "--episodes", "4", "--reps", "200")
        assert rc == 0, out
        outs.append((out.split("Final success", 1)[1], (results / "final_eval.csv").read_text()))
    assert outs[0] == outs[1]
    rows = csv_rows(results / "final_eval.csv")
    assert sorted(r["run"] for r in rows) == sorted(f"{a}-Reach-s{s}" for s in (1, 2) for a in ("sac_her", "gargaml"))
    for r in rows:
        full = resume_in_process(work / "runs" / r["run"], write_metrics=False)
        assert float(r["success"]) == full.evaluate(task="FetchReach", episodes=4, seed=int(r["eval_seed"]))
        assert int(r["env_steps"]) == full.env_steps and r["episodes"] == "4"
    assert "| fig2 | Reach | SAC+HER |" in outs[0][0] and "s1 " in outs[0][0] and "s2 " in outs[0][0]
    (imp,) = json.loads((results / "final_eval_improvement.json").read_text())["improvement"]
    finals = {m: [float(r["success"]) for r in rows if r["run"].startswith(m)] for m in ("gargaml", "sac_her")}
    assert (imp["x"], imp["y"]) == ("gargaml", "sac_her")
    assert imp["p"] == pytest.approx(_p_of_improvement(finals["gargaml"], finals["sac_her"]))
    assert f"| fig2 | Reach | P(GARGAML > SAC+HER) = {imp['p']:.2f} |" in outs[0][0]
    rc, out = run_experiment(children, "evaluate", str(work / "nothing"))
    assert rc == 2 and out.strip().startswith("error:") and "Traceback" not in out


def test_goals_sweep_produces_runs_table_plots_and_summary(reach_sweep):
    assert reach_sweep["rc"] == 0, reach_sweep["out"]
    results, work = reach_sweep["results"], reach_sweep["work"]
    names = [f"{a}-Reach-s{s}" for s in (1, 2) for a in ("sac_her", "gargaml")]
    for name in names:
        rows = csv_rows(results / name / "metrics.csv")
        assert [r["epoch"] for r in rows] == ["1"], name
        cfg = yaml.safe_load((results / name / "config.yaml").read_text())
        assert cfg["algorithm"] == name.split("-")[0] and cfg["seed"] == int(name[-1])
        assert (cfg["train_goal_split"], cfg["eval_goal_split"]) == ("train", "test")     # zones A-C / D
        info = json.loads((results / name / "run.json").read_text())
        assert info["epochs"] == 1 and info["process_wall_time_s"] > 0 and info["machine"]["cores"]
        # small files only: no checkpoint or bag in the results folder
        assert sorted(p.name for p in (results / name).iterdir()) == ["config.yaml", "metrics.csv", "policy.pt",
                                                                     "run.json"]
        assert (results / name / "policy.pt").stat().st_size < 1_000_000
        # what ran, resolved: not `auto`, and the same update path for both algorithms
        assert info["execution"] == [{"from_epoch": 0, "precision": "float32", "sac_update": "autograd",
                                      **({"meta_gradient": "first-order"} if "gargaml" in name else {})}]
        # TensorBoard events next to the run's metrics.csv
        assert list((work / "runs" / name).glob("events.out.tfevents.*")), name
    assert cfg["algorithm"] == "gargaml" and cfg["train_tasks"] == ["FetchReach"]
    stats = {(r["figure"], r["panel"], r["method"]): r for r in csv_rows(results / "stats.csv")}
    assert set(stats) == {("fig2", "FetchReach", "sac_her"), ("fig2", "FetchReach", "gargaml")}
    for r in stats.values():
        assert r["n_runs"] == "2" and 0 <= float(r["final_ci_low"]) <= float(r["final_iqm"]) <= float(r["final_ci_high"]) <= 1
    imp = csv_rows(results / "improvement.csv")
    assert {(r["x"], r["y"], r["metric"]) for r in imp} == {("gargaml", "sac_her", "final"), ("gargaml", "sac_her", "auc")}
    assert len(csv_rows(results / "curves.csv")) == 2 * GRID_POINTS   # 2 methods x the panel's env-step grid
    assert (results / "fig2.png").stat().st_size > 10_000 and (results / "fig2_iqm.png").is_file()
    summary = (results / "summary.md").read_text()
    assert "4 of 4 runs finished" in summary and "| FetchReach | SAC+HER | 2 |" in summary
    assert "gargaml experiment goals" in summary                     # the exact command
    # each concurrently running run had its own ROS domain, none the test session's own
    m = _manifest(work)
    domains = [a["domain"] for n in names for a in m["state"][n]["attempts"]]
    assert domains[0] != domains[1] and domains[2] != domains[3]
    assert int(os.environ["ROS_DOMAIN_ID"]) not in domains


def test_rerun_skips_finished_runs_also_from_committed_results_only(reach_sweep, children):
    assert reach_sweep["rc"] == 0, reach_sweep["out"]
    work, results = reach_sweep["work"], reach_sweep["results"]
    metrics = results / "sac_her-Reach-s1" / "metrics.csv"
    before = metrics.stat().st_mtime_ns
    rc, out = run_experiment(children, *reach_sweep["args"], "--no-report")
    assert rc == 0, out
    assert "4 finished, 0 to run" in out and out.count("skip ") == 4 and "start " not in out
    assert all(len(s["attempts"]) == 1 for s in _manifest(work)["state"].values())
    assert metrics.stat().st_mtime_ns == before
    # another session: only the committed results folder is there (no working directory)
    moved = work.with_name("work-gone")
    work.rename(moved)
    try:
        rc, out = run_experiment(children, *reach_sweep["args"], "--no-report")
        assert rc == 0 and "4 finished, 0 to run" in out and "start " not in out, out
    finally:
        shutil.rmtree(work)
        moved.rename(work)
    # the same sweep name with other settings is refused, nothing started
    other = [a if a != "gradient_updates=5" else "gradient_updates=6" for a in reach_sweep["args"]]
    rc, out = run_experiment(children, *other)
    assert rc == 2 and "defined with other settings" in out and "start " not in out, out


def test_killed_sweep_continues_without_repeating_finished_runs(tmp_path, children):
    work, results = tmp_path / "work", tmp_path / "results"
    args = ["goals", "--tasks", "FetchReach", "--algos", "sac_her", "--seeds", "1", "2", "--preset", "fast",
            "--epochs", "3", "--set", "episodes_per_epoch=4", "--set", "gradient_updates=100",
            "--set", "eval_episodes=2", "--jobs", "1", "--in-process", "--no-report", "--allow-dirty",
            "--sweep-dir", str(work), "--results-dir", str(results)]
    runner = children.start([*EXPERIMENT_CLI, *args])
    ckpt = work / "runs" / "sac_her-Reach-s2" / "checkpoints" / "last.pt"
    deadline = time.monotonic() + 180
    while not ckpt.is_file():          # run 1 finished, run 2 has finished its first epoch
        assert runner.poll() is None and time.monotonic() < deadline, runner.communicate()[0]
        time.sleep(0.05)
    os.killpg(runner.pid, signal.SIGKILL)
    runner.wait()
    out1 = runner.stdout.read()
    assert "done sac_her-Reach-s1" in out1 and "done sac_her-Reach-s2" not in out1, out1
    # the orphaned train process stops by itself (parent-death signal), at a safe point
    attempt = _manifest(work)["state"]["sac_her-Reach-s2"]["attempts"][-1]
    t0 = time.monotonic()
    while _alive(attempt["pid"]):
        assert time.monotonic() - t0 < 30, "the killed runner's train process is still running"
        time.sleep(0.1)
    done_epochs = len(csv_rows(work / "runs" / "sac_her-Reach-s2" / "metrics.csv"))
    assert 1 <= done_epochs < 3
    # the manifest still says "running" (its runner had no chance to say otherwise); status
    # looks at the run's lock, which nobody holds now
    rc, out = run_experiment(children, "status", str(work))
    assert rc == 0 and "sac_her-Reach-s2" in out, out
    assert "running" not in out and "1 interrupted" in out, out
    s1 = results / "sac_her-Reach-s1" / "metrics.csv"
    s1_before = (s1.read_bytes(), s1.stat().st_mtime_ns)

    rc, out = run_experiment(children, *args)
    assert rc == 0, out
    assert "skip sac_her-Reach-s1 (finished)" in out and "start sac_her-Reach-s1" not in out
    assert "start sac_her-Reach-s2 (resume at epoch" in out and "done sac_her-Reach-s2" in out
    assert (s1.read_bytes(), s1.stat().st_mtime_ns) == s1_before
    state = _manifest(work)["state"]
    assert len(state["sac_her-Reach-s1"]["attempts"]) == 1
    tries = state["sac_her-Reach-s2"]["attempts"]
    assert [t["mode"] for t in tries] == ["new", "resume"] and tries[1]["from_epoch"] >= 1
    assert "--resume" in tries[1]["command"]
    rows = csv_rows(results / "sac_her-Reach-s2" / "metrics.csv")
    assert [r["epoch"] for r in rows] == ["1", "2", "3"]                  # none lost, none repeated
    assert [int(r["env_steps"]) for r in rows] == [400, 800, 1200]
    log = (work / "logs" / "sac_her-Reach-s2.log").read_text()
    assert "[train] interrupted at epoch" in log and "[train] resuming" in log


# ---------------------------------------------------------------------------- experiment 2
def _git(repo: Path, *args) -> str:
    return subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True, check=True).stdout


def test_tasks_sweep_fine_tunes_from_each_init_and_commits(tmp_path, children):
    repo = tmp_path / "repo"
    repo.mkdir()
    _git(repo, "init", "-q")
    _git(repo, "config", "user.email", "t@example.com")
    _git(repo, "config", "user.name", "test")
    (repo / "other.txt").write_text("someone else's uncommitted work\n")
    work, results = tmp_path / "work", repo / "results" / "tasks-tiny"
    base = ["tasks", "--train-tasks", "FetchReach", "FetchPush", "--inits", "gargaml", "scratch", "--seeds", "1",
            *TINY, "--jobs", "2", "--in-process", "--commit", "--sweep-dir", str(work), "--results-dir", str(results),
            "--name", "tasks-tiny"]
    rc, out = run_experiment(children, *base, "--finetune-tasks")
    assert rc == 0, out
    state = _manifest(work)["state"]
    pre_end = state["pretrain-gargaml-s1"]["attempts"][0]["end"]
    assert state["finetune-Slide-from-gargaml-s1"]["attempts"][0]["start"] >= pre_end   # waited for its init
    cfg = yaml.safe_load((results / "finetune-Slide-from-gargaml-s1" / "config.yaml").read_text())
    assert cfg["task"] == "FetchSlide" and cfg["algorithm"] == "sac_her"
    assert cfg["init_checkpoint"] == str((work / "runs" / "pretrain-gargaml-s1" / "checkpoints" / "last.pt").resolve())
    assert yaml.safe_load((results / "finetune-Slide-scratch-s1" / "config.yaml").read_text())["init_checkpoint"] is None
    pre = yaml.safe_load((results / "pretrain-gargaml-s1" / "config.yaml").read_text())
    assert pre["algorithm"] == "gargaml" and pre["train_tasks"] == ["FetchReach", "FetchPush"]
    stats = {(r["figure"], r["panel"], r["method"]) for r in csv_rows(results / "stats.csv")}
    assert {("fig3", "FetchSlide", "gargaml"), ("fig3", "FetchSlide", "scratch"),
            ("fig3_pretrain", "FetchReach", "gargaml")} <= stats
    assert any(r["panel"] == "FetchSlide" and (r["x"], r["y"]) == ("gargaml", "scratch")
               for r in csv_rows(results / "improvement.csv"))
    assert (results / "fig3.png").is_file() and (results / "fig3_pretrain.png").is_file()
    # --commit: one commit per finished run (its small files) and one for the statistics; nothing else
    log = _git(repo, "log", "--format=%s")
    for name in ("pretrain-gargaml-s1", "finetune-Slide-from-gargaml-s1", "finetune-Slide-scratch-s1"):
        assert f"results: tasks-tiny/{name} (1 epochs)" in log
    assert "statistics and figures" in log
    tracked = _git(repo, "ls-files").split()
    assert "other.txt" not in tracked and all(t.startswith("results/tasks-tiny/") for t in tracked)
    assert "results/tasks-tiny/finetune-Slide-scratch-s1/metrics.csv" in tracked
    # each run's small policy is committed with its metrics, and the init's init.pt (what its
    # fine-tuning runs start from); no training checkpoint ever is
    assert "results/tasks-tiny/finetune-Slide-scratch-s1/policy.pt" in tracked
    assert [t for t in tracked if t.endswith("/init.pt")] == ["results/tasks-tiny/pretrain-gargaml-s1/init.pt"]
    assert all(t.endswith(("/policy.pt", "/init.pt")) for t in tracked if t.endswith(".pt"))

    # another session on a fresh machine (only the committed results) asks for fine-tuning on Reach
    # too: the GARGAML init's checkpoint comes back from its init.pt, and it is not run again
    shutil.rmtree(work)
    rc, out = run_experiment(children, *base, "--finetune-tasks", "FetchReach", "--no-report")
    assert rc == 0, out
    assert "skip finetune-Slide-scratch-s1 (finished)" in out and "start finetune-Slide" not in out
    assert "restored pretrain-gargaml-s1's checkpoint from" in out
    assert "start pretrain-gargaml-s1" not in out and "done finetune-Reach-from-gargaml-s1" in out
    assert "done finetune-Reach-scratch-s1" in out
    restored = work / "runs" / "pretrain-gargaml-s1" / "checkpoints" / "last.pt"
    assert restored.read_bytes() == (results / "pretrain-gargaml-s1" / "init.pt").read_bytes()
    ft = yaml.safe_load((results / "finetune-Reach-from-gargaml-s1" / "config.yaml").read_text())
    assert ft["init_checkpoint"] == str(restored.resolve())

    # results from before init.pt existed (none committed): the init is run again first
    shutil.rmtree(work)
    (results / "pretrain-gargaml-s1" / "init.pt").unlink()
    shutil.rmtree(results / "finetune-Reach-from-gargaml-s1")
    rc, out = run_experiment(children, *base, "--finetune-tasks", "FetchReach", "--no-report")
    assert rc == 0, out
    assert "pretrain-gargaml-s1 is finished but its checkpoint is not here" in out
    assert "done pretrain-gargaml-s1" in out and "done finetune-Reach-from-gargaml-s1" in out


# ---------------------------------------------------------------------------- over ROS
@pytest.mark.ros
def test_goals_sweep_over_ros_isolates_each_run(tmp_path, children):
    pytest.importorskip("rclpy")
    work, results = tmp_path / "work", tmp_path / "results"
    rc, out = run_experiment(children, "goals", "--tasks", "FetchReach", "--seeds", "3", *TINY, "--jobs", "2",
                          "--sweep-dir", str(work), "--results-dir", str(results), "--name", "ros-tiny",
                          "--no-report")
    assert rc == 0, out
    logs = {n: (work / "logs" / f"{n}.log").read_text() for n in ("sac_her-Reach-s3", "gargaml-Reach-s3")}
    namespaces = {n: f"/exp_ros_tiny_{n.replace('-', '_')}" for n in logs}
    for name, text in logs.items():
        assert f"[train] simulators: {namespaces[name]} (started as child processes)" in text, text
        assert "[train] done: 1 epochs" in text
        assert "envs, float32)" in text, text  # the precision the run's updates use
    domains = [_manifest(work)["state"][n]["attempts"][0]["domain"] for n in logs]
    assert domains[0] != domains[1]
    assert "ROS_DOMAIN_ID=" in logs["sac_her-Reach-s3"]
    for ns in namespaces.values():       # every simulator stopped with its run
        r = subprocess.run(["pgrep", "-f", f"__ns:={ns}"], capture_output=True, text=True)
        assert r.stdout.strip() == "", f"simulator {ns} still running"


# ---------------------------------------------------------------------------- videos
@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_video_of_a_sweep_checkpoint(reach_sweep, children, tmp_path, suffix):
    from fetch_sim_node.sim.offscreen_gl import explain_no_gl, probe_offscreen_gl
    backend, reasons = probe_offscreen_gl()
    ckpt = reach_sweep["work"] / "runs" / "sac_her-Reach-s1" / "checkpoints" / "last.pt"
    out = tmp_path / f"reach{suffix}"
    proc = children.start([*EXPERIMENT_CLI, "video", str(ckpt), "--out", str(out), "--episodes", "1", "--width", "160",
                           "--height", "120"])
    text, _ = proc.communicate(timeout=180)
    if backend is None:
        assert proc.returncode == 3 and "videos are off" in text and "libosmesa6" in text, text
        pytest.skip(f"no video rendered: {explain_no_gl(reasons)}")
    assert proc.returncode == 0, text
    import imageio.v3 as iio
    import numpy as np
    frames = np.stack(list(iio.imiter(out)))  # MP4: imageio-ffmpeg's encoder (pinned), GIF: pillow
    assert frames.ndim == 4 and frames.shape[1:3] == (120, 160) and len(frames) > 10
    assert len(np.unique(frames[0].reshape(-1, frames.shape[-1]), axis=0)) > 20     # a real picture
    assert not np.array_equal(frames[0], frames[len(frames) // 2])                   # the arm moves
    assert "FetchReach, 1 episodes" in text


@pytest.mark.parametrize("args, needle", [
    (["goals", "--tasks", "FetchReach", "--reps", "0", "--dry-run"], "--reps must be >= 1"),
    (["goals", "--tasks", "FetchReach", "--name", "x" * 300, "--dry-run"], "--name is 300 characters long"),
    (["goals", "--tasks", "FetchReach", "--name", "a/b", "--dry-run"], "--name 'a/b': use letters, digits"),
    (["goals", "--tasks", "FetchReach", "--jobs", "0", "--dry-run"], "--jobs must be >= 1, got 0"),
    (["goals", "--tasks", "FetchReach", "--ray-retries", "-1", "--dry-run"], "--ray-retries must be >= 0"),
    (["goals", "--tasks", "FetchReach", "--seeds", "3", "3", "--dry-run"], "--seeds must be distinct"),
    (["tasks", "--seeds", "-1", "--dry-run"], "--seeds must be distinct non-negative integers, got [-1]"),
    # two refusals at once: the counts are checked first, then the seeds, then the name
    (["goals", "--tasks", "FetchReach", "--seeds", "1", "1", "--jobs", "0", "--dry-run"], "--jobs must be"),
    (["goals", "--tasks", "FetchReach", "--seeds", "1", "1", "--name", "a/b", "--dry-run"], "--seeds must be"),
    (["status", "no-such-sweep"], "no-such-sweep: neither a sweep directory (manifest.yaml) nor a results folder"),
    (["plot", "results/goals-fair", "--reps", "0"], "--reps must be >= 1"),
    (["evaluate", "results/goals-fair", "--episodes", "0"], "--episodes and --reps must be >= 1")])
def test_bad_sweep_arguments_are_one_error_line(children, tmp_path, args, needle):
    """Refused before anything is trained or written: exit 2, one short `error:` line."""
    rc, out = run_experiment(children, *args, "--sweep-dir", str(tmp_path / "w"), "--results-dir",
                          str(tmp_path / "r")) if args[0] in ("goals", "tasks") else run_experiment(children, *args)
    lines = out.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], out
    assert len(lines[0]) < 200 and not (tmp_path / "w").exists() and not (tmp_path / "r").exists()

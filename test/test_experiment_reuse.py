"""`gargaml experiment ... --pin COMMIT --reuse results/<other>`: a finished run of another sweep that is
the same run (same train arguments, same code commit, same simulator mode) is copied, not run again."""
from __future__ import annotations

import json
import subprocess

import pytest
import yaml

from gargaml_learner.experiment.pin import child_argv
from gargaml_learner.experiment.reuse import copy_reused, find_reusable, simulator_mode
from gargaml_learner.experiment.spec import goals_runs, tasks_runs
from gargaml_learner.experiment.sweep import Sweep

from test_experiment_pin import TINY, TINY_SETS, _git, _rows, _run, code_repo  # noqa: F401 (fixture)

COMMIT = "a" * 40
IN_PROCESS = ["gargaml_learner.cli", "train", "--algo", "sac_her", "--in-process", "--no-progress"]
OVER_ROS = ["gargaml_learner.cli", "train", "--algo", "sac_her", "--no-progress"]


def _goals(seeds=(1,), epochs=1):
    return [r.resolve() for r in goals_runs(["FetchReach"], ["sac_her"], list(seeds), preset="fast", epochs=epochs,
                                            sets=TINY_SETS)]


def _tasks(seeds=(1,), epochs=1, inits=("gargaml", "scratch")):
    return tasks_runs(["FetchReach", "FetchPush"], "FetchReach", [], list(inits), list(seeds), preset="fast",
                      epochs=epochs, sets=TINY_SETS)


def _source(root, spec, code_commit=COMMIT, attempts=(IN_PROCESS,), epochs=1):
    """A finished run of sweep `root` (results folder), as the runner publishes it."""
    folder = root / spec.name
    folder.mkdir(parents=True)
    (folder / "config.yaml").write_text(yaml.safe_dump({**spec.config(), "progress": False}, sort_keys=False))
    rows = "".join(f"{e},{400 * e},0.5\n" for e in range(1, epochs + 1))
    (folder / "metrics.csv").write_text("epoch,env_steps,test_success\n" + rows)
    (folder / "policy.pt").write_bytes(b"the actor and normaliser of " + spec.name.encode())
    (folder / "run.json").write_text(json.dumps({
        "name": spec.name, "sweep": root.name, "code_commit": code_commit, "spec": spec.to_dict(),
        "epochs": epochs, "process_wall_time_s": 12.5, "attempts": [{"command": list(c), "wall_s": 12.5}
                                                                   for c in attempts]}))
    (root / "sweep.yaml").write_text(yaml.safe_dump({"name": root.name, "code_commit": code_commit}))
    return folder


def test_settling_options_are_left_out_of_the_pinned_drivers_command():
    argv = ["experiment", "tasks", "--pin", "57aa4b3", "--reuse", "results/a", "--reuse=results/b",
            "--pin=HEAD~1", "--jobs", "2", "--name", "tasks-fair"]
    assert child_argv(argv) == ["experiment", "tasks", "--jobs", "2", "--name", "tasks-fair"]


def test_simulator_mode_of_a_run_is_that_of_every_attempt():
    assert simulator_mode({"attempts": [{"command": IN_PROCESS}, {"command": IN_PROCESS}]}) is True
    assert simulator_mode({"attempts": [{"command": OVER_ROS}]}) is False
    assert simulator_mode({"attempts": [{"command": IN_PROCESS}, {"command": OVER_ROS}]}) is None
    assert simulator_mode({}) is None


def test_only_the_same_finished_run_of_the_same_code_and_mode_is_reused(tmp_path):
    src, results = tmp_path / "results" / "goals-x", tmp_path / "results" / "tasks-x"
    s1, s2, s3, s4 = _goals(seeds=(1, 2, 3, 4))
    _source(src, s1)                                            # the same run
    _source(src, s2, attempts=(IN_PROCESS, OVER_ROS))           # mixed simulator modes
    _source(src, s3, code_commit="b" * 40)                      # other code
    _source(src, s4, epochs=0)                                  # not finished (0 of 1 epochs)
    planned = _tasks(seeds=(1, 2, 3, 4, 5))
    found = find_reusable(planned, results, [src], COMMIT, in_process=True)
    # scratch s1 only: from-gargaml has an init, s2-s4 fail a condition, s5 has no source
    assert [(r.name, r.source.name) for r in found] == [("finetune-Reach-scratch-s1", "sac_her-Reach-s1")]
    assert find_reusable(planned, results, [src], COMMIT, in_process=False) == []     # over ROS here
    assert find_reusable(planned, results, [src], COMMIT + "-dirty", in_process=True) == []
    other_epochs = _tasks(seeds=(1,), epochs=2)                 # --epochs 2: other train arguments
    assert find_reusable(other_epochs, results, [src], COMMIT, in_process=True) == []
    (results / "finetune-Reach-scratch-s1").mkdir(parents=True)  # results here already: never touched
    assert find_reusable(planned, results, [src], COMMIT, in_process=True) == []


def test_a_reused_run_is_a_finished_run_of_the_sweep_with_the_source_files(tmp_path):
    src, results = tmp_path / "results" / "goals-x", tmp_path / "results" / "tasks-x"
    [source_spec] = _goals()
    source = _source(src, source_spec)
    planned = [r.resolve() for r in _tasks(inits=("scratch",))]
    [reuse] = find_reusable(planned, results, [src], COMMIT, in_process=True)
    written = copy_reused(reuse, planned[0], results, "tasks-x", "tasks")
    dst = results / "finetune-Reach-scratch-s1"
    assert sorted(p.name for p in written) == sorted(p.name for p in dst.iterdir())
    for f in ("metrics.csv", "config.yaml", "policy.pt"):
        assert (dst / f).read_bytes() == (source / f).read_bytes()
    info = json.loads((dst / "run.json").read_text())
    assert info["reused_from"] == "goals-x/sac_her-Reach-s1" and info["code_commit"] == COMMIT
    assert info["name"] == "finetune-Reach-scratch-s1" and info["sweep"] == "tasks-x"
    assert info["spec"]["role"] == "finetune" and info["process_wall_time_s"] == 12.5
    sweep = Sweep("tasks-x", "tasks", tmp_path / "work", results, planned, {}, code_commit=COMMIT)
    assert sweep.is_finished("finetune-Reach-scratch-s1")
    assert not list(results.glob(".*.tmp"))


def test_pin_to_an_earlier_commit_and_reuse_its_sweeps_run(tmp_path, children, code_repo):
    """End to end: sweep 1 at commit A; the checkout moves to B; sweep 2 --pin A --reuse sweep 1 copies
    the run both plan, runs A's code for the rest, and commits the copy."""
    repo, _ = code_repo
    first = repo / "results" / "goals-tiny"
    a = _git(repo, "rev-parse", "HEAD")
    rc, out = _run(children, code_repo, "goals", "--tasks", "FetchReach", "--algos", "sac_her", "--seeds", "1",
                   *TINY, "--no-report", "--commit", "--name", "goals-tiny", "--sweep-dir", str(tmp_path / "w1"),
                   "--results-dir", str(first))
    assert rc == 0 and "done sac_her-Reach-s1" in out, out
    (repo / "NOTES").write_text("B\n")
    _git(repo, "add", "NOTES")
    _git(repo, "commit", "-q", "-m", "B")
    b = _git(repo, "rev-parse", "HEAD")
    second = repo / "results" / "tasks-tiny"
    args = ["tasks", "--train-tasks", "FetchReach", "--test-task", "FetchReach", "--finetune-tasks", "none",
            "--inits", "scratch", "--seeds", "1", "2", *TINY, "--commit", "--name", "tasks-tiny",
            "--sweep-dir", str(tmp_path / "w2"), "--results-dir", str(second), "--reuse", str(first)]
    rc, out = _run(children, code_repo, *args, "--dry-run")        # pinned to HEAD, B: not sweep 1's code
    assert rc == 0 and f"pinned to {b[:12]}" in out, out
    assert "--reuse: no run of goals-tiny is the same run as one planned here" in out, out
    assert f"(goals-tiny ran {a[:12]}; --pin {a[:12]} to reuse its runs)" in out, out
    rc, out = _run(children, code_repo, *args, "--pin", a[:10])
    assert rc == 0, out
    assert f"sweep tasks-tiny is pinned to {a[:12]} (this checkout is at {b[:12]})" in out, out
    assert "reuse finetune-Reach-scratch-s1 from goals-tiny/sac_her-Reach-s1 (the same run" in out, out
    assert "skip finetune-Reach-scratch-s1 (finished)" in out and "done finetune-Reach-scratch-s2" in out, out
    for f in ("metrics.csv", "config.yaml", "policy.pt"):
        assert (second / "finetune-Reach-scratch-s1" / f).read_bytes() == (first / "sac_her-Reach-s1" / f).read_bytes()
    assert json.loads((second / "finetune-Reach-scratch-s2" / "run.json").read_text())["code_commit"] == a
    runs = {r["run"]: r for r in _rows(second / "runs.csv")}       # the report names the copy's source
    assert runs["finetune-Reach-scratch-s1"]["reused_from"] == "goals-tiny/sac_her-Reach-s1"
    trained = runs["finetune-Reach-scratch-s2"]
    assert trained["reused_from"] == "" and trained["status"] == "finished"
    assert "| finetune-Reach-scratch-s1 | finished (reused: goals-tiny/sac_her-Reach-s1) |" in \
        (second / "summary.md").read_text()
    log = _git(repo, "log", "--format=%s")
    assert "results: tasks-tiny/finetune-Reach-scratch-s1 reused from goals-tiny/sac_her-Reach-s1 (the same run)" in log
    # the pin stays A: a later --pin of another commit without --repin is refused, nothing written
    rc, out = _run(children, code_repo, *args, "--pin", b)
    assert rc == 2 and f"error: sweep tasks-tiny is pinned to {a[:12]}, not {b[:12]} (--pin)" in out, out
    rc, out = _run(children, code_repo, *args, "--pin", "no-such-ref")
    assert rc == 2 and "error: --pin no-such-ref: not a commit of" in out, out


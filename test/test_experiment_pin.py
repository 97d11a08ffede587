"""`gargaml experiment`: finished means the plan's config and code; one pinned commit per sweep.

Stale results (another config, another code_commit) are not finished and are
moved to superseded/ when the new run lands (and the report ignores them); a
sweep started at commit A keeps running A's code after the checkout moves on to
B (a scratch git repository holding a copy of the packages, in tmp_path); a
dirty src/ is refused. Dry runs are in-process; real runs are tiny in-process
FetchReach runs (about 6 s each).
"""
from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import gargaml_learner
from gargaml_learner.cli import main
from gargaml_learner.core.config import load_config

TINY_SETS = ["episodes_per_epoch=4", "gradient_updates=5", "eval_episodes=2"]
TINY = ["--preset", "fast", "--epochs", "1", *[a for s in TINY_SETS for a in ("--set", s)], "--in-process",
        "--reps", "200"]
CLI = [sys.executable, "-m", "gargaml_learner.cli", "experiment"]
SRC = Path(gargaml_learner.__file__).resolve().parents[2]       # <checkout>/src


def _git(repo: Path, *args) -> str:
    return subprocess.run(["git", "-C", str(repo), "-c", "user.email=t@example.com", "-c", "user.name=test", *args],
                          capture_output=True, text=True, check=True).stdout.strip()


def _dirty_pin() -> str:
    """What `--allow-dirty` records for the code under test (the working tree of this checkout)."""
    return _git(SRC, "rev-parse", "HEAD") + "-dirty"


def _planned(seed: int, **changes) -> dict:
    """The config.yaml a sac_her FetchReach run of TINY saves (with changes)."""
    cfg = load_config("fast", TINY_SETS, algorithm="sac_her", seed=seed, task="FetchReach", epochs=1,
                      train_goal_split="train", eval_goal_split="test").to_dict()
    return {**cfg, "progress": False, **changes}


def _fake_results(folder: Path, config: dict, code_commit: str | None, success: float = 0.123) -> dict[str, bytes]:
    """A finished run's results folder (1 epoch); returns its files' bytes."""
    folder.mkdir(parents=True)
    (folder / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    (folder / "metrics.csv").write_text(f"epoch,env_steps,test_success\n1,400,{success}\n")
    (folder / "run.json").write_text(json.dumps({"name": folder.name, "code_commit": code_commit, "epochs": 1}))
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def _sweep_args(tmp_path: Path, *seeds: int) -> list[str]:
    return ["goals", "--tasks", "FetchReach", "--algos", "sac_her", "--seeds", *map(str, seeds), *TINY,
            "--sweep-dir", str(tmp_path / "work"), "--results-dir", str(tmp_path / "results"), "--name", "pin-tiny"]


def _in_process(capsys, *args) -> tuple[int, str]:
    rc = main(["experiment", *args])
    out = capsys.readouterr()
    return rc, out.out + out.err


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# ---------------------------------------------------------------------------- stale results
def test_dry_run_does_not_call_results_of_another_config_or_code_finished(tmp_path, capsys):
    results = tmp_path / "results"
    pin = _dirty_pin()
    _fake_results(results / "sac_her-Reach-s1", _planned(1, gradient_updates=7, batch_size=64), pin)
    _fake_results(results / "sac_her-Reach-s2", _planned(2), "0" * 40)           # other code
    _fake_results(results / "sac_her-Reach-s3", _planned(3, epochs=30), pin)     # the plan (more epochs)
    rc, out = _in_process(capsys, *_sweep_args(tmp_path, 1, 2, 3), "--dry-run", "--allow-dirty")
    assert rc == 0, out
    rows = {line.split()[0]: line for line in out.splitlines() if line.startswith("  sac_her")}
    assert "stale, new" in rows["sac_her-Reach-s1"] and "stale, new" in rows["sac_her-Reach-s2"], out
    assert "finished" in rows["sac_her-Reach-s3"], out
    notes = [line for line in out.splitlines() if line.startswith("pin-tiny/")]
    assert len(notes) == 2, out
    assert notes[0].startswith("pin-tiny/sac_her-Reach-s1: results from another configuration "
                               "(gradient_updates 7 -> 5, batch_size 64 -> 256): will run again"), out
    assert notes[1].startswith(f"pin-tiny/sac_her-Reach-s2: results from another code version "
                               f"(000000000000 -> {pin[:12]}-dirty): will run again"), out
    assert not (tmp_path / "work").exists()                                     # a dry run writes nothing


def test_runs_finished_from_committed_results_are_done_in_a_fresh_machines_manifest(tmp_path, capsys):
    """A fresh clone has the committed results but no work dir: the runner skips those runs
    and its manifest says they are done (not pending), with where that came from."""
    results, pin = tmp_path / "results", _dirty_pin()
    for seed in (1, 2):
        _fake_results(results / f"sac_her-Reach-s{seed}", _planned(seed), pin)
    rc, out = _in_process(capsys, *_sweep_args(tmp_path, 1, 2), "--allow-dirty", "--no-report")
    assert rc == 0, out
    assert "skip sac_her-Reach-s1 (finished)" in out and "start sac_her" not in out, out
    state = yaml.safe_load((tmp_path / "work" / "manifest.yaml").read_text())["state"]
    for seed in (1, 2):
        run = state[f"sac_her-Reach-s{seed}"]
        assert (run["status"], run["epochs"], run["done_from"], run["attempts"]) == ("done", 1, "results", []), state


def test_status_shows_runs_of_another_code_commit_as_stale(tmp_path, capsys):
    from gargaml_learner.experiment.spec import goals_runs
    from gargaml_learner.experiment.sweep import Sweep
    results, pin = tmp_path / "results", _dirty_pin()
    runs = [r.resolve() for r in goals_runs(["FetchReach"], ["sac_her"], [1, 2], preset="fast", epochs=1,
                                            sets=TINY_SETS)]
    Sweep("pin-tiny", "goals", tmp_path / "work", results, runs, {}, code_commit=pin).write_definition()
    _fake_results(results / "sac_her-Reach-s1", _planned(1), pin)
    _fake_results(results / "sac_her-Reach-s2", _planned(2), _git(SRC, "rev-parse", "HEAD~1"))
    rc, out = _in_process(capsys, "status", str(results))
    assert rc == 0, out
    status = {line.split()[0]: line.split()[1] for line in out.splitlines() if line.startswith("  sac_her")}
    assert status == {"sac_her-Reach-s1": "finished", "sac_her-Reach-s2": "stale"}, out


def test_new_run_moves_stale_results_and_checkpoint_aside_and_report_ignores_them(tmp_path, children):
    results, work = tmp_path / "results", tmp_path / "work"
    old = _fake_results(results / "sac_her-Reach-s1", _planned(1, gradient_updates=7), _dirty_pin())
    # a run directory with a checkpoint of another configuration: not resumed
    run_dir = work / "runs" / "sac_her-Reach-s1"
    (run_dir / "checkpoints").mkdir(parents=True)
    (run_dir / "checkpoints" / "last.pt").write_bytes(b"not a checkpoint of this plan")
    (run_dir / "config.yaml").write_text(yaml.safe_dump(_planned(1, gradient_updates=7)))
    proc = children.start([*CLI, *_sweep_args(tmp_path, 1), "--allow-dirty"])
    out, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, out
    assert "pin-tiny/sac_her-Reach-s1: results from another configuration (gradient_updates 7 -> 5)" in out
    assert "start sac_her-Reach-s1 (new" in out and "done sac_her-Reach-s1" in out, out
    # the old results: moved, byte for byte; the new ones in their place
    [moved] = (results / "superseded").iterdir()
    assert moved.name.startswith("sac_her-Reach-s1-") and f"to {moved}" in out
    assert {p.name: p.read_bytes() for p in moved.iterdir()} == old
    assert yaml.safe_load((results / "sac_her-Reach-s1" / "config.yaml").read_text())["gradient_updates"] == 5
    assert json.loads((results / "sac_her-Reach-s1" / "run.json").read_text())["code_commit"] == _dirty_pin()
    [kept] = (work / "superseded").iterdir()
    assert (kept / "checkpoints" / "last.pt").read_bytes() == b"not a checkpoint of this plan"
    # the report counts the new run only
    [run] = _rows(results / "runs.csv")
    assert run["run"] == "sac_her-Reach-s1" and float(run["final_test_success"]) != pytest.approx(0.123)
    [stat] = [r for r in _rows(results / "stats.csv") if r["panel"] == "FetchReach"]
    assert stat["n_runs"] == "1"


# ---------------------------------------------------------------------------- pinned code
@pytest.fixture
def code_repo(tmp_path):
    """A scratch git repository holding a copy of the Python packages, committed (commit A), and
    the environment that runs `gargaml` from it."""
    repo = tmp_path / "repo"
    for package in ("gargaml_learner", "fetch_sim_node", "gargaml_common"):
        shutil.copytree(SRC / package, repo / "src" / package,
                        ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    _git(repo, "init", "-q")
    _git(repo, "add", "-A")
    _git(repo, "commit", "-q", "-m", "A")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(repo / "src" / "gargaml_learner"),
                                                       str(repo / "src" / "fetch_sim_node"),
                                                       str(repo / "src" / "gargaml_common"),
                                                       os.environ.get("PYTHONPATH", "")]))
    env.pop("GARGAML_EXPERIMENT_CODE", None)
    return repo, env


def _run(children, code_repo, *args, timeout=300) -> tuple[int, str]:
    repo, env = code_repo
    proc = children.start([*CLI, *args], env=env, cwd=repo)
    out, _ = proc.communicate(timeout=timeout)
    return proc.returncode, out


def test_sweep_keeps_running_its_pinned_commit_after_the_checkout_moves_on(tmp_path, children, code_repo):
    repo, _ = code_repo
    work, results = tmp_path / "work", repo / "results" / "pin-tiny"
    args = ["goals", "--tasks", "FetchReach", "--algos", "sac_her", *TINY, "--no-report", "--sweep-dir", str(work),
            "--results-dir", str(results), "--name", "pin-tiny"]
    a = _git(repo, "rev-parse", "HEAD")
    rc, out = _run(children, code_repo, *args, "--seeds", "1", "--commit")
    assert rc == 0, out
    assert f"sweep pin-tiny is pinned to {a[:12]}\n" in out and "done sac_her-Reach-s1" in out, out
    tree = work / "code" / a[:12]
    assert (tree / "src" / "gargaml_learner").is_dir() and _git(tree, "rev-parse", "HEAD") == a
    assert yaml.safe_load((results / "sweep.yaml").read_text())["code_commit"] == a
    assert yaml.safe_load((work / "manifest.yaml").read_text())["code_commit"] == a
    # --commit: the results are committed in the checkout the command ran in, not in the worktree
    assert _git(repo, "log", "-1", "--format=%s") == "results: pin-tiny/sac_her-Reach-s1 (1 epochs)"
    assert "results/pin-tiny/sweep.yaml" in _git(repo, "ls-files")
    assert _git(tree, "status", "--porcelain") == "" and _git(tree, "rev-parse", "HEAD") == a

    # commit B changes a preset the runs use: the rerun (one more seed) still runs A's code
    preset = repo / "src" / "gargaml_learner" / "gargaml_learner" / "core" / "presets" / "fast.yaml"
    preset.write_text(preset.read_text().replace("batch_size: 256", "batch_size: 64"))
    _git(repo, "commit", "-q", "-am", "B: smaller batches")
    b = _git(repo, "rev-parse", "HEAD")
    rc, out = _run(children, code_repo, *args, "--seeds", "1", "2")
    assert rc == 0, out
    assert f"sweep pin-tiny is pinned to {a[:12]} (this checkout is at {b[:12]})" in out, out
    assert "skip sac_her-Reach-s1 (finished)" in out and "done sac_her-Reach-s2" in out, out
    cfg = yaml.safe_load((results / "sac_her-Reach-s2" / "config.yaml").read_text())
    assert cfg["batch_size"] == 256                                # A's preset, read by the train process
    assert json.loads((results / "sac_her-Reach-s2" / "run.json").read_text())["code_commit"] == a
    assert f"code {a[:12]} " in (work / "logs" / "sac_her-Reach-s2.log").read_text()

    # --repin moves the pin to B: both runs become stale (B's preset and B's code)
    rc, out = _run(children, code_repo, *args, "--seeds", "1", "2", "--repin", "--dry-run")
    assert rc == 0, out
    assert f"--repin moves its code from {a[:12]} to {b[:12]}" in out, out
    for seed in (1, 2):
        assert (f"pin-tiny/sac_her-Reach-s{seed}: results from another configuration (batch_size 256 -> 64) and "
                f"code version ({a[:12]} -> {b[:12]})") in out, out


def test_dirty_src_or_an_unknown_pinned_commit_is_refused(tmp_path, children, code_repo):
    repo, _ = code_repo
    work, results = tmp_path / "work", repo / "results" / "pin-tiny"
    args = ["goals", "--tasks", "FetchReach", "--algos", "sac_her", "--seeds", "1", *TINY, "--sweep-dir", str(work),
            "--results-dir", str(results), "--name", "pin-tiny"]
    preset = repo / "src" / "gargaml_learner" / "gargaml_learner" / "core" / "presets" / "fast.yaml"
    preset.write_text(preset.read_text() + "# an uncommitted edit\n")
    rc, out = _run(children, code_repo, *args)
    lines = out.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("error: 1 tracked file(s) under"), out
    assert "core/presets/fast.yaml" in out and "--allow-dirty" in out
    assert not work.exists() and not results.exists()
    _git(repo, "checkout", "--", ".")
    # a fresh machine whose results folder names a commit this repository does not have
    results.mkdir(parents=True)
    (results / "sweep.yaml").write_text(yaml.safe_dump({"experiment": "goals", "name": "pin-tiny",
                                                        "code_commit": "f" * 40, "runs": []}))
    rc, out = _run(children, code_repo, *args, "--dry-run")
    assert rc == 2 and "ffffffffffff, which is not in the history of" in out and "--repin" in out, out


def test_the_pinned_code_includes_the_common_package_where_the_commit_has_one(tmp_path, monkeypatch):
    """runs_from(tree): gargaml_common must come from the pinned tree too, unless the pinned
    commit predates the package (then the tree has no src/gargaml_common to run it from)."""
    import types

    from gargaml_learner.experiment import pin
    tree = tmp_path / "tree"
    for package in ("gargaml_learner", "fetch_sim_node"):
        (tree / "src" / package / package).mkdir(parents=True)
    monkeypatch.setattr(pin, "PACKAGE_DIR", tree / "src" / "gargaml_learner" / "gargaml_learner")
    fake_node = types.ModuleType("fetch_sim_node")
    fake_node.__file__ = str(tree / "src" / "fetch_sim_node" / "fetch_sim_node" / "__init__.py")
    monkeypatch.setitem(sys.modules, "fetch_sim_node", fake_node)
    assert "gargaml_common" in pin.PACKAGES
    assert pin.runs_from(tree)                       # an old commit: two packages, both from the tree
    (tree / "src" / "gargaml_common").mkdir()
    assert not pin.runs_from(tree)                   # the tree has it, this process imports another copy

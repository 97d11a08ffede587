"""inits.py: a pre-training run's init.pt, written and committed as it lands, and its checkpoint given
back from it on a fresh machine, so that its fine-tuning runs need not train it again.

The runner's own path (Sweep.publish writes init.pt; a sweep on a fresh work dir restores it) is
tested end to end in test_experiment_runner.py (the tasks sweep). Here: the files themselves, and the
watcher process that does it beside a driver pinned to a commit whose code writes no init.pt.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from gargaml_learner.core import Trainer, load_checkpoint, load_config
from gargaml_learner.experiment.inits import CHECKPOINT, restore_inits, save_inits, watcher_command
from gargaml_learner.experiment.sweep import INIT_FILE, MANIFEST
from toy_env import PointMassVecEnv, toy_goal_reward

PIN = "a" * 40
FINISHED = "2026-12-22T06:00:00Z"


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True, check=True).stdout


@pytest.fixture
def landed(tmp_path):
    """A scratch repository with results/sw/pre/ (a finished 2-epoch run at PIN) and its run directory."""
    repo = tmp_path / "repo"
    repo.mkdir()
    _git(repo, "init", "-q")
    _git(repo, "config", "user.email", "t@example.com")
    _git(repo, "config", "user.name", "test")
    work, results = tmp_path / "work", repo / "results" / "sw"
    run_dir = work / "runs" / "pre"
    cfg = load_config("fast", ["algorithm=mtl", "epochs=2", "task=PointReach", "train_tasks=[PointReach, PointSlow]",
                               "eval_task=PointReach", "max_episode_steps=10", "episodes_per_epoch=4",
                               "gradient_updates=5", "batch_size=32", "hidden_sizes=[32, 32]", "eval_episodes=2",
                               "progress=false", "buffer_size=2000"])
    Trainer(cfg, PointMassVecEnv(2, max_episode_steps=10), run_dir=run_dir, reward_fn=toy_goal_reward).train()
    (results / "pre").mkdir(parents=True)
    for f in ("config.yaml", "metrics.csv"):
        (results / "pre" / f).write_bytes((run_dir / f).read_bytes())
    (results / "pre" / "run.json").write_text(json.dumps({"code_commit": PIN, "epochs": 2, "finished": FINISHED}))
    _git(repo, "add", ".")
    _git(repo, "commit", "-q", "-m", "results")
    return work, results


def test_save_writes_and_commits_once_and_restore_gives_the_checkpoint_back(landed, tmp_path):
    work, results = landed
    logs = []
    written = save_inits(["pre"], work, results, PIN, commit=True, log=logs.append)
    assert written == [results / "pre" / INIT_FILE]
    state = load_checkpoint(written[0])
    assert state["results_finished"] == FINISHED and state["trainer"]["epoch"] == 2
    assert "results/sw/pre/init.pt" in _git(results.parents[1], "ls-files") and _git(results.parents[1], "status", "--porcelain") == ""
    assert save_inits(["pre"], work, results, PIN, commit=True, log=logs.append) == []   # once
    # another code commit's results, or no results: nothing written
    assert save_inits(["pre"], work, results, "b" * 40, commit=False, log=logs.append) == []
    assert save_inits(["other"], work, results, PIN, commit=False, log=logs.append) == []

    fresh = tmp_path / "fresh"                       # a fresh machine: the work dir is gone
    assert restore_inits(["pre"], fresh, results, PIN, dry_run=True, log=logs.append) == ["pre"]
    assert not fresh.exists()                        # a dry run writes nothing
    assert restore_inits(["pre"], fresh, results, PIN, log=logs.append) == ["pre"]
    run_dir = fresh / "runs" / "pre"
    assert (run_dir / CHECKPOINT).read_bytes() == written[0].read_bytes()
    assert (run_dir / "config.yaml").read_bytes() == (results / "pre" / "config.yaml").read_bytes()
    entry = yaml.safe_load((fresh / MANIFEST).read_text())["state"]["pre"]
    assert entry["status"] == "done" and entry["code_commit"] == PIN and entry["attempts"] == []
    assert restore_inits(["pre"], fresh, results, PIN, log=logs.append) == []        # a checkpoint is there


def test_no_restore_from_an_init_file_of_other_results_or_code(landed, tmp_path):
    work, results = landed
    save_inits(["pre"], work, results, PIN, commit=False, log=print)
    logs = []
    assert restore_inits(["pre"], tmp_path / "a", results, "b" * 40, log=logs.append) == []   # other code
    run_json = results / "pre" / "run.json"
    run_json.write_text(json.dumps({**json.loads(run_json.read_text()), "finished": "2026-12-23T00:00:00Z"}))
    assert restore_inits(["pre"], tmp_path / "b", results, PIN, log=logs.append) == []        # a rerun's results
    assert not (tmp_path / "b" / "runs" / "pre" / CHECKPOINT).exists()
    assert any("not restored" in line for line in logs)


def test_save_skips_a_checkpoint_of_another_epoch_than_the_results(landed):
    """A rerun of the init in progress overwrites last.pt: its checkpoint is not the results' init."""
    work, results = landed
    run_json = results / "pre" / "run.json"
    run_json.write_text(json.dumps({**json.loads(run_json.read_text()), "epochs": 1}))
    (results / "pre" / "metrics.csv").write_text(
        "\n".join((work / "runs" / "pre" / "metrics.csv").read_text().splitlines()[:2]) + "\n")
    assert save_inits(["pre"], work, results, PIN, commit=False, log=print) == []


def test_watcher_process_writes_the_init_as_it_lands_and_stops_on_sigterm(landed, children):
    work, results = landed
    (results / "pre" / "run.json").rename(results / "pre" / "run.json.later")   # not landed yet
    proc = children.start([*watcher_command(["pre"], work, results, PIN, commit=True), "--poll-s", "0.2"])
    time.sleep(1.0)
    assert not (results / "pre" / INIT_FILE).exists() and proc.poll() is None
    (results / "pre" / "run.json.later").rename(results / "pre" / "run.json")   # the pinned driver publishes
    deadline = time.monotonic() + 60
    while "init.pt" not in _git(results.parents[1], "ls-files") and time.monotonic() < deadline:
        time.sleep(0.2)
    assert "results/sw/pre/init.pt" in _git(results.parents[1], "ls-files")
    proc.terminate()
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0, out
    assert "pre: wrote" in out


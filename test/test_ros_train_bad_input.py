"""`gargaml train` with bad input: clear errors, no traceback, nothing written over results."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys

import pytest

from train_support import (TINY, assert_clean_error, existing, file_hashes, metrics_rows,  # noqa: F401
                                run_gargaml, sim_pids, trained, unique_ns, write_string_bag)
from yaml_bomb import alias_bomb

pytestmark = pytest.mark.ros

VALID_TASKS = ("FetchReach", "FetchPush", "FetchSlide", "FetchPickAndPlace")


def _truncate(path, fraction=0.5):
    data = path.read_bytes()
    path.write_bytes(data[:int(len(data) * fraction)])


def test_truncated_bag_trains_from_what_is_recoverable(trained, tmp_path):
    bag = tmp_path / "cut"
    shutil.copytree(trained.bag_dir, bag)
    last = sorted(bag.glob("*.mcap"))[-1]
    _truncate(last)
    res = run_gargaml("train", "--from-bag", str(bag), "--epochs", "1", "--run-dir", "runs/cut", *TINY, cwd=tmp_path)
    # decided from behaviour: the tolerant reader recovers the complete files (the cut file's
    # only chunk is lost), the run trains on those episodes and says that the bag is damaged
    assert res.rc == 0, res.out
    assert "Traceback" not in res.out
    assert re.search(rf"warning: bag {re.escape(str(bag))} is damaged.*{last.name} is truncated", res.out), res.out
    n = int(re.search(r"offline data: (\d+) episodes", res.out).group(1))
    assert 0 < n < trained.epochs * 4
    assert len(metrics_rows(tmp_path / "runs" / "cut")) == 1
    assert (tmp_path / "runs" / "cut" / "checkpoints" / "last.pt").is_file()


def test_bag_with_foreign_types_is_refused(tmp_path):
    write_string_bag(tmp_path / "foreign", "/gargaml/transition", text="not a transition")
    res = run_gargaml("train", "--from-bag", "foreign", "--epochs", "1", "--run-dir", "runs/f", *TINY, cwd=tmp_path)
    assert_clean_error(res, "std_msgs/msg/String", "gargaml_msgs/msg/Transition", rc=2)
    assert not (tmp_path / "runs").exists()


def test_corrupt_init_checkpoint(trained, tmp_path, existing):
    dirs, before = existing
    bad = tmp_path / "bad.pt"
    data = (trained.run_dir / "checkpoints" / "last.pt").read_bytes()
    bad.write_bytes(data[:len(data) // 3])
    ns = unique_ns("init")
    res = run_gargaml("train", "--init", "bad.pt", "--epochs", "1", "--run-dir", "runs/fine", "--sim-namespace", ns,
                      *TINY, cwd=tmp_path, namespace=ns)
    assert_clean_error(res, "bad.pt", "not a readable GARGAML checkpoint", rc=2)
    assert "[train] simulators:" not in res.out  # refused before anything was started
    assert not (tmp_path / "runs" / "fine").exists() and not (tmp_path / "bags" / "fine").exists()
    assert file_hashes(*dirs) == before


def test_corrupt_resume_checkpoint_leaves_run_untouched(tmp_path, existing):
    dirs, _ = existing
    run = tmp_path / "runs" / "e2e"
    ckpt = run / "checkpoints" / "last.pt"
    _truncate(ckpt, 0.4)
    before = file_hashes(*dirs)
    ns = unique_ns("resume")
    res = run_gargaml("train", "--resume", "runs/e2e", "--epochs", "3", "--sim-namespace", ns, "--no-progress",
                      cwd=tmp_path, namespace=ns)
    assert_clean_error(res, "--resume runs/e2e", "not a readable GARGAML checkpoint", rc=2)
    assert "[train] simulators:" not in res.out
    assert file_hashes(*dirs) == before  # bag files kept, metrics and logs untouched


@pytest.mark.parametrize("args,needles", [
    (["--task", "FetchNope"], ("invalid choice: 'FetchNope'", *VALID_TASKS)),
    (["--algo", "mtl", "--tasks", "FetchReach", "FetchNope"], ("invalid choice: 'FetchNope'", *VALID_TASKS)),
    (["--set", "task=FetchNope"], ("unknown task 'FetchNope'", *VALID_TASKS)),  # the config's, not a flag's
    (["--algo", "ppo"], ("invalid choice: 'ppo'", "sac_her", "mtl", "gargaml")),
])
def test_unknown_task_or_algo_lists_the_valid_ones(tmp_path, existing, args, needles):
    dirs, before = existing
    res = run_gargaml("train", *args, "--epochs", "1", "--run-dir", "runs/new", *TINY, cwd=tmp_path)
    assert_clean_error(res, *needles, rc=2)
    assert not (tmp_path / "runs" / "new").exists()
    assert file_hashes(*dirs) == before


@pytest.mark.parametrize("args,needles", [
    (["--seed", "-1"], ("--seed: seed must be",)),
    (["--set", "actor_lr=.nan"], ("actor_lr must be a finite number",)),
    (["--set", "tau=nan"], ("tau must be",)),
    (["--set", "gamma=inf"], ("gamma must be",)),
    (["--set", "buffer_size=0"], ("buffer_size must be",)),
    (["--set", "critic_lr=-1"], ("critic_lr must be > 0",)),
    (["--set", "max_episode_steps=1000"], ("max_episode_steps 1000 > the simulator's 50",)),
    (["--set", "k_her=-1"], ("k_her must be",)),
    (["--set", "torch_threads=0"], ("torch_threads must be",)),
    (["--set", "hidden_sizes=[-1]"], ("hidden_sizes must be",)),
    (["--num-sims", "0"], ("--num-sims must be >= 1",)),
    (["--sim-timeout", "-1"], ("--sim-timeout must be a positive number",)),
    (["--sim-namespace", "/9bad"], ("'/9bad' is not a valid ROS namespace",)),
    (["--attach", "/a b"], ("'/a b' is not a valid ROS namespace",)),
    # accepted before, then hung or exploded (issue 22, item 5)
    (["--set", "torch_threads=1000"], ("torch_threads must be an integer in [1, 256]",)),
    (["--set", f"torch_threads={os.cpu_count() + 1}"], (f"> this machine's {os.cpu_count()} CPU cores",)),
    (["--set", "n_step=1000"], ("n_step must be an integer in [1, max_episode_steps = 50]",)),
    (["--set", "k_her=1000"], ("k_her must be an integer in [0, 16]",)),
    # contradictory flags, silently accepted before
    (["--attach", "/a", "--in-process"], ("--attach and --in-process contradict each other",)),
    (["--attach", "/a", "--num-sims", "2"], ("--attach and --num-sims contradict each other",)),
    (["--attach", "/a", "--from-bag", "b"], ("--attach with --from-bag uses no simulator",)),
])
def test_nonsensical_values_are_refused_before_anything_starts(tmp_path, args, needles):
    """Refused with rc 2 before a simulator starts or a run/bag file is written (a retry of
    the corrected command is then not refused as an existing directory)."""
    res = run_gargaml("train", *args, "--epochs", "1", "--run-dir", "runs/new", "--bag-dir", "bags/new", *TINY,
                      cwd=tmp_path)
    assert_clean_error(res, *needles, rc=2)
    assert "[train] simulators:" not in res.out
    assert not (tmp_path / "runs").exists() and not (tmp_path / "bags").exists()


def test_invalid_ros_domain_is_refused_before_a_simulator_starts(tmp_path, monkeypatch):
    """ROS_DOMAIN_ID=233 (DDS allows 0..232): one error line and exit 2 before anything starts;
    it used to exit 1 with only a DDS message and leave sim0.log, so the corrected command was
    then refused as "run directory exists"."""
    monkeypatch.setenv("ROS_DOMAIN_ID", "233")
    res = run_gargaml("train", "--epochs", "1", "--run-dir", "runs/new", *TINY, cwd=tmp_path)
    assert_clean_error(res, "ROS_DOMAIN_ID='233' is not a ROS domain id", rc=2)
    assert "[train] simulators:" not in res.out
    assert not (tmp_path / "runs").exists() and not (tmp_path / "bags").exists()


def test_alias_bomb_preset_is_refused_at_once(tmp_path):
    """A "billion laughs" preset took 3 GB in 24 s (and the error printed the expanded value);
    now it is one short line (issue 22, item 4)."""
    (tmp_path / "bomb.yaml").write_text(alias_bomb("train_tasks"))
    res = run_gargaml("train", "--preset", "bomb.yaml", "--epochs", "1", "--run-dir", "runs/b", cwd=tmp_path,
                      timeout=60)
    assert_clean_error(res, "bomb.yaml uses the alias *l0", rc=2)
    assert len(res.out) < 600 and not (tmp_path / "runs").exists()


@pytest.mark.parametrize("args,needle", [
    (["goal", "0.1", "0.2", "0.3", "--namespace", "/9bad"], "'/9bad' is not a valid ROS namespace"),
    (["goal", "0.1", "0.2", "0.3", "--timeout", "inf"], "--timeout must be a positive number"),
    (["run", "--checkpoint", "x.pt", "--namespace", "a b"], "'/a b' is not a valid ROS namespace"),
    (["run", "--checkpoint", "x.pt", "--duration", "nan"], "--duration must be a number of seconds >= 0"),
    (["run", "--checkpoint", "x.pt", "--duration", "-5"], "--duration must be a number of seconds >= 0"),
    (["run", "--checkpoint", "x.pt", "--episode-steps", "-1"], "--episode-steps must be >= 0"),
    (["run", "--checkpoint", "x.pt", "--seed", str(2**66)], "seed must be an integer in"),
])
def test_goal_and_run_refuse_bad_arguments_with_one_error_line(tmp_path, args, needle):
    """Refused before any node or simulator starts (a bad namespace was a traceback from rclpy;
    nan / negative durations ran forever or not at all) (issue 22, items 5 and 6)."""
    r = subprocess.run([sys.executable, "-m", "gargaml_learner.cli", *args], capture_output=True, text=True,
                       timeout=60, cwd=tmp_path)
    assert r.returncode == 2, r.stdout + r.stderr
    assert r.stderr.strip().startswith("error: ") and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert needle in r.stderr and "Traceback" not in r.stdout + r.stderr
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("target", ["run", "bag"])
def test_existing_run_or_bag_directory_is_refused(tmp_path, existing, target):
    dirs, before = existing
    ns = unique_ns("exists")
    where = ["--run-dir", "runs/e2e"] if target == "run" else ["--run-dir", "runs/other", "--bag-dir", "bags/e2e"]
    res = run_gargaml("train", "--epochs", "1", *where, "--sim-namespace", ns, *TINY, cwd=tmp_path, namespace=ns)
    assert_clean_error(res, "exists and is not empty", "--resume", rc=2)
    assert "[train] simulators:" not in res.out
    assert not (tmp_path / "runs" / "other").exists()
    assert file_hashes(*dirs) == before


# ---------------------------------------------------------------------------- damaged run files (issue 9)
def _edit_checkpoint(path, edit):
    import torch
    state = torch.load(path, map_location="cpu", weights_only=True)
    edit(state)
    torch.save(state, path)


@pytest.mark.parametrize("damage", ["no_algorithm", "sac_replaced", "no_rng"])
def test_checkpoint_with_missing_keys_is_refused_before_anything_changes(tmp_path, existing, damage):
    """Right format tag, wrong content: refused with rc 2 and no traceback; the bag gets no new
    split, metadata and logs are untouched, and a retry with the same directories is not refused."""
    edits = {"no_algorithm": lambda s: s.pop("algorithm"),
             "sac_replaced": lambda s: s["algorithm"].update(sac={"not": "a state dict"}),
             "no_rng": lambda s: s.pop("rng")}
    dirs, _ = existing
    run = tmp_path / "runs" / "e2e"
    _edit_checkpoint(run / "checkpoints" / "last.pt", edits[damage])
    before = file_hashes(*dirs)
    ns = unique_ns("keys")
    res = run_gargaml("train", "--resume", "runs/e2e", "--epochs", "3", "--sim-namespace", ns, "--no-progress",
                      cwd=tmp_path, namespace=ns)
    assert_clean_error(res, "--resume runs/e2e", rc=2)
    assert "[train] simulators:" not in res.out
    assert file_hashes(*dirs) == before
    if damage == "no_rng":
        return  # --init takes only the networks from a checkpoint
    # --init from the same damaged file: refused, nothing left behind
    res = run_gargaml("train", "--init", str(run / "checkpoints" / "last.pt"), "--epochs", "1",
                      "--run-dir", "runs/fine", "--sim-namespace", ns, *TINY, cwd=tmp_path, namespace=ns)
    assert_clean_error(res, "--init", rc=2)
    assert "[train] simulators:" not in res.out
    assert not (tmp_path / "runs" / "fine").exists() and not (tmp_path / "bags" / "fine").exists()


@pytest.mark.parametrize("name,content,needle", [
    ("config.yaml", b"\x8f\xff\x00random\xfe bytes", "not a text file"),
    ("config.yaml", b"algorithm: sac_her\ntask: [FetchReach\n", "not valid YAML"),
    ("config.yaml", b"", "is empty"),
    ("config.yaml", b"- a list\n- not a mapping\n", "not a mapping"),
    ("config.yaml", b"algorithm: sac_her\ntask: [FetchReach, FetchPush]\n", "task: expected str"),
    ("run.yaml", b"\x8f\xff\x00random\xfe bytes", "not a text file"),
    ("run.yaml", b"run_id: e2e\nnamespaces: [/a\n", "not valid YAML"),
    ("run.yaml", b"run_id: e2e\nbag_dir: [1, 2]\n", "bag_dir: expected str"),
    # alias bombs (issue 22, item 4)
    ("config.yaml", alias_bomb("train_tasks").encode(), "uses the alias *l0"),
    ("run.yaml", alias_bomb("namespaces").encode(), "uses the alias *l0"),
])
def test_damaged_run_files_are_refused_on_resume(tmp_path, existing, name, content, needle):
    dirs, _ = existing
    (tmp_path / "runs" / "e2e" / name).write_bytes(content)
    before = file_hashes(*dirs)
    ns = unique_ns("files")
    res = run_gargaml("train", "--resume", "runs/e2e", "--sim-namespace", ns, "--no-progress",
                      cwd=tmp_path, namespace=ns)
    assert_clean_error(res, "--resume runs/e2e", needle, rc=2)
    assert "[train] simulators:" not in res.out
    assert file_hashes(*dirs) == before


def test_preset_of_random_bytes_is_refused(tmp_path):
    (tmp_path / "noise.yaml").write_bytes(bytes(range(256)) * 4)
    res = run_gargaml("train", "--preset", "noise.yaml", "--epochs", "1", "--run-dir", "runs/n", cwd=tmp_path)
    assert_clean_error(res, "noise.yaml", "not a text file", rc=2)
    assert not (tmp_path / "runs").exists()


@pytest.fixture
def read_only_dir(tmp_path):
    """A read-only tmpfs mounted for the test (skipped where mounting is not allowed)."""
    import subprocess
    ro = tmp_path / "ro"
    ro.mkdir()
    made = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(ro)], capture_output=True)
    if made.returncode != 0:
        pytest.skip(f"cannot mount a read-only filesystem here: {made.stderr.decode().strip()}")
    yield ro
    subprocess.run(["umount", str(ro)], check=True)


@pytest.mark.parametrize("target", ["run", "bag"])
def test_read_only_run_or_bag_directory_is_refused(tmp_path, read_only_dir, target):
    where = (["--run-dir", str(read_only_dir / "run")] if target == "run"
             else ["--run-dir", "runs/ok", "--bag-dir", str(read_only_dir / "bag")])
    res = run_gargaml("train", "--epochs", "1", *where, *TINY, cwd=tmp_path)
    assert_clean_error(res, f"cannot write to the {target} directory", "read-only file system", rc=2)
    assert "[train] simulators:" not in res.out
    assert not (tmp_path / "runs").exists()

"""Helpers and the shared training-run fixture of the test_train_* modules (no tests here).

Every `gargaml ...` command runs as `python -m gargaml_learner.cli ...` in its own
process group with cwd in a temporary directory. Simulators that `gargaml train`
starts live in their own session (start_new_session), so they are found by the
unique namespace each test gives its run (`--sim-namespace`), through /proc.
"""
from __future__ import annotations

import csv
import hashlib
import os
import signal
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

import pytest

import gargaml_learner

#: a tiny configuration of the fast preset: ~1 s per epoch (2 envs, 4 train + 4 eval episodes)
TINY = ["--set", "episodes_per_epoch=4", "--set", "gradient_updates=5", "--set", "eval_episodes=4",
        "--set", "num_envs=2", "--set", "batch_size=64", "--set", "cycles=1", "--no-progress"]
TRAIN_TIMEOUT = 180.0


def child_env() -> dict:
    env = dict(os.environ)
    src = str(Path(gargaml_learner.__file__).resolve().parents[1])
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def gargaml_argv(*args: str) -> list[str]:
    return [sys.executable, "-m", "gargaml_learner.cli", *map(str, args)]


def unique_ns(prefix: str = "gt") -> str:
    return f"/{prefix}_{uuid.uuid4().hex[:10]}"


# ------------------------------------------------------------------------------------ processes
def _cmdline(pid: int) -> list[str]:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return [a.decode(errors="replace") for a in f.read().split(b"\0") if a]
    except OSError:
        return []


def _pids() -> list[int]:
    return [int(p) for p in os.listdir("/proc") if p.isdigit()]


def sim_pids(namespace: str) -> list[int]:
    """Live simulator node processes (`fetch_sim_node.node`) of this namespace."""
    want = f"__ns:={namespace}"
    out = []
    for pid in _pids():
        cmd = _cmdline(pid)
        if "fetch_sim_node.node" in cmd and want in cmd and not _is_zombie(pid):
            out.append(pid)
    return out


def _is_zombie(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


def descendants(pid: int) -> list[int]:
    """All live descendants of pid (by /proc ppid links)."""
    children: dict[int, list[int]] = {}
    for p in _pids():
        try:
            with open(f"/proc/{p}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(ppid, []).append(p)
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def kill_sims(namespace: str, timeout: float = 10.0) -> list[int]:
    """SIGKILL the simulator processes of `namespace` (orphans of a killed run); returns their pids."""
    pids = sim_pids(namespace)
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    deadline = time.monotonic() + timeout
    while sim_pids(namespace) and time.monotonic() < deadline:
        time.sleep(0.05)
    return pids


def stop_group(proc: subprocess.Popen, timeout: float = 10.0) -> None:
    """SIGINT the process group, SIGKILL it after timeout."""
    from gargaml_learner.ros.sim_processes import stop_process_groups
    stop_process_groups([proc], timeout)


@dataclass
class Result:
    rc: int
    out: str
    wall_s: float


def run_gargaml(*args: str, cwd: Path, timeout: float = TRAIN_TIMEOUT, namespace: str | None = None,
                watch=None) -> Result:
    """Run a gargaml command to completion (stdout+stderr captured); whatever happens, the
    process group is stopped and simulators of `namespace` are killed before returning.
    `watch(proc)` is called every 50 ms while it runs (e.g. to sample child processes)."""
    log = Path(cwd) / f".gargaml-{uuid.uuid4().hex[:8]}.log"
    t0 = time.monotonic()
    with open(log, "w") as fh:
        proc = subprocess.Popen(gargaml_argv(*args), cwd=cwd, env=child_env(), stdout=fh,
                                stderr=subprocess.STDOUT, text=True, start_new_session=True)
        try:
            deadline = t0 + timeout
            while proc.poll() is None:
                if time.monotonic() > deadline:
                    raise AssertionError(f"gargaml {' '.join(args)} ran over {timeout} s:\n"
                                         + log.read_text()[-4000:])
                if watch is not None:
                    watch(proc)
                time.sleep(0.05)
        finally:
            stop_group(proc)
            if namespace is not None:
                leftover = sim_pids(namespace)
                if leftover:
                    kill_sims(namespace)
    out = log.read_text()
    log.unlink()
    return Result(proc.returncode, out, time.monotonic() - t0)


# ------------------------------------------------------------------------------------ files
def write_string_bag(path: Path, topic: str, n: int = 5, text: str = "hello") -> Path:
    """A small bag of `n` std_msgs/String messages on `topic`."""
    from gargaml_learner.bag import BagWriter
    from gargaml_learner.bag.definitions import default_registry

    reg = default_registry()
    reg.ensure("std_msgs/msg/String")
    String = reg.typestore.types["std_msgs/msg/String"]
    with BagWriter(path) as w:
        handle = w.add_topic(topic, "std_msgs/msg/String")
        for i in range(n):
            w.write(handle, String(data=f"{text} {i}"), 1_000_000 + i)
    return path


def csv_rows(path: Path) -> list[dict]:
    """The rows of a CSV file with a header ([] when it does not exist)."""
    if not Path(path).is_file():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def metrics_rows(run_dir: Path) -> list[dict]:
    return csv_rows(Path(run_dir) / "metrics.csv")


EXPERIMENT_CLI = [sys.executable, "-m", "gargaml_learner.cli", "experiment"]


def run_experiment(children, *args: str, timeout: float = 300, env: dict | None = None) -> tuple[int, str]:
    """`gargaml experiment ARGS` as a child of the test (stopped by `children`): (exit code, output)."""
    proc = children.start([*EXPERIMENT_CLI, *args], env=env)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        children.stop_all()
        out, _ = proc.communicate()
        pytest.fail(f"gargaml experiment {' '.join(args)} did not finish in {timeout} s:\n{out}")
    return proc.returncode, out


def file_hashes(*dirs: Path) -> dict[str, str]:
    """sha256 of every file under the directories (path -> hash)."""
    out = {}
    for d in dirs:
        for p in sorted(Path(d).rglob("*")):
            if p.is_file():
                out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def assert_clean_error(res: Result, *needles: str, rc: int | None = None) -> None:
    """A user error: non-zero exit (or `rc`), an `error:` line, no traceback, the needles."""
    assert res.rc != 0, res.out
    if rc is not None:
        assert res.rc == rc, res.out
    assert "Traceback" not in res.out, res.out
    assert "error" in res.out.lower(), res.out
    for n in needles:
        assert n in res.out, (n, res.out)


# ------------------------------------------------------------------------------------ shared run
@dataclass
class TrainedRun:
    cwd: Path
    run_dir: Path
    bag_dir: Path
    namespace: str
    epochs: int
    result: Result
    leftover_sims: list[int]


_TRAINED: list[TrainedRun] = []


@pytest.fixture(scope="session")
def trained(tmp_path_factory) -> TrainedRun:
    """One tiny 2-epoch SAC+HER run over ROS (simulator as a child process), with its bag.
    Shared by the end-to-end, replay, offline, bad-input and `gargaml run` tests (read-only:
    tests that change files copy them first). The modules import this fixture, and pytest
    keeps one instance per importing module, so the run itself is cached here: once a session."""
    if _TRAINED:
        return _TRAINED[0]
    cwd = tmp_path_factory.mktemp("trained")
    ns = unique_ns("e2e")
    epochs = 2
    res = run_gargaml("train", "--epochs", str(epochs), "--seed", "7", "--run-dir", "runs/e2e",
                      "--sim-namespace", ns, *TINY, cwd=cwd)
    # no simulator may outlive the run (checked before run_gargaml's own clean-up could hide it)
    leftover = sim_pids(ns)
    kill_sims(ns)
    assert res.rc == 0, res.out
    _TRAINED.append(TrainedRun(cwd=cwd, run_dir=cwd / "runs" / "e2e", bag_dir=cwd / "bags" / "e2e",
                               namespace=ns, epochs=epochs, result=res, leftover_sims=leftover))
    return _TRAINED[0]


@pytest.fixture
def existing(trained, tmp_path):
    """A copy of the shared run (runs/e2e + bags/e2e) in tmp_path, and the hashes of its files."""
    import shutil
    import yaml
    shutil.copytree(trained.run_dir, tmp_path / "runs" / "e2e")
    shutil.copytree(trained.bag_dir, tmp_path / "bags" / "e2e")
    info = yaml.safe_load((tmp_path / "runs" / "e2e" / "run.yaml").read_text())
    info["bag_dir"] = str((tmp_path / "bags" / "e2e").resolve())  # point the copy at its own bag
    (tmp_path / "runs" / "e2e" / "run.yaml").write_text(yaml.safe_dump(info, sort_keys=False))
    dirs = (tmp_path / "runs", tmp_path / "bags")
    return dirs, file_hashes(*dirs)

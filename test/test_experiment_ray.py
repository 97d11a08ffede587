"""`gargaml experiment ... --ray`: the sweep's runs as Ray tasks, on a 2-node Ray cluster on this machine.

The cluster tests run in a network namespace of their own with only a loopback interface
(`test_ray_cases_in_their_own_network_namespace` runs this file again under `unshare -n`):
Ray replaces 127.0.0.1 by the host's own address wherever one exists, and the tests must talk
to loopback only; in the namespace the loopback is the only address, so every node binds to it.

`ray.cluster_utils.Cluster` starts a head and a worker node (2 CPUs each) in this
process; the sweep's driver is a child process (`gargaml experiment --ray
ADDRESS`) that connects to it. Runs are tiny in-process FetchReach runs, as in
test_experiment_runner.py. Everything started is stopped: the driver by the
`children` fixture, the cluster by the module fixture (cluster.shutdown()).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from train_support import EXPERIMENT_CLI, csv_rows, run_experiment

ray = pytest.importorskip("ray")

NETNS_MARK = "GARGAML_RAY_NETNS"   # set in the namespace: the cluster cases run there, not outside
in_own_netns = pytest.mark.skipif(os.environ.get(NETNS_MARK) != "1",
                                  reason="runs in its own network namespace (test_ray_cases_in_their_own_network_namespace)")


@pytest.mark.timeout(1500)   # the cases' own time (about 5 minutes on 2 loaded cores)
@pytest.mark.skipif(os.environ.get(NETNS_MARK) == "1", reason="the wrapper itself")
def test_ray_cases_in_their_own_network_namespace():
    """This file's cluster cases, in a new network namespace with its loopback up (root, unshare)."""
    import shutil
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        pytest.skip("no unshare / ip (util-linux, iproute2) to make a network namespace")
    probe = subprocess.run(["unshare", "-n", "true"], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"cannot make a network namespace here: {probe.stderr.strip()}")
    proc = subprocess.run(["unshare", "-n", "sh", "-c", 'ip link set lo up && exec "$0" -m pytest -q -p no:cacheprovider '
                           '-o addopts="" "$1"', sys.executable, __file__],
                          env={**os.environ, NETNS_MARK: "1"}, capture_output=True, text=True, timeout=1500)
    assert proc.returncode == 0 and " passed" in proc.stdout, proc.stdout[-6000:] + proc.stderr[-3000:]

TINY = ["--preset", "fast", "--epochs", "1", "--set", "episodes_per_epoch=4", "--set", "gradient_updates=5",
        "--set", "eval_episodes=2", "--allow-dirty", "--in-process", "--no-report"]
# 3 epochs of sac_her: long enough to kill a node after the first (test_experiment_runner.py's killed sweep)
LONGER = ["--algos", "sac_her", "--preset", "fast", "--epochs", "3", "--set", "episodes_per_epoch=4",
          "--set", "gradient_updates=40", "--set", "eval_episodes=2", "--allow-dirty", "--in-process", "--no-report"]
TIME_COLUMNS = ("wall_time_s",)


# The worker node on a loopback address of its own, as on a second machine. A driver attaches to the raylet
# at the node IP cached in the session's node_ip_address.json (the last node started writes it), and
# among several at that IP to the first in GCS's unordered node list. With both nodes on 127.0.0.1 that
# was the worker's raylet now and then; killing the worker then killed the driver's raylet and with it
# every run (LocalRayletDiedError on both). So: the worker at 127.0.0.2, and the cache back at the head's
# 127.0.0.1, which only the head's raylet matches: the driver is on the head, as on a real cluster.
WORKER_IP = "127.0.0.2"


def _add_worker(c) -> None:
    c.add_node(num_cpus=2, node_ip_address=WORKER_IP)
    c.wait_for_nodes()
    cache = Path(c.head_node.get_session_dir_path()) / "node_ip_address.json"
    cache.write_text(json.dumps({"node_ip_address": c.head_node.node_ip_address}))


@pytest.fixture(scope="module")
def cluster():
    """A Ray cluster of a head and one worker node, 2 CPUs each, on this machine (in the test's own
    network namespace: on its loopback)."""
    from ray.cluster_utils import Cluster
    # fast node-death detection, so that a killed node's run is retried within seconds
    system = {"health_check_period_ms": 500, "health_check_failure_threshold": 3, "health_check_timeout_ms": 500}
    c = Cluster(initialize_head=True, head_node_args={"num_cpus": 2, "_system_config": system})
    try:
        _add_worker(c)
        yield c
    finally:
        c.shutdown()


def _dirs(tmp_path: Path, tag: str) -> list[str]:
    return ["--sweep-dir", str(tmp_path / tag / "work"), "--results-dir", str(tmp_path / tag / "results")]


def _attempts(path: Path) -> list[dict]:
    """The attempt records the Ray tasks appended (start events: with a node)."""
    if not path.is_file():
        return []
    return [e for e in map(json.loads, path.read_text().splitlines()) if "node" in e]


# ---------------------------------------------------------------------------- same results as the local pool
@pytest.mark.slow      # 8 tiny runs: about a minute on two idle cores (scripts/test.sh runs slow tests too)
@in_own_netns
def test_ray_sweep_gives_the_local_runners_results(cluster, tmp_path, children):
    args = ["goals", "--tasks", "FetchReach", "--seeds", "1", "2", *TINY, "--name", "reach-tiny"]
    rc, out = run_experiment(children, *args, "--jobs", "2", *_dirs(tmp_path, "local"))
    assert rc == 0, out
    rc, out = run_experiment(children, *args, "--ray", cluster.address, *_dirs(tmp_path, "ray"))
    assert rc == 0, out
    assert "on Ray: 4 CPUs, 2 runs at a time" in out and out.count("done ") == 4, out
    names = [f"{a}-Reach-s{s}" for s in (1, 2) for a in ("sac_her", "gargaml")]
    nodes = set()
    for name in names:
        local, remote = tmp_path / "local" / "results" / name, tmp_path / "ray" / "results" / name
        assert sorted(p.name for p in remote.iterdir()) == sorted(p.name for p in local.iterdir()) == \
            ["config.yaml", "metrics.csv", "policy.pt", "run.json"]
        a, b = csv_rows(local / "metrics.csv"), csv_rows(remote / "metrics.csv")
        assert [r["epoch"] for r in b] == ["1"]
        assert [{k: v for k, v in r.items() if k not in TIME_COLUMNS} for r in a] == \
            [{k: v for k, v in r.items() if k not in TIME_COLUMNS} for r in b], name
        info = json.loads((remote / "run.json").read_text())
        assert info["epochs"] == 1 and info["process_wall_time_s"] > 0
        [attempt] = info["attempts"]
        assert attempt["engine"] == "ray" and attempt["exit"] == 0 and attempt["mode"] == "new"
        assert attempt["domain"] != int(os.environ["ROS_DOMAIN_ID"])
        nodes.add(attempt["node"])
        cfg_a, cfg_b = (yaml.safe_load((d / "config.yaml").read_text()) for d in (local, remote))
        assert {k: v for k, v in cfg_a.items() if k != "init_checkpoint"} == \
            {k: v for k, v in cfg_b.items() if k != "init_checkpoint"}
    assert len(nodes) == 2, "the runs were not spread over both nodes"
    assert yaml.safe_load((tmp_path / "ray" / "results" / "sweep.yaml").read_text())["options"]["engine"] == \
        f"ray {cluster.address}"


# ---------------------------------------------------------------------------- a node dies
@pytest.mark.slow
@in_own_netns
def test_a_run_on_a_killed_node_resumes_on_the_other_from_its_checkpoint(cluster, tmp_path, children):
    head = cluster.head_node.node_id
    [worker] = [n for n in cluster.worker_nodes]
    work, results = tmp_path / "k" / "work", tmp_path / "k" / "results"
    driver = children.start([*EXPERIMENT_CLI, "goals", "--tasks", "FetchReach", "--seeds", "1", "2", *LONGER,
                             "--ray", cluster.address, *_dirs(tmp_path, "k")])
    deadline, victim = time.monotonic() + 180, None
    while victim is None:      # the run on the worker node has its first checkpoint
        assert driver.poll() is None and time.monotonic() < deadline, driver.communicate()[0]
        for name in ("sac_her-Reach-s1", "sac_her-Reach-s2"):
            tries = _attempts(work / "logs" / f"{name}.attempts.jsonl")
            if tries and tries[0]["node"] == worker.node_id and \
                    (work / "runs" / name / "checkpoints" / "last.pt").is_file():
                victim = name
        time.sleep(0.1)
    cluster.remove_node(worker, allow_graceful=False)      # the node dies: SIGKILL its raylet
    try:
        out, _ = driver.communicate(timeout=240)
    finally:
        _add_worker(cluster)   # for the next tests
    assert driver.returncode == 0, out
    assert f"this driver on node {head} (127.0.0.1)" in out, out     # not on the node that died
    info = json.loads((results / victim / "run.json").read_text())
    first, second = info["attempts"]
    assert (first["node"], first["mode"]) == (worker.node_id, "new")
    assert (second["node"], second["mode"], second["exit"]) == (head, "resume", 0) and second["from_epoch"] >= 1
    rows = csv_rows(results / victim / "metrics.csv")
    assert [r["epoch"] for r in rows] == ["1", "2", "3"]                  # contiguous, none repeated
    assert [int(r["env_steps"]) for r in rows] == [400, 800, 1200]
    log = (work / "logs" / f"{victim}.log").read_text()
    assert "[train] resuming" in log and log.count("=== ") == 2
    other = "sac_her-Reach-s1" if victim == "sac_her-Reach-s2" else "sac_her-Reach-s2"
    assert len(json.loads((results / other / "run.json").read_text())["attempts"]) == 1
    state = yaml.safe_load((work / "manifest.yaml").read_text())["state"]
    assert [a["id"] for a in state[victim]["attempts"]] == [first["id"], second["id"]]   # each attempt once


# ---------------------------------------------------------------------------- the driver dies
@pytest.mark.slow
@in_own_netns
def test_a_killed_driver_is_continued_by_rerunning_the_command(cluster, tmp_path, children):
    results = tmp_path / "d" / "results"
    args = ["goals", "--tasks", "FetchReach", "--algos", "sac_her", "--seeds", "1", "2", "3", *TINY,
            "--ray", cluster.address, *_dirs(tmp_path, "d")]     # 2 runs at once: the third waits
    driver = children.start([*EXPERIMENT_CLI, *args])
    deadline = time.monotonic() + 180
    while not list(results.glob("*/run.json")):          # one run finished and published
        assert driver.poll() is None and time.monotonic() < deadline, driver.communicate()[0]
        time.sleep(0.05)
    os.killpg(driver.pid, signal.SIGKILL)
    driver.wait()
    first = driver.stdout.read()
    finished = sorted(p.parent.name for p in results.glob("*/run.json"))
    assert finished and len(finished) < 3, first
    before = {n: (results / n / "metrics.csv").read_bytes() for n in finished}
    rc, out = run_experiment(children, *args)
    assert rc == 0, out
    for n in finished:
        assert f"skip {n} (finished)" in out and f"start {n} " not in out
        assert (results / n / "metrics.csv").read_bytes() == before[n]
        assert len(json.loads((results / n / "run.json").read_text())["attempts"]) == 1
    for n in ("sac_her-Reach-s1", "sac_her-Reach-s2", "sac_her-Reach-s3"):
        assert [r["epoch"] for r in csv_rows(results / n / "metrics.csv")] == ["1"], n
        ids = [a["id"] for a in json.loads((results / n / "run.json").read_text())["attempts"]]
        assert len(ids) == len(set(ids))


# ---------------------------------------------------------------------------- errors
def _one_error(rc: int, out: str, *words: str) -> None:
    lines = [line for line in out.splitlines() if line.strip() and not line.startswith("[experiment] sweep ")]
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("error: "), out
    assert all(w in lines[0] for w in words), out


@in_own_netns
def test_errors_bad_address_no_ray_too_few_cpus_change_nothing(tmp_path, children):
    from ray.cluster_utils import Cluster
    args = ["goals", "--tasks", "FetchReach", "--seeds", "1", *TINY, *_dirs(tmp_path, "e")]
    rc, out = run_experiment(children, *args, "--ray", "127.0.0.1:1")          # nothing listens there
    _one_error(rc, out, "127.0.0.1:1")
    fake = tmp_path / "no-ray"       # Ray not installed: an import of ray fails as it would
    (fake / "ray").mkdir(parents=True)
    (fake / "ray" / "__init__.py").write_text("raise ModuleNotFoundError(\"No module named 'ray'\", name='ray')\n")
    env = dict(os.environ, PYTHONPATH=f"{fake}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    rc, out = run_experiment(children, *args, "--ray", env=env)
    _one_error(rc, out, "--ray needs Ray", "requirements.txt")
    small = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    try:
        rc, out = run_experiment(children, *args, "--ray", small.address)
    finally:
        small.shutdown()
    _one_error(rc, out, "2 CPUs")
    assert not (tmp_path / "e").exists()


def test_train_and_the_local_runner_do_not_import_ray():
    code = ("import sys; import gargaml_learner.cli, gargaml_learner.ros.train_cli, "
            "gargaml_learner.experiment.cli, gargaml_learner.experiment.runner; "
            "assert 'ray' not in sys.modules, 'ray imported'")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)

"""One learner per simulator (issue 22 items 1 and 2), over real DDS.

A node serves the lockstep session that claimed it and refuses (counts, logs) everybody
else, and survives it; a learner that sees another client's traffic stops; `gargaml train`
runs started side by side in one ROS domain get their own simulators; `--attach` to an
owned simulator is refused; a third party's set_task mid-run changes nothing.
"""
from __future__ import annotations

import threading
import time

import numpy as np
import pytest

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip("rclpy")

from fetch_sim_node import interface as iface  # noqa: E402
from gargaml_learner.ros.sim_client import (  # noqa: E402
    OWNER_GRACE_S,
    ForeignTrafficError,
    RosSimClient,
    SimulatorBusy,
)
from gargaml_learner.ros.sim_processes import sim_command  # noqa: E402
from test_node_ros import Probe  # noqa: E402
from train_support import (TINY, assert_clean_error, child_env, gargaml_argv, metrics_rows,  # noqa: E402
                                run_gargaml, unique_ns)

SEED_ARGS = ["--epochs", "2", "--seed", "1", *TINY]


def _without_wall_time(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]


def _start_sim(children, ns: str, **params):
    proc = children.start(sim_command(ns, mode="lockstep", **params))
    return proc


def _probe(ns: str) -> Probe:
    p = Probe(ns)
    p.wait_ready()
    return p


# ---------------------------------------------------------------- the node
def test_node_refuses_foreign_clients_survives_and_frees_itself(children):
    """The owner's client claims the node; another session, and anonymous commands, goals,
    set_task and reset calls are refused with the reason, counted, and change nothing; the
    owner steps on undisturbed; once the owner's node leaves the graph another client may claim."""
    ns = unique_ns("own")
    sim = _start_sim(children, ns, task="FetchReach", num_envs=2, seed=3)
    owner = RosSimClient(ns, connect_timeout=30)
    probe = None
    try:
        owner.set_task("FetchReach", "train", seed=3)
        owner.reset()
        t0 = time.monotonic()
        with pytest.raises(SimulatorBusy, match=iface.OWNED_REFUSAL):
            RosSimClient(ns, connect_timeout=30, session="intruder")
        assert time.monotonic() - t0 < OWNER_GRACE_S + 10

        probe = _probe(ns)
        G = probe.GripperCommandArray
        rejected_before = probe.status[-1].commands_rejected if probe.status else 0
        for op, actions in ((G.STEP, np.zeros(8)), (G.RESET, None), (G.QUERY, None), (iface.OP_SET_TASK, None)):
            reply = probe.send_batch(op, actions=actions)
            assert not reply.accepted and reply.message.startswith(iface.OWNED_REFUSAL), reply.message
        probe.cmd.publish(probe.GripperCommand(env_index=0, dx=1.0))
        goal = probe.PointStamped()
        goal.header.frame_id = "world"
        goal.point.x, goal.point.y, goal.point.z = 1.3, 0.75, 0.6
        probe.goal.publish(goal)
        for request in (probe.SetTask.Request(task="FetchPush", goal_split="train", seed=-1),
                        probe.SetTask.Request(task="FetchReach", goal_split="test", seed=-1)):
            res = probe.call(probe.set_task_cli, request)
            assert not res.success and res.message.startswith(iface.OWNED_REFUSAL), res.message
        res = probe.call(probe.reset_cli, probe.Reset.Request(seed=1, env_index=-1))
        assert not res.success and res.message.startswith(iface.OWNED_REFUSAL), res.message
        probe.spin_until(lambda: probe.status and probe.status[-1].goals_refused >= 1
                         and probe.status[-1].commands_rejected >= rejected_before + 8, 10, "refusals counted")
        assert probe.status[-1].task == "FetchReach" and probe.status[-1].goal_split == "train"

        # the owner saw none of it: its episodes go on step by step
        for t in range(1, 6):
            owner.step(np.zeros((2, 4)))
            np.testing.assert_array_equal(owner.episode_step, [t, t])
        assert owner.query()["episode"].tolist() == [2, 2]  # start-up reset, set_task, reset
        assert sim.poll() is None
    finally:
        owner.close()
    # the owner's node left the graph: the simulator is free for the next learner
    with RosSimClient(ns, connect_timeout=30, session="next") as nxt:
        nxt.reset()
    if probe is not None:
        probe.close()
    assert sim.poll() is None


def test_a_killed_owner_does_not_lock_the_simulator(children):
    """An owner SIGKILLed (no goodbye) frees the simulator when its DDS lease expires (~20 s)."""
    import os
    import signal
    import sys
    ns = unique_ns("dead")
    _start_sim(children, ns, task="FetchReach", num_envs=1, seed=0)
    code = ("import time; from gargaml_learner.ros.sim_client import RosSimClient; "
            f"env = RosSimClient({ns!r}, connect_timeout=30); env.reset(); print('owned', flush=True); time.sleep(120)")
    owner = children.start([sys.executable, "-c", code], env=child_env())
    assert owner.stdout.readline().strip() == "owned"
    with pytest.raises(SimulatorBusy):
        RosSimClient(ns, connect_timeout=30, session="next")
    os.killpg(owner.pid, signal.SIGKILL)
    owner.wait()
    deadline = time.monotonic() + 60
    while True:
        try:
            with RosSimClient(ns, connect_timeout=30, session="next") as nxt:
                nxt.reset()
            break
        except SimulatorBusy:
            assert time.monotonic() < deadline, "the dead owner still holds the simulator after 60 s"


def test_learner_stops_on_another_clients_traffic(children):
    """Replies the owner did not ask for (here forged: another client answered on the node's
    reply topic, as a simulator without ownership would) stop the learner with a clear error."""
    ns = unique_ns("forged")
    _start_sim(children, ns, task="FetchReach", num_envs=1, seed=0)
    probe = None
    with RosSimClient(ns, connect_timeout=30) as env:
        env.reset()
        probe = Probe(ns)
        from gargaml_msgs.msg import ObservationArray
        pub = probe.node.create_publisher(ObservationArray, f"{ns}/observation_batch", iface.RELIABLE_10.to_rclpy())
        probe.spin_until(lambda: pub.get_subscription_count() >= 2, 10, "the client's subscription")
        forged = ObservationArray(command_seq=7, accepted=True, task="FetchReach", goal_split="all")
        forged.header.frame_id = "someone_else"
        pub.publish(forged)
        with pytest.raises(ForeignTrafficError, match="another client is using simulator"):
            for _ in range(50):
                env.step(np.zeros((1, 4)))
    probe.close()


# ---------------------------------------------------------------- gargaml train
@pytest.fixture(scope="module")
def solo(tmp_path_factory):
    """The reference: one plain run, seed 1, alone in the domain (its own namespace)."""
    cwd = tmp_path_factory.mktemp("solo")
    ns = unique_ns("solo")
    res = run_gargaml("train", *SEED_ARGS, "--run-dir", "runs/solo", "--sim-namespace", ns, cwd=cwd, namespace=ns)
    assert res.rc == 0, res.out
    rows = metrics_rows(cwd / "runs" / "solo")
    assert len(rows) == 2
    return rows


def test_two_plain_train_runs_in_one_domain_equal_a_solo_run(solo, tmp_path):
    """Two `gargaml train` at once, no --sim-namespace: each starts its own simulator (a namespace
    unique to the run), so both equal the solo run in every metric but wall time."""
    results = {}

    def train(name):
        results[name] = run_gargaml("train", *SEED_ARGS, "--run-dir", f"runs/{name}", cwd=tmp_path)
    threads = [threading.Thread(target=train, args=(name,)) for name in ("a", "b")]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    namespaces = []
    for name in ("a", "b"):
        res = results[name]
        assert res.rc == 0, res.out
        assert "Traceback" not in res.out
        line = next(x for x in res.out.splitlines() if x.startswith("[train] simulators: "))
        namespaces.append(line.split()[2])
        assert _without_wall_time(metrics_rows(tmp_path / "runs" / name)) == _without_wall_time(solo), name
    assert namespaces[0] != namespaces[1] and all(ns.startswith("/fetch_sim_") for ns in namespaces)


def test_attach_to_an_owned_simulator_is_refused(children, tmp_path):
    """A learner owns the simulator; `gargaml train --attach` to it exits 1 with one `error:`
    line naming the owner, trains nothing, and leaves the owner undisturbed."""
    ns = unique_ns("busy")
    _start_sim(children, ns, task="FetchReach", num_envs=2, seed=5)
    with RosSimClient(ns, connect_timeout=30) as owner:
        owner.reset()
        res = run_gargaml("train", "--attach", ns, "--epochs", "1", "--run-dir", "runs/second", *TINY,
                          cwd=tmp_path, timeout=120)
        assert_clean_error(res, f"error: {ns}: {iface.OWNED_REFUSAL}", f"session {owner.session}", rc=1)
        assert metrics_rows(tmp_path / "runs" / "second") == []
        owner.step(np.zeros((2, 4)))
        np.testing.assert_array_equal(owner.episode_step, [1, 1])


def test_third_party_set_task_mid_run_changes_nothing(solo, tmp_path):
    """Another process calls set_task (FetchPush; FetchReach/test) on a training run's simulator
    over and over: every call while the run owns it is refused, the run ends normally, its
    metrics equal the solo run's and its bag holds no dropped or broken episode."""
    ns = unique_ns("intrude")
    calls: list = []
    stop = threading.Event()

    def intruder():
        probe = Probe(ns)
        try:
            while not stop.is_set():
                try:
                    probe.wait_ready()
                    break
                except AssertionError:  # the run has not started its simulator yet
                    continue
            requests = [probe.SetTask.Request(task="FetchPush", goal_split="train", seed=-1),
                        probe.SetTask.Request(task="FetchReach", goal_split="test", seed=-1)]
            while not stop.is_set():
                try:
                    res = probe.call(probe.set_task_cli, requests[len(calls) % 2], timeout=5.0)
                except AssertionError:  # no answer: the run has ended and stopped its simulator
                    continue
                calls.append((res.success, res.message))
                time.sleep(0.2)
        finally:
            probe.close()
    thread = threading.Thread(target=intruder, daemon=True)
    thread.start()
    try:
        res = run_gargaml("train", *SEED_ARGS, "--run-dir", "runs/r", "--sim-namespace", ns, cwd=tmp_path,
                          namespace=ns)
    finally:
        stop.set()
        thread.join(timeout=30)
    assert res.rc == 0, res.out
    assert "Traceback" not in res.out
    refused = [m for ok, m in calls if not ok]
    assert len(refused) >= 5 and all(m.startswith(iface.OWNED_REFUSAL) for m in refused), calls[:5]
    assert _without_wall_time(metrics_rows(tmp_path / "runs" / "r")) == _without_wall_time(solo)
    from gargaml_learner.bag.transitions import read_transitions
    eps = read_transitions(tmp_path / "bags" / "r")
    assert eps.duplicates == 0 and eps.dropped == [] and not eps.bag_reports
    assert all(e.task == "FetchReach" for e in eps.items)
    assert "set_task refused: " + iface.OWNED_REFUSAL in (tmp_path / "runs" / "r" / "sim0.log").read_text()

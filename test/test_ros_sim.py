"""The simulator node over ROS 2: lockstep protocol, goals, bad input, services,
shutdown, realtime mode, images, and RosSimClient == in-process FetchVecEnv.

Every node is a child process started through the `children` fixture (stopped
after the test) or start_sim_process/stop_sim_process in try/finally.
"""
from __future__ import annotations

import math
import signal
import time

import numpy as np
import pytest

pytestmark = pytest.mark.ros

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

rclpy = pytest.importorskip("rclpy")

from fetch_sim_node.sim import TASKS, FetchVecEnv  # noqa: E402
from gargaml_learner.ros.sim_client import (  # noqa: E402
    RosSimClient,
    SimulatorTimeout,
    sim_command,
    start_sim_process,
    stop_sim_process,
)

_counter = [0]


def _ns(tag: str) -> str:
    _counter[0] += 1
    return f"/t_{tag}_{_counter[0]}"


class Probe:
    """A raw test client: private context + executor, records everything the node publishes."""

    def __init__(self, ns: str):
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        from geometry_msgs.msg import PointStamped
        from gargaml_msgs.msg import GripperCommand, GripperCommandArray, Observation, ObservationArray, SimStatus
        from gargaml_msgs.srv import Reset, SetTask
        from fetch_sim_node import interface as iface
        LATCHED_1, RELIABLE_10 = iface.LATCHED_1.to_rclpy(), iface.RELIABLE_10.to_rclpy()

        self.ns = ns
        self.ctx = Context()
        rclpy.init(context=self.ctx, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("probe", context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.obs: list = []
        self.batches: list = []
        self.status: list = []
        n = self.node
        n.create_subscription(Observation, f"{ns}/observation", self.obs.append, 100)
        n.create_subscription(ObservationArray, f"{ns}/observation_batch", self.batches.append, 100)
        n.create_subscription(SimStatus, f"{ns}/status", self.status.append, LATCHED_1)
        self.cmd = n.create_publisher(GripperCommand, f"{ns}/command", RELIABLE_10)
        self.batch = n.create_publisher(GripperCommandArray, f"{ns}/command_batch", RELIABLE_10)
        self.goal = n.create_publisher(PointStamped, f"{ns}/goal", RELIABLE_10)
        self.set_task_cli = n.create_client(SetTask, f"{ns}/set_task")
        self.reset_cli = n.create_client(Reset, f"{ns}/reset")
        self.GripperCommand, self.GripperCommandArray, self.PointStamped = GripperCommand, GripperCommandArray, PointStamped
        self.SetTask, self.Reset = SetTask, Reset
        self.seq = 1000

    def spin_until(self, pred, timeout=10.0, what="condition"):
        deadline = time.monotonic() + timeout
        while not pred():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out waiting for {what} on {self.ns}")
            self.ex.spin_once(timeout_sec=0.05)

    def wait_ready(self, timeout=30.0):
        """Until the node answers a QUERY (both directions matched) and its services exist."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                self.query(timeout=0.3)
                break
            except AssertionError:
                if time.monotonic() > deadline:
                    raise
        self.spin_until(lambda: self.set_task_cli.service_is_ready() and self.reset_cli.service_is_ready(),
                        timeout, "services")

    def call(self, client, request, timeout=20.0):
        fut = client.call_async(request)
        self.spin_until(fut.done, timeout, f"service {client.srv_name}")
        return fut.result()

    def send_batch(self, op, actions=None, env_indices=None, seed=-1, timeout=10.0):
        self.seq += 1
        msg = self.GripperCommandArray()
        msg.seq, msg.op, msg.seed = self.seq, op, seed
        if actions is not None:
            msg.actions = [float(v) for v in np.asarray(actions, dtype=np.float64).reshape(-1)]
        if env_indices is not None:
            msg.env_indices = [int(i) for i in env_indices]
        seq = self.seq
        self.batch.publish(msg)
        self.spin_until(lambda: any(b.command_seq == seq for b in self.batches), timeout, f"reply to seq {seq}")
        return next(b for b in self.batches if b.command_seq == seq)

    def query(self, timeout=5.0):
        return self.send_batch(self.GripperCommandArray.QUERY, timeout=timeout)

    def close(self):
        self.node.destroy_node()
        self.ctx.try_shutdown()


@pytest.fixture
def probe_factory():
    made = []

    def make(ns):
        p = Probe(ns)
        made.append(p)
        return p
    yield make
    for p in made:
        p.close()


def _start(children, ns, **params):
    return children.start(sim_command(ns, **params))


def _arrays(msg):
    from fetch_sim_node.ros_convert import observation_array_to_numpy
    return observation_array_to_numpy(msg)


# ---------------------------------------------------------------- lockstep
def test_lockstep_set_task_reset_and_100_steps(children, probe_factory):
    ns = _ns("lock")
    _start(children, ns, task="FetchReach", seed=3)
    p = probe_factory(ns)
    p.wait_ready()

    res = p.call(p.set_task_cli, p.SetTask.Request(task="FetchPush", goal_split="train", seed=5))
    assert res.success, res.message
    assert (res.observation_size, res.goal_size, res.action_size, res.num_envs) == (25, 3, 4, 1)

    res = p.call(p.reset_cli, p.Reset.Request(seed=-1, env_index=-1))
    assert res.success, res.message
    assert len(res.observations) == 1
    first = res.observations[0]
    assert first.task == "FetchPush" and first.is_first and first.step == 0 and first.command_seq == 0
    episode = first.episode
    assert len(first.observation) == 25

    p.obs.clear()
    prev_obs = np.array(first.observation)
    moved = False
    for k in range(1, 101):
        seq = 5000 + k
        cmd = p.GripperCommand(env_index=0, seq=seq, dx=0.3 * math.sin(k / 7), dy=0.3, dz=-0.2, gripper=1.0)
        p.cmd.publish(cmd)
        p.spin_until(lambda: any(o.command_seq == seq for o in p.obs), 10, f"observation of seq {seq}")
        o = [o for o in p.obs if o.command_seq == seq]
        assert len(o) == 1, "exactly one observation per lockstep command"
        o = o[0]
        assert o.step == k and o.episode == episode and not o.is_first
        assert o.env_index == 0 and o.task == "FetchPush"
        assert all(math.isfinite(v) for v in o.observation)
        moved |= not np.allclose(np.array(o.observation), prev_obs)
        prev_obs = np.array(o.observation)
    assert moved
    # nothing unsolicited in between: one observation per command, in order
    seqs = [o.command_seq for o in p.obs if o.command_seq > 5000]
    assert seqs == list(range(5001, 5101))

    # the batch protocol answers with the same counters
    b = p.query()
    assert b.accepted and list(b.step) == [100] and b.num_envs == 1 and b.task == "FetchPush"


def test_batched_lockstep_several_envs(children, probe_factory):
    ns = _ns("batch")
    _start(children, ns, task="FetchReach", num_envs=3, seed=0)
    p = probe_factory(ns)
    p.wait_ready()
    G = p.GripperCommandArray
    r = p.send_batch(G.RESET, seed=11)
    assert r.accepted and list(r.is_first) == [True] * 3 and list(r.step) == [0] * 3
    for k in range(1, 6):
        r = p.send_batch(G.STEP, actions=np.full((3, 4), 0.1))
        assert r.accepted and list(r.step) == [k] * 3 and list(r.env_index) == [0, 1, 2]
        assert len(r.observation) == 3 * r.observation_size
    # a subset: only env 1 steps
    r = p.send_batch(G.STEP, actions=[0.5, 0, 0, 0], env_indices=[1])
    assert r.accepted and list(r.env_index) == [1] and list(r.step) == [6]
    q = p.query()
    assert list(q.step) == [5, 6, 5]
    # reset a subset
    r = p.send_batch(G.RESET, env_indices=[2])
    assert list(r.env_index) == [2] and list(r.is_first) == [True]
    q = p.query()
    assert list(q.step) == [5, 6, 0]
    assert q.episode[2] == q.episode[0] + 1


# ---------------------------------------------------------------- goals
def test_hand_published_goal_shows_in_next_observation(children, probe_factory):
    ns = _ns("goal")
    _start(children, ns, task="FetchReach", num_envs=2, seed=1)
    p = probe_factory(ns)
    p.wait_ready()
    goal = (1.30, 0.80, 0.55)
    msg = p.PointStamped()
    msg.header.frame_id = "world"
    msg.point.x, msg.point.y, msg.point.z = goal
    p.obs.clear()
    p.goal.publish(msg)
    # the node confirms with one Observation per instance right away ...
    p.spin_until(lambda: len([o for o in p.obs if np.allclose(o.desired_goal, goal, atol=1e-6)]) >= 2, 10,
                 "observations with the new goal")
    # ... and the next lockstep step keeps it
    r = p.send_batch(p.GripperCommandArray.STEP, actions=np.zeros((2, 4)))
    assert np.allclose(_arrays(r)["desired_goal"], np.array([goal, goal]))
    # single-instance command stream too
    seq = 77
    p.cmd.publish(p.GripperCommand(env_index=1, seq=seq))
    p.spin_until(lambda: any(o.command_seq == seq for o in p.obs), 10, "observation")
    o = next(o for o in p.obs if o.command_seq == seq)
    assert np.allclose(o.desired_goal, goal, atol=1e-6)


def test_goal_outside_workspace_is_refused(children, probe_factory):
    ns = _ns("badgoal")
    proc = _start(children, ns, task="FetchReach", seed=2)
    p = probe_factory(ns)
    p.wait_ready()
    before = _arrays(p.query())["desired_goal"].copy()
    for xyz, frame in [((9.0, 9.0, 9.0), "world"), ((1.3, 0.75, -5.0), ""), ((1.3, 0.75, 0.5), "gripper_link"),
                       ((float("nan"), 0.75, 0.5), "world")]:
        msg = p.PointStamped()
        msg.header.frame_id = frame
        msg.point.x, msg.point.y, msg.point.z = xyz
        p.goal.publish(msg)
    p.spin_until(lambda: p.status and p.status[-1].goals_refused >= 4, 10, "goals_refused == 4 in status")
    assert np.array_equal(_arrays(p.query())["desired_goal"], before)
    assert proc.poll() is None


# ---------------------------------------------------------------- bad input
def test_bad_commands_never_kill_or_corrupt_the_node(children, probe_factory):
    """Hypothesis-generated NaN/inf/wrong-size/huge commands over the topics. The node
    keeps answering, and its state equals an in-process replay of only the valid
    (clipped) commands."""
    ns = _ns("bad")
    n = 2
    proc = _start(children, ns, task="FetchPush", num_envs=n, seed=21)
    p = probe_factory(ns)
    p.wait_ready()
    G = p.GripperCommandArray
    ref = FetchVecEnv(n, "FetchPush", seed=21)
    p.send_batch(G.RESET, seed=100)
    ref.reset(seed=100)
    expected_rejected = [0]

    floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                       st.sampled_from([float("nan"), float("inf"), -float("inf"), 1e300, -1e300, 0.5]))

    @settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
    @given(values=st.lists(floats, min_size=0, max_size=12), single=st.booleans(),
           index=st.integers(min_value=0, max_value=2**32 - 1))
    def check(values, single, index):
        a = np.array(values, dtype=np.float64)
        if single:
            # GripperCommand: fixed 4 float32 fields; bad = non-finite or an out-of-range index
            vals = (list(values) + [0.0] * 4)[:4]
            f32 = np.array(vals, dtype=np.float32).astype(np.float64) if all(
                not math.isfinite(v) or abs(v) < 3e38 for v in vals) else None
            if f32 is None:
                return
            env_index = index % (n + 2)
            valid = bool(np.all(np.isfinite(f32))) and env_index < n
            p.seq += 1
            seq = p.seq
            p.obs.clear()
            p.cmd.publish(p.GripperCommand(env_index=env_index, seq=seq, dx=float(f32[0]), dy=float(f32[1]),
                                           dz=float(f32[2]), gripper=float(f32[3])))
            if valid:
                p.spin_until(lambda: any(o.command_seq == seq for o in p.obs), 10, "observation")
                acts = np.zeros((n, 4))
                acts[env_index] = np.clip(f32, -1, 1)
                ref.envs[env_index].step(acts[env_index])
            else:
                expected_rejected[0] += 1
        else:
            valid = a.size == n * 4 and bool(np.all(np.isfinite(a)))
            r = p.send_batch(G.STEP, actions=a)
            assert r.accepted == valid, r.message
            if valid:
                ref.step(np.clip(a.reshape(n, 4), -1, 1))
            else:
                expected_rejected[0] += 1
                assert r.message
        q = p.query()
        assert q.rejected_commands == expected_rejected[0]
        state = _arrays(q)
        for i, e in enumerate(ref.envs):
            np.testing.assert_array_equal(state["observation"][i], e.physics.obs)
            np.testing.assert_array_equal(state["desired_goal"][i], e.goal)
        assert proc.poll() is None

    check()
    assert expected_rejected[0] > 0
    # bad indices / ops on the batch topic are rejected, not fatal
    assert not p.send_batch(G.STEP, actions=np.zeros(4), env_indices=[7]).accepted
    assert not p.send_batch(G.STEP, actions=np.zeros(8), env_indices=[0, 0]).accepted
    assert not p.send_batch(G.RESET, env_indices=[5]).accepted
    assert not p.send_batch(9).accepted
    p.spin_until(lambda: p.status and p.status[-1].commands_rejected == expected_rejected[0] + 4, 10,
                 "commands_rejected in status")
    assert p.status[-1].callback_errors == 0
    assert p.query().accepted and proc.poll() is None


# ---------------------------------------------------------------- services
def test_unknown_task_fails_with_the_valid_tasks(children, probe_factory):
    ns = _ns("task")
    _start(children, ns, task="FetchReach")
    p = probe_factory(ns)
    p.wait_ready()
    res = p.call(p.set_task_cli, p.SetTask.Request(task="FetchFly", goal_split="all", seed=-1))
    assert not res.success
    for t in TASKS:
        assert t in res.message
    res = p.call(p.set_task_cli, p.SetTask.Request(task="FetchSlide", goal_split="nowhere", seed=-1))
    assert not res.success and "train" in res.message and "test" in res.message
    q = p.query()
    assert q.task == "FetchReach" and q.accepted      # unchanged, still answering
    res = p.call(p.reset_cli, p.Reset.Request(seed=-1, env_index=4))
    assert not res.success


# ---------------------------------------------------------------- shutdown
@pytest.mark.parametrize("sig, executor", [(signal.SIGINT, "events"), (signal.SIGTERM, "events"),
                                           (signal.SIGINT, "single")])
def test_node_exits_cleanly_on_signal(children, probe_factory, sig, executor):
    ns = _ns("sig")
    proc = _start(children, ns, executor=executor, task="FetchReach", mode="realtime")
    p = probe_factory(ns)
    p.wait_ready()
    proc.send_signal(sig)
    out, _ = proc.communicate(timeout=15)
    assert proc.returncode == 0, out
    assert "Traceback" not in out, out


def test_bad_parameters_exit_2_without_traceback(children):
    for params in ({"task": "FetchFly"}, {"num_envs": 0}, {"mode": "fast"}, {"reward_type": "dense"}):
        proc = _start(children, _ns("param"), **params)
        out, _ = proc.communicate(timeout=30)
        assert proc.returncode == 2, (params, out)
        assert "cannot start" in out and "Traceback" not in out, out


def test_gargaml_sim_cli_runs_the_node(children):
    import sys
    ns = _ns("cli")
    proc = children.start([sys.executable, "-m", "gargaml_learner.cli", "sim", "--namespace", ns,
                           "--task", "FetchPush", "--num-envs", "2", "--seed", "4"])
    with RosSimClient(ns, connect_timeout=30) as env:
        assert env.num_envs == 2 and env.task == "FetchPush" and env.observation_size == 25
        o = env.reset()
        ref = FetchVecEnv(2, "FetchPush", seed=4)
        np.testing.assert_array_equal(o["observation"], ref.reset()["observation"])
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=15)
    assert proc.returncode == 0 and "Traceback" not in out, out


# ---------------------------------------------------------------- realtime, images
def test_realtime_mode_steps_at_25_hz_with_the_held_command(children, probe_factory):
    ns = _ns("rt")
    _start(children, ns, task="FetchReach", mode="realtime", seed=0)
    p = probe_factory(ns)
    p.wait_ready()
    p.cmd.publish(p.GripperCommand(env_index=0, seq=42, dx=1.0, dy=0.0, dz=0.0, gripper=0.0))
    p.spin_until(lambda: any(o.command_seq == 42 for o in p.obs), 10, "held command in use")
    t0 = time.monotonic()
    start = len(p.obs)
    first = next(o for o in p.obs if o.command_seq == 42)
    p.spin_until(lambda: time.monotonic() - t0 > 2.0, 5)
    got = p.obs[start:]
    rate = len(got) / (time.monotonic() - t0)
    assert 12 < rate < 30, rate
    assert all(o.command_seq == 42 for o in got)
    assert got[-1].step > first.step
    assert got[-1].achieved_goal[0] > first.achieved_goal[0] + 0.02     # moving in +x


@pytest.fixture(scope="module")
def offscreen_gl():
    """(a MUJOCO_GL backend that renders here or None, {backend: why it does not})."""
    from fetch_sim_node.offscreen_gl import probe_offscreen_gl
    return probe_offscreen_gl()


def test_publish_images_works_or_fails_cleanly(children, probe_factory, offscreen_gl):
    """With an offscreen OpenGL (scripts/setup.sh installs OSMesa as root), real frames of the
    table; without one the test is skipped and says why (the off branch is the next test)."""
    import os
    from fetch_sim_node.offscreen_gl import explain_no_gl
    backend, reasons = offscreen_gl
    if backend is None:
        pytest.skip(f"cannot test images: {explain_no_gl(reasons)}")
    ns = _ns("img")
    children.start(sim_command(ns, task="FetchReach", publish_images=True, image_rate_hz=5.0),
                   env=dict(os.environ, MUJOCO_GL=backend))
    p = probe_factory(ns)
    from sensor_msgs.msg import Image
    from rclpy.qos import qos_profile_sensor_data
    images = []
    p.node.create_subscription(Image, f"{ns}/image", images.append, qos_profile_sensor_data)
    p.wait_ready()
    p.spin_until(lambda: bool(p.status), 10, "status")
    assert p.status[-1].images_enabled, f"MUJOCO_GL={backend} renders in a probe, yet the node's images are off"
    p.spin_until(lambda: bool(images), 10, "an image")
    im = images[-1]
    assert im.encoding == "rgb8" and (im.width, im.height) == (320, 240)
    assert len(im.data) == im.width * im.height * 3
    pixels = np.frombuffer(bytes(im.data), np.uint8).reshape(im.height, im.width, 3)
    # a real frame: many colours, the table (white-grey) and the floor/background both present
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50
    assert (pixels.min(axis=2) > 180).mean() > 0.05 and (pixels.max(axis=2) < 150).mean() > 0.05
    # a task switch loads another model: the renderer follows
    res = p.call(p.set_task_cli, p.SetTask.Request(task="FetchPush", goal_split="", seed=-1))
    assert res.success
    images.clear()
    p.spin_until(lambda: len(images) >= 2, 10, "images after set_task")
    p.spin_until(lambda: bool(p.status) and p.status[-1].task == "FetchPush", 10, "status")
    assert p.status[-1].callback_errors == 0 and p.query().accepted


def test_publish_images_off_cleanly_without_gl(children, probe_factory):
    """No usable OpenGL (EGL with no vendor library): images stay off with the reason, the node works."""
    import os
    from fetch_sim_node.offscreen_gl import probe_backend
    no_gl = dict(os.environ, MUJOCO_GL="egl", __EGL_VENDOR_LIBRARY_FILENAMES="/nonexistent/egl_vendor.json")
    if probe_backend("egl", env=no_gl) is None:
        pytest.skip("EGL renders even without a vendor library here: no failing backend to test")
    ns = _ns("noimg")
    proc = children.start(sim_command(ns, task="FetchReach", publish_images=True, image_rate_hz=5.0), env=no_gl)
    p = probe_factory(ns)
    p.wait_ready()
    p.spin_until(lambda: bool(p.status), 10, "status")
    assert not p.status[-1].images_enabled
    assert p.query().accepted and proc.poll() is None
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=15)
    assert "images stay OFF" in out and "libosmesa6" in out, out
    assert proc.returncode == 0


# ---------------------------------------------------------------- RosSimClient
def test_ros_sim_client_equals_in_process_vec_env():
    """Two nodes x 2 instances behind one client == FetchVecEnv(4) for the same seeds/actions."""
    namespaces = [_ns("eq"), _ns("eq")]
    procs = [start_sim_process(namespaces[0], task="FetchReach", num_envs=2, seed=0),
             start_sim_process(namespaces[1], task="FetchReach", num_envs=2, seed=2)]
    try:
        with RosSimClient(namespaces, connect_timeout=30) as env:
            assert env.num_envs == 4 and env.namespaces == namespaces
            ref = FetchVecEnv(4, "FetchReach", seed=0)
            o1 = env.set_task("FetchPush", "train", seed=9)
            o2 = ref.set_task("FetchPush", "train", seed=9)
            assert env.observation_size == ref.observation_size == 25
            for k in o2:
                np.testing.assert_array_equal(o1[k], o2[k])
            rng = np.random.default_rng(0)
            for episode in range(2):
                seed = 100 + episode if episode else None
                o1, o2 = env.reset(seed=seed), ref.reset(seed=seed)
                for k in o2:
                    np.testing.assert_array_equal(o1[k], o2[k])
                for t in range(env.max_episode_steps):
                    a = rng.uniform(-1.2, 1.2, size=(4, 4))
                    (o1, r1, s1), (o2, r2, s2) = env.step(a), ref.step(a)
                    for k in o2:
                        np.testing.assert_array_equal(o1[k], o2[k])
                    np.testing.assert_array_equal(r1, r2)
                    np.testing.assert_array_equal(s1, s2)
                np.testing.assert_array_equal(env.episode_step, ref.episode_step)
            np.testing.assert_array_equal(env.compute_reward(o1["achieved_goal"], o1["desired_goal"]),
                                          ref.compute_reward(o2["achieved_goal"], o2["desired_goal"]))
            from fetch_sim_node.sim import InvalidActionError, UnknownTaskError
            with pytest.raises(InvalidActionError):
                env.step(np.full((4, 4), np.nan))
            with pytest.raises(InvalidActionError):
                env.step(np.zeros((3, 4)))
            with pytest.raises(UnknownTaskError, match="FetchReach"):
                env.set_task("FetchFly")
            env.step(np.zeros((4, 4)))      # still usable
    finally:
        for p in procs:
            assert stop_sim_process(p) == 0


def test_ros_sim_client_times_out_naming_the_namespace():
    with pytest.raises(SimulatorTimeout, match="/nobody_here"):
        RosSimClient("/nobody_here", connect_timeout=1.0)


def test_ros_sim_client_reports_a_vanished_node_quickly():
    ns = _ns("gone")
    proc = start_sim_process(ns, task="FetchReach")
    try:
        with RosSimClient(ns, connect_timeout=30, timeout=30) as env:
            env.reset()
            # a node that exits (crash or signal) leaves the DDS graph at once, so the
            # client stops waiting well before its 30 s timeout (a SIGKILLed one is only
            # noticed when its DDS lease expires, ~20 s, or at the timeout)
            proc.send_signal(signal.SIGTERM)
            assert proc.wait(timeout=15) == 0
            t0 = time.monotonic()
            with pytest.raises(SimulatorTimeout, match=ns):
                for _ in range(1000):
                    env.step(np.zeros((1, 4)))
            assert time.monotonic() - t0 < 10
    finally:
        stop_sim_process(proc)


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[1].split()[0] not in ("Z", "X")
    except FileNotFoundError:
        return False


def test_simulator_exits_when_its_parent_dies(children):
    """start_sim_process's node watches its parent: a SIGKILLed learner leaves no orphan."""
    import os
    import sys
    ns = _ns("orphan")
    code = ("import time; from gargaml_learner.ros.sim_client import start_sim_process; "
            f"p = start_sim_process({ns!r}, task='FetchReach'); print(p.pid, flush=True); time.sleep(120)")
    parent = children.start([sys.executable, "-c", code])
    sim_pid = int(parent.stdout.readline())
    try:
        with RosSimClient(ns, connect_timeout=30) as env:    # the node is up
            env.reset()
        os.killpg(parent.pid, signal.SIGKILL)
        parent.wait()
        deadline = time.monotonic() + 15
        while _alive(sim_pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(sim_pid), "the simulator outlived its parent"
    finally:
        if _alive(sim_pid):
            os.kill(sim_pid, signal.SIGKILL)

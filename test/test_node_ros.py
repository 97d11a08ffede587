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

from fetch_sim_node.interface import GOAL_SIZE  # noqa: E402
from fetch_sim_node.sim import TASKS, FetchVecEnv  # noqa: E402
from gargaml_learner.ros.sim_client import RosSimClient, SimulatorTimeout  # noqa: E402
from gargaml_learner.ros.sim_processes import sim_command, start_sim_process, stop_sim_process  # noqa: E402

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
    from gargaml_common.ros_convert import observation_array_to_numpy
    return observation_array_to_numpy(msg, goal_size=GOAL_SIZE)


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
    from fetch_sim_node.sim.offscreen_gl import probe_offscreen_gl
    return probe_offscreen_gl()


def test_publish_images_works_or_fails_cleanly(children, probe_factory, offscreen_gl):
    """With an offscreen OpenGL (scripts/setup.sh installs OSMesa as root), real frames of the
    table; without one the test is skipped and says why (the off branch is the next test)."""
    import os
    from fetch_sim_node.sim.offscreen_gl import explain_no_gl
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
    from fetch_sim_node.sim.offscreen_gl import probe_backend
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


def test_ros_set_task_of_the_running_task_is_a_seeded_reset():
    """A trainer's per-collection set_task with the task and split the nodes run: one RESET
    round with set_task's seeds (no task switch on the nodes), the same episodes as in process;
    another split, or nodes left in task groups, still switch with SET_TASK."""
    from fetch_sim_node import interface as iface
    from gargaml_msgs.msg import GripperCommandArray
    G_RESET = GripperCommandArray.RESET
    namespaces = [_ns("reseed"), _ns("reseed")]
    procs = [start_sim_process(ns, task="FetchPush", num_envs=2, seed=2 * k) for k, ns in enumerate(namespaces)]
    try:
        with RosSimClient(namespaces, connect_timeout=30) as env:
            ref = FetchVecEnv(4, "FetchPush", seed=0)
            ops = []
            env.on_message = lambda topic, msg: ops.append(msg.op) if topic.endswith("command_batch") else None
            rng = np.random.default_rng(3)
            for seed, split, op in ((5, "train", iface.OP_SET_TASK), (6, "train", G_RESET), (7, None, G_RESET),
                                    (8, "test", iface.OP_SET_TASK)):
                ops.clear()
                o1, o2 = env.set_task("FetchPush", split, seed=seed), ref.set_task("FetchPush", split, seed=seed)
                assert ops == [op, op], (seed, ops)
                for k in o2:
                    np.testing.assert_array_equal(o1[k], o2[k])
                for _ in range(3):
                    a = rng.uniform(-1, 1, (4, 4))
                    (s1, r1, _), (s2, r2, _) = env.step(a), ref.step(a)
                    np.testing.assert_array_equal(s1["observation"], s2["observation"])
                    np.testing.assert_array_equal(r1, r2)
            assert env.goal_split == "test"
            env.set_group_tasks([("FetchPush", "test", 1), ("FetchReach", "test", 2)])
            ops.clear()
            env.set_task("FetchPush", "test", seed=3)    # nodes on two tasks: a real switch
            assert ops == [iface.OP_SET_TASK] * 2 and env.step(np.zeros((4, 4)))[0]["observation"].shape == (4, 25)
    finally:
        for p in procs:
            assert stop_sim_process(p) == 0


def test_ros_sim_client_groups_run_different_tasks_side_by_side():
    """set_group_tasks / step_groups (core TaskGroupedEnv) over 3 nodes: Reach on one node and Push
    on the other two, each group == an in-process FetchVecEnv of its task seeded alike; the nodes
    then refuse to be stepped as one env until set_task aligns them, and a client connecting to
    nodes left on different tasks is accepted (a re-attached run aligns them with set_task)."""
    from gargaml_learner.ros.sim_client import SimulatorError
    namespaces = [_ns("grp") for _ in range(3)]
    procs = [start_sim_process(ns, task="FetchReach", num_envs=1, seed=k) for k, ns in enumerate(namespaces)]
    try:
        with RosSimClient(namespaces, connect_timeout=30) as env:
            assert env.num_groups == 3
            seen = []
            env.on_message = lambda topic, msg: seen.append(topic)
            assert env.set_group_tasks([("FetchReach", "train", 5), ("FetchPush", "train", 9)]) == [1, 2]
            refs = [FetchVecEnv(1, "FetchReach", seed=0), FetchVecEnv(2, "FetchReach", seed=0)]
            refs[0].set_task("FetchReach", "train", seed=5)
            refs[1].set_task("FetchPush", "train", seed=9)
            first = env.reset_groups([0, 1])
            for j, ref in enumerate(refs):
                np.testing.assert_array_equal(first[j]["desired_goal"], ref.reset()["desired_goal"])
            rng = np.random.default_rng(1)
            for t in range(5):
                actions = {0: rng.uniform(-1, 1, (1, 4)), 1: rng.uniform(-1, 1, (2, 4))}
                seen.clear()
                out = env.step_groups(actions)
                assert len([s for s in seen if s.endswith("command_batch")]) == 3  # one round: every node
                for j, ref in enumerate(refs):
                    o, r, s = ref.step(actions[j])
                    assert out[j][0]["observation"].shape == (len(actions[j]), (10, 25)[j])
                    for k in o:
                        np.testing.assert_array_equal(out[j][0][k], o[k])
                    np.testing.assert_array_equal(out[j][1], r)
            assert set(env.step_groups({1: np.zeros((2, 4))})) == {1}  # a group alone: the other idles
            from fetch_sim_node.sim import InvalidActionError
            with pytest.raises(InvalidActionError):
                env.step_groups({0: np.zeros((2, 4))})
            with pytest.raises(SimulatorError, match="disagree"):
                env.step(np.zeros((3, 4)))
            with RosSimClient(namespaces, connect_timeout=30) as other:  # nodes left on two tasks
                with pytest.raises(SimulatorError, match="disagree"):
                    other.reset()
            env.set_task("FetchPush", seed=1)
            assert env.step(np.zeros((3, 4)))[0]["observation"].shape == (3, 25)
            with pytest.raises(SimulatorError, match="set_group_tasks"):
                env.step_groups({0: np.zeros((1, 4))})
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
    code = ("import time; from gargaml_learner.ros.sim_processes import start_sim_process; "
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


# ---------------------------------------------------------------- issue 9 item 1 (over ROS)
def test_seq_2_63_after_a_nan_command_keeps_the_node_alive(children, probe_factory):
    """Issue 9 item 1: a NaN command, then a STEP with seq = 2**63, made the node exit with
    `ValueError: Logger severity cannot be changed between calls`. seq is uint64, so the
    step is valid: it is answered (seq echoed) and the node keeps answering."""
    ns = _ns("seq")
    proc = _start(children, ns, task="FetchReach", num_envs=2, seed=4)
    p = probe_factory(ns)
    p.wait_ready()
    G = p.GripperCommandArray
    assert not p.send_batch(G.STEP, actions=[float("nan")] * 8).accepted
    p.seq = 2**63 - 1                       # send_batch sends seq + 1
    r = p.send_batch(G.STEP, actions=np.zeros(8))
    assert r.accepted and r.command_seq == 2**63, r.message
    assert list(_arrays(r)["step"]) == [1, 1]
    nan = p.send_batch(G.STEP, actions=[float("nan")] * 8)     # still answered, nothing stepped
    assert not nan.accepted and list(_arrays(nan)["step"]) == [1, 1]
    p.seq = 2**64 - 2
    assert p.send_batch(G.STEP, actions=np.zeros(8)).command_seq == 2**64 - 1
    p.spin_until(lambda: p.status and p.status[-1].commands_rejected == 2, 10, "status")
    assert p.status[-1].callback_errors == 0 and proc.poll() is None


# ---------------------------------------------------------------- issue 9 item 10 (parameters)
class ParameterProbe:
    """rcl_interfaces parameter service clients of one node, on the Probe's context."""

    def __init__(self, probe: Probe, node_name: str):
        from rcl_interfaces.srv import GetParameters, SetParameters
        self.p = probe
        self.get_cli = probe.node.create_client(GetParameters, f"{node_name}/get_parameters")
        self.set_cli = probe.node.create_client(SetParameters, f"{node_name}/set_parameters")
        self.GetParameters, self.SetParameters = GetParameters, SetParameters
        probe.spin_until(lambda: self.get_cli.service_is_ready() and self.set_cli.service_is_ready(),
                         20, "parameter services")

    def get(self, name: str):
        res = self.p.call(self.get_cli, self.GetParameters.Request(names=[name]))
        from rclpy.parameter import parameter_value_to_python
        return parameter_value_to_python(res.values[0])

    def set(self, name: str, value):
        from rclpy.parameter import Parameter
        req = self.SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        return self.p.call(self.set_cli, req).results[0]


def test_parameters_are_read_only_or_follow_set_task(children, probe_factory):
    """Issue 9 item 10: `ros2 param set task FetchPush` and `num_envs -3` answered success and
    changed nothing; after set_task the task parameter still named the old task."""
    ns = _ns("param")
    proc = _start(children, ns, task="FetchReach", num_envs=1)
    p = probe_factory(ns)
    p.wait_ready()
    params = ParameterProbe(p, f"{ns}/sim")
    res = params.set("task", "FetchPush")
    assert not res.successful and "set_task" in res.reason, res.reason
    res = params.set("num_envs", -3)
    assert not res.successful and "read-only" in res.reason, res.reason
    for name, value in (("seed", 5), ("mode", "realtime"), ("reward_type", "negative"), ("goal_split", "test")):
        assert not params.set(name, value).successful, name
    assert params.get("task") == "FetchReach" and params.get("num_envs") == 1
    assert p.query().task == "FetchReach"
    res = p.call(p.set_task_cli, p.SetTask.Request(task="FetchPush", goal_split="test", seed=-1))
    assert res.success, res.message
    assert (params.get("task"), params.get("goal_split")) == ("FetchPush", "test")
    res = p.call(p.set_task_cli, p.SetTask.Request(task="FetchFly", goal_split="", seed=-1))
    assert not res.success and params.get("task") == "FetchPush"      # a refused set_task changes nothing
    assert proc.poll() is None


# ---------------------------------------------------------------- the node's callbacks in-process
class InProcessNode:
    """A FetchSimNode on a private context, its callbacks called directly (no executor):
    the node's own code path for every message, a thousand times faster than the graph.
    `replies` records every ObservationArray the node publishes."""

    def __init__(self, **params):
        from rclpy.context import Context
        from rclpy.signals import SignalHandlerOptions
        from fetch_sim_node.node import FetchSimNode
        self.ctx = Context()
        rclpy.init(context=self.ctx, signal_handler_options=SignalHandlerOptions.NO)
        self.node = FetchSimNode(params, _ns("inproc"), context=self.ctx)
        self.replies: list[tuple[int, bool, str]] = []
        publish = self.node.batch_pub.publish

        def record(msg):                      # the node reuses its message: copy what we check
            self.replies.append((msg.command_seq, msg.accepted, msg.message))
            publish(msg)
        self.node.batch_pub.publish = record

    def snapshot(self) -> dict:
        h = self.node.host
        return {"physics": [e.get_state()["physics"].copy() for e in h.envs],
                "obs": {k: v.copy() for k, v in h.obs.items()}, "task": (h.task, h.goal_split),
                "arrays": [a.copy() for a in (h.step_count, h.episode, h.command_seq, self.node.held)]}

    def assert_unchanged(self, before: dict) -> None:
        after = self.snapshot()
        assert after["task"] == before["task"]
        for a, b in zip(before["physics"], after["physics"]):
            np.testing.assert_array_equal(a, b)
        for k in before["obs"]:
            np.testing.assert_array_equal(before["obs"][k], after["obs"][k])
        for a, b in zip(before["arrays"], after["arrays"]):
            np.testing.assert_array_equal(a, b)

    def close(self):
        self.node.destroy_node()
        self.ctx.try_shutdown()


@pytest.fixture(scope="module")
def inproc():
    n = InProcessNode(task="FetchReach", num_envs=3, seed=2)
    yield n
    n.close()


def test_an_internal_error_after_a_rejection_is_answered(inproc, monkeypatch):
    """Issue 9 item 1's second half: the error path logged at error severity from the call
    site that had logged the rejection's warning, and rclpy's logger raised ValueError out
    of the callback (no reply; with the real executor, the node died)."""
    from gargaml_common.ros_convert import make_command_array
    from gargaml_msgs.msg import GripperCommandArray as Cmd
    errors = inproc.node.host.counters.callback_errors
    inproc.node.on_command_batch(make_command_array(1, Cmd.STEP, actions=[float("nan")] * 12))
    monkeypatch.setattr(inproc.node.host, "step", lambda *a, **k: 1 / 0)
    inproc.node.on_command_batch(make_command_array(2, Cmd.STEP, actions=[0.0] * 12))
    monkeypatch.undo()
    inproc.node.on_command_batch(make_command_array(3, Cmd.STEP, actions=[float("nan")] * 12))
    assert [(s, a) for s, a, _ in inproc.replies[-3:]] == [(1, False), (2, False), (3, False)]
    assert "internal error: ZeroDivisionError" in inproc.replies[-2][2]
    assert inproc.node.host.counters.callback_errors == errors + 1


NODE_FUZZ = settings(max_examples=300, deadline=None, derandomize=True,
                     suppress_health_check=list(HealthCheck))
any_float = st.floats(allow_nan=True, allow_infinity=True, width=64)


def _indices_ok(indices, n) -> bool:
    return all(i < n for i in indices) and len(set(indices)) == len(indices)


@NODE_FUZZ
@given(seq=st.integers(0, 2**64 - 1), op=st.one_of(st.integers(0, 3), st.integers(0, 255)),
       indices=st.one_of(st.lists(st.integers(0, 3), max_size=4), st.lists(st.integers(0, 2**32 - 1), max_size=3)),
       actions=st.one_of(st.lists(any_float, max_size=13), st.lists(st.floats(-3, 3), min_size=12, max_size=12)),
       seed=st.integers(-2**63, 2**63 - 1))
def test_fuzz_command_batch_is_answered_once_and_rejections_change_nothing(inproc, seq, op, indices, actions, seed):
    """Every GripperCommandArray field over its full range, through the node's callback:
    exactly one reply echoing seq, accepted exactly when the command is valid, and a
    rejected command leaves every instance as it was."""
    from gargaml_msgs.msg import GripperCommandArray as Cmd
    msg = Cmd(seq=seq, op=op, seed=seed, env_indices=indices, actions=actions)
    n = inproc.node.host.num_envs
    count = len(indices) or n
    valid = _indices_ok(indices, n) and (
        op in (Cmd.RESET, Cmd.QUERY)
        or (op == Cmd.STEP and len(actions) == 4 * count and bool(np.all(np.isfinite(actions)))))
    before, replies, errors = inproc.snapshot(), len(inproc.replies), inproc.node.host.counters.callback_errors
    inproc.node.on_command_batch(msg)
    assert len(inproc.replies) == replies + 1
    got_seq, accepted, text = inproc.replies[-1]
    assert got_seq == seq and accepted == valid, (text, msg)
    if not valid:
        assert text
        inproc.assert_unchanged(before)
    assert inproc.node.host.counters.callback_errors == errors


@NODE_FUZZ
@given(xyz=st.tuples(any_float, any_float, any_float) | st.tuples(st.floats(1.0, 1.6), st.floats(0.3, 1.2),
                                                                 st.floats(0.3, 1.0)),
       frame=st.one_of(st.sampled_from(["", "world", "map", "base_link"]), st.text(max_size=5)))
def test_fuzz_goals_are_applied_or_refused_cleanly(inproc, xyz, frame):
    """Hand-published goals, any floats and frame ids: applied to every instance, or refused
    (counted) with the goals unchanged; never a callback error."""
    from geometry_msgs.msg import PointStamped
    msg = PointStamped()
    msg.header.frame_id = frame
    msg.point.x, msg.point.y, msg.point.z = xyz
    h = inproc.node.host
    goals, refused, errors = h.obs["desired_goal"].copy(), h.counters.goals_refused, h.counters.callback_errors
    inproc.node.on_goal(msg)
    if h.counters.goals_refused == refused:
        assert frame in ("", "world", "map") and np.all(np.isfinite(xyz))
        np.testing.assert_array_equal(h.obs["desired_goal"], np.tile(xyz, (h.num_envs, 1)))
    else:
        assert h.counters.goals_refused == refused + 1
        np.testing.assert_array_equal(h.obs["desired_goal"], goals)
    assert h.counters.callback_errors == errors


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
@given(task=st.one_of(st.sampled_from(TASKS), st.text(max_size=12)),
       split=st.one_of(st.sampled_from(["", "train", "test", "all"]), st.text(max_size=6)),
       seed=st.integers(-2**63, 2**63 - 1))
def test_fuzz_set_task_requests(inproc, task, split, seed):
    """SetTask requests, any strings and seeds: success exactly for a known task and split,
    the task parameters follow a success, and a refusal changes nothing."""
    from gargaml_msgs.srv import SetTask
    from fetch_sim_node.sim import GOAL_SPLITS
    node = inproc.node
    before, errors = inproc.snapshot(), node.host.counters.callback_errors
    res = node.on_set_task(SetTask.Request(task=task, goal_split=split, seed=seed), SetTask.Response())
    assert res.success == (task in TASKS and (split == "" or split in GOAL_SPLITS)), res.message
    assert res.message and res.action_size == 4 and res.goal_size == 3
    if res.success:
        assert node.get_parameter("task").value == task == node.host.task
    else:
        inproc.assert_unchanged(before)
    assert node.get_parameter("goal_split").value == node.host.goal_split
    assert node.host.counters.callback_errors == errors


@NODE_FUZZ
@given(seed=st.integers(-2**63, 2**63 - 1), env_index=st.one_of(st.integers(-2**31, 2**31 - 1), st.integers(-1, 4)))
def test_fuzz_reset_requests(inproc, seed, env_index):
    """Reset requests over the full int64 seed / int32 index ranges: success exactly for an
    index < num_envs (negative: all), with one observation per reset instance."""
    from gargaml_msgs.srv import Reset
    n = inproc.node.host.num_envs
    before = inproc.snapshot()
    res = inproc.node.on_reset(Reset.Request(seed=seed, env_index=env_index), Reset.Response())
    assert res.success == (env_index < n), res.message
    if res.success:
        assert len(res.observations) == (n if env_index < 0 else 1)
    else:
        inproc.assert_unchanged(before)

"""ROS 2 node around the ROS-free Fetch simulator (`ros2 run fetch_sim_node sim`).

A thin adapter: parameters are declared up front, and callbacks only convert
messages, call into `CommandHandler` (commands.py: what to do with each request)
and `SimHost` (host.py: the instances), and publish what comes back. Every callback
catches its exceptions so bad input never kills the node. Names, message types and
QoS come from `interface.py`; topic and service names are relative, so
`--ros-args -r __ns:=/sim1` moves the whole interface (default namespace
`/fetch_sim`). See docs/ROS_INTERFACE.md for the protocol.

    python -m fetch_sim_node.node --ros-args -r __ns:=/sim1 -p task:=FetchPush -p num_envs:=4
"""
from __future__ import annotations

import functools
import os
import sys
import time

import numpy as np
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image

from gargaml_common.ros_session import EXECUTORS, RosSession
from gargaml_msgs.msg import GripperCommand, GripperCommandArray, Observation, ObservationArray, SimStatus
from gargaml_msgs.srv import Reset, SetTask

from . import interface as iface
from .commands import CommandHandler, Reply, ThrottledLog, check_mode
from .host import SimHost
from .images import InstanceCamera
from .observation_messages import fill_observation, fill_observation_array, fill_refusal, fill_sim_status
from .sim import GOAL_SPLITS, REWARD_TYPES, TASKS
from .sim.offscreen_gl import NO_GL_HINT

# parameter -> (default, description). Only `task` and `goal_split` change after
# start-up, and only through the set_task service (the parameters follow it); the
# others are read-only, so `ros2 param set` is refused instead of silently ignored.
PARAMETERS = {
    "task": ("FetchReach", f"one of {', '.join(TASKS)}; change it with the set_task service"),
    "seed": (-1, "base seed (instance i gets seed + i); < 0: unseeded"),
    "goal_split": ("all", f"one of {', '.join(GOAL_SPLITS)}; change it with the set_task service"),
    "reward_type": ("binary", f"one of {', '.join(REWARD_TYPES)} (binary 0/1, negative -1/0)"),
    "mode": ("lockstep", "lockstep: one step per command; realtime: 25 Hz timer with the latest command"),
    "num_envs": (1, "environment instances hosted by this node"),
    "auto_reset": (False, "realtime mode: reset an instance when its episode reaches max_episode_steps"),
    "publish_images": (False, "publish sensor_msgs/Image of instance 0 (needs an offscreen OpenGL: MUJOCO_GL=egl|osmesa)"),
    "image_rate_hz": (5.0, "image publishing rate"),
    "image_width": (320, "image width, pixels"),
    "image_height": (240, "image height, pixels"),
    "image_camera": ("", "a camera of the model (e.g. head_camera_rgb); empty: a fixed view of the table"),
}
TASK_PARAMETERS = ("task", "goal_split")


def _guarded(func):
    """Catch and count every exception of a callback (the node must survive)."""
    @functools.wraps(func)
    def wrapper(self, *args):
        try:
            return func(self, *args)
        except Exception as exc:  # noqa: BLE001 - a callback must never raise
            self.commands.internal_error(func.__name__, exc)
            return None
    return wrapper


class FetchSimNode(Node):
    """Hosts `num_envs` Fetch instances; see the module docstring."""

    def __init__(self, parameter_overrides: dict | None = None, namespace: str | None = None, **kwargs):
        overrides = [Parameter(k, value=v) for k, v in (parameter_overrides or {}).items()]
        super().__init__(iface.SIM_NODE_NAME, namespace=namespace or iface.SIM_NAMESPACE,
                         parameter_overrides=overrides, **kwargs)
        p = self._declare_parameters()
        check_mode(p["mode"])                   # before the (slow) host is built
        seed = int(p["seed"])
        self.host = SimHost(int(p["num_envs"]), task=p["task"], goal_split=p["goal_split"],
                            reward_type=p["reward_type"], seed=seed if seed >= 0 else None)
        # rclpy's logger raises ValueError when one call site logs at two severities (it keys
        # its state by the calling instruction): one bound method per severity
        log = ThrottledLog(info=self._log_info, warning=self._log_warning, error=self._log_error)
        self.commands = CommandHandler(self.host, p["mode"], log, alive=self._alive,
                                       auto_reset=bool(p["auto_reset"]), on_task_changed=self._sync_task_parameters)
        self._batch_msg = ObservationArray()     # reused: publish() serialises at once
        self._create_topics_and_services(self.host.num_envs)
        self.renderer = None
        self.image_pub = None
        if p["publish_images"]:
            self._start_images(int(p["image_width"]), int(p["image_height"]), float(p["image_rate_hz"]),
                               str(p["image_camera"]))
        self.get_logger().info(
            f"{self.host.num_envs} x {self.host.task} ({self.host.goal_split}, {self.host.reward_type} reward), "
            f"mode {self.mode}, seed {seed if seed >= 0 else 'none'}, namespace {self.get_namespace()}")

    @property
    def mode(self) -> str:
        return self.commands.mode

    @property
    def held(self) -> np.ndarray:
        """Realtime mode: the latest command per instance [num_envs, 4]."""
        return self.commands.held

    def _declare_parameters(self) -> dict:
        """Declare PARAMETERS (all but task/goal_split read-only); returns their values."""
        for name, (default, description) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(
                description=description, read_only=name not in TASK_PARAMETERS))
        self._syncing_task_parameters = False
        self.add_on_set_parameters_callback(self.on_set_parameters)
        return {name: self.get_parameter(name).value for name in PARAMETERS}

    def _create_topics_and_services(self, num_envs: int) -> None:
        reliable, latched = iface.RELIABLE_10.to_rclpy(), iface.LATCHED_1.to_rclpy()
        self.obs_pub = self.create_publisher(Observation, iface.SIM_OBSERVATION,
                                             iface.observation_qos(num_envs).to_rclpy())
        self.batch_pub = self.create_publisher(ObservationArray, iface.SIM_OBSERVATION_BATCH, reliable)
        self.status_pub = self.create_publisher(SimStatus, iface.SIM_STATUS, latched)
        self.create_subscription(GripperCommand, iface.SIM_COMMAND, self.on_command, reliable)
        self.create_subscription(GripperCommandArray, iface.SIM_COMMAND_BATCH, self.on_command_batch, reliable)
        self.create_subscription(PointStamped, iface.SIM_GOAL, self.on_goal, reliable)
        self.create_service(SetTask, iface.SIM_SET_TASK, self.on_set_task)
        self.create_service(Reset, iface.SIM_RESET, self.on_reset)
        self.create_timer(0.2, self.on_status_timer)
        if self.mode == "realtime":
            self.create_timer(self.host.envs[0].dt, self.on_realtime_tick)

    # ------------------------------------------------------------ ROS glue
    def _log_info(self, text: str) -> None:
        self.get_logger().info(text)

    def _log_warning(self, text: str) -> None:
        self.get_logger().warning(text)

    def _log_error(self, text: str) -> None:
        self.get_logger().error(text)

    def _alive(self, node_name: str) -> bool:
        """Whether a client node of that fully qualified name is in the ROS graph."""
        return node_name in self.get_fully_qualified_node_names()

    def _stamp(self, header) -> None:
        header.stamp = self.get_clock().now().to_msg()
        header.frame_id = iface.WORLD_FRAME

    def publish_observations(self, reply: Reply) -> None:
        """The batch of `reply` (a lockstep reply when it has a command_seq; a repeat publishes
        the last batch again) and, when it is per_env and someone listens, one Observation per
        addressed instance."""
        batch = self._batch_msg
        if reply.repeat:
            self.batch_pub.publish(batch)
            return
        self._stamp(batch.header)
        batch.header.frame_id = reply.reply_to
        batch.command_seq = int(reply.command_seq or 0)
        fill_refusal(batch, reply.refusal)
        fill_observation_array(batch, self.host, reply.indices)
        self.batch_pub.publish(batch)
        self.commands.replied(reply)
        if reply.per_env and self.obs_pub.get_subscription_count() > 0:
            for i in reply.indices:
                msg = Observation()
                msg.header = batch.header
                fill_observation(msg, self.host, int(i))
                self.obs_pub.publish(msg)

    # ------------------------------------------------------------ commands
    @_guarded
    def on_command(self, msg: GripperCommand) -> None:
        """One instance's command: lockstep steps it now (and answers), realtime holds it."""
        frame = msg.header.frame_id
        idx = self.commands.command(frame, msg.env_index, (msg.dx, msg.dy, msg.dz, msg.gripper), msg.seq)
        if idx is None:
            return
        self.publish_observations(Reply(idx, per_env=False, reply_to=self.commands.reply_frame(frame)))
        out = Observation()
        self._stamp(out.header)
        self.obs_pub.publish(fill_observation(out, self.host, int(idx[0])))

    @_guarded
    def on_command_batch(self, msg: GripperCommandArray) -> None:
        """Batched lockstep protocol: exactly one ObservationArray reply per message,
        also when the command is rejected or fails (so the client never hangs)."""
        reply = self.commands.command_batch(msg.header.frame_id, msg.op, msg.env_indices, msg.actions,
                                            msg.seq, msg.seed)
        if reply is not None:
            self.publish_observations(reply)

    @_guarded
    def on_realtime_tick(self) -> None:
        self.publish_observations(Reply(self.commands.realtime_step()))
        done = self.commands.end_finished_episodes()
        if len(done):
            self.publish_observations(Reply(done))

    @_guarded
    def on_goal(self, msg: PointStamped) -> None:
        """A hand-published goal, applied to every instance of the node."""
        frame = msg.header.frame_id
        idx = self.commands.goal(frame, (msg.point.x, msg.point.y, msg.point.z))
        if idx is not None:
            self.publish_observations(Reply(idx, reply_to=self.commands.reply_frame(frame)))

    # ------------------------------------------------------------ services
    def on_set_task(self, request: SetTask.Request, response: SetTask.Response) -> SetTask.Response:
        def answer() -> None:
            response.success = True
            response.error = SetTask.Response.ERROR_NONE
            response.message = f"{self.host.task} ({self.host.goal_split})"
            self.publish_observations(Reply(np.arange(self.host.num_envs)))

        refusal = self.commands.set_task_service(request.task, request.goal_split, request.seed, answer)
        if refusal is not None:
            fill_refusal(response, refusal)
        response.observation_size = self.host.observation_size
        response.goal_size = iface.GOAL_SIZE
        response.action_size = iface.ACTION_SIZE
        response.num_envs = self.host.num_envs
        return response

    def on_reset(self, request: Reset.Request, response: Reset.Response) -> Reset.Response:
        def answer(idx: np.ndarray) -> None:
            stamp = self.get_clock().now().to_msg()
            for i in idx:
                msg = Observation()
                msg.header.stamp = stamp
                msg.header.frame_id = iface.WORLD_FRAME
                response.observations.append(fill_observation(msg, self.host, int(i)))
            response.success = True
            response.error = Reset.Response.ERROR_NONE
            response.message = f"reset {len(idx)} instance(s)"
            self.publish_observations(Reply(idx))

        refusal = self.commands.reset_service(request.env_index, request.seed, answer)
        if refusal is not None:
            fill_refusal(response, refusal)
        return response

    # ------------------------------------------------------------ parameters
    def on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """`ros2 param set` of task / goal_split: refused with the way that works (the
        set_task service); the node itself sets them to follow set_task. The other
        parameters are read-only (rclpy refuses them before this is called)."""
        if self._syncing_task_parameters:
            return SetParametersResult(successful=True)
        names = [p.name for p in params if p.name in TASK_PARAMETERS]
        if not names:
            return SetParametersResult(successful=True)
        ns = self.get_namespace()
        return SetParametersResult(successful=False, reason=(
            f"{' and '.join(names)}: changed only by the set_task service (it resets every instance): "
            f"ros2 service call {iface.sim_topic(ns, iface.SIM_SET_TASK)} {iface.SET_TASK_TYPE} "
            "\"{task: FetchPush, goal_split: all, seed: -1}\""))

    def _sync_task_parameters(self) -> None:
        """Make the task / goal_split parameters say what the host now runs."""
        self._syncing_task_parameters = True
        try:
            self.set_parameters([Parameter("task", value=self.host.task),
                                 Parameter("goal_split", value=self.host.goal_split)])
        finally:
            self._syncing_task_parameters = False

    # ------------------------------------------------------------ status
    def on_status_timer(self) -> None:
        try:
            now = time.monotonic()
            self.commands.watch_owner()
            if self.commands.status_due(now):
                msg = SimStatus()
                self._stamp(msg.header)
                images = self.renderer is not None and self.renderer.enabled
                self.status_pub.publish(fill_sim_status(msg, self.host, self.mode, images,
                                                        self.commands.log.last_warning))
                self.commands.status_published(now)
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(f"status timer failed: {exc!r}", throttle_duration_sec=5.0)

    # ------------------------------------------------------------ images
    def _start_images(self, width: int, height: int, rate_hz: float, camera: str = "") -> None:
        """Offscreen rendering of instance 0; off with a clear error if impossible.
        Rendering runs in the executor (a 320x240 frame took ~15 ms with OSMesa
        here), so lockstep stepping pauses that long per image."""
        try:
            self.renderer = InstanceCamera(self.host.envs[0], width, height, camera, error=self._log_error)
        except Exception as exc:  # noqa: BLE001 - no OpenGL here: keep the node, drop the feature
            self.renderer = None
            self.get_logger().error(
                "publish_images is on but offscreen rendering is impossible here "
                f"(MUJOCO_GL={os.environ.get('MUJOCO_GL', '<unset>')}: {exc!r}); images stay OFF. "
                f"To get images: {NO_GL_HINT}.")
            return
        self.image_pub = self.create_publisher(Image, iface.SIM_IMAGE, iface.SENSOR_DATA.to_rclpy())
        self.create_timer(1.0 / max(rate_hz, 0.1), self.on_image_timer)
        self.get_logger().info(f"publishing {width}x{height} images at {rate_hz:g} Hz on {self.image_pub.topic_name}")

    @_guarded
    def on_image_timer(self) -> None:
        pixels = self.renderer.render(self.host.envs[0])
        msg = Image()
        self._stamp(msg.header)
        msg.height, msg.width = int(pixels.shape[0]), int(pixels.shape[1])
        msg.encoding = "rgb8"
        msg.is_bigendian = 0
        msg.step = msg.width * 3
        msg.data = pixels.tobytes()
        self.image_pub.publish(msg)

    def destroy_node(self) -> None:
        if self.renderer is not None:
            try:
                self.renderer.close()
            except Exception:  # noqa: BLE001
                pass
            self.renderer = None
        super().destroy_node()


# ---------------------------------------------------------------- running
def _watched_parent() -> int | None:
    """The pid in $GARGAML_SIM_PARENT_PID (set by start_sim_process): the node exits
    when it stops being its parent, so a killed learner leaves no orphan simulator."""
    value = os.environ.get(iface.SIM_PARENT_PID_ENV, "")
    try:
        pid = int(value)
    except ValueError:
        return None
    return pid if pid == os.getppid() else None


def run(parameter_overrides: dict | None = None, namespace: str | None = None,
        args: list[str] | None = None, executor: str = "events") -> int:
    """Run the node until SIGINT/SIGTERM; returns the exit code (0 on a signal).

    The executor's spin() is not used: EventsExecutor.spin() busy-loops and
    ignores signals in these wheels, so the loop is `spin_once(0.1)` with our
    own signal handlers (StopSignals, kept through the clean-up too) setting a flag."""
    with RosSession(args, executor=executor) as ros:
        try:
            node = FetchSimNode(parameter_overrides, namespace)
        except Exception as exc:  # noqa: BLE001 - bad parameters: a message, not a traceback
            print(f"fetch_sim_node: cannot start: {exc}", file=sys.stderr)
            return 2
        ros.add_node(node)
        _spin_until_stopped(node, ros)
        return 0


def _spin_until_stopped(node: FetchSimNode, ros: RosSession) -> None:
    """Spin until a stop signal, rclpy's shutdown, or (when watched) the parent's exit."""
    parent = _watched_parent()
    next_check = time.monotonic() + 0.5
    while ros.ok():
        ros.spin_once(timeout_sec=0.1)
        if parent is not None and time.monotonic() >= next_check:
            next_check = time.monotonic() + 0.5
            if os.getppid() != parent:
                node.get_logger().warning(f"parent process {parent} is gone: shutting down")
                return
    if ros.stop.requested:
        node.get_logger().info(f"signal {ros.stop.name}: shutting down")


def main(argv: list[str] | None = None) -> int:
    """`ros2 run fetch_sim_node sim [--executor events|single] [--ros-args ...]`."""
    import argparse
    from rclpy.utilities import remove_ros_args
    argv = sys.argv if argv is None else argv
    parser = argparse.ArgumentParser(prog="fetch_sim_node sim", description=__doc__.splitlines()[0])
    parser.add_argument("--executor", choices=EXECUTORS, default="events")
    opts = parser.parse_args(remove_ros_args(argv)[1:])
    return run(args=argv, executor=opts.executor)


if __name__ == "__main__":
    sys.exit(main())

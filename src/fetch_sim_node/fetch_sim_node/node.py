"""ROS 2 node around the ROS-free Fetch simulator (`ros2 run fetch_sim_node sim`).

A thin adapter: parameters are declared up front, callbacks only convert
messages and call into `SimHost` (host.py), and every callback catches its
exceptions so bad input never kills the node. Names, message types and QoS
come from `interface.py`; topic and service names are relative, so
`--ros-args -r __ns:=/sim1` moves the whole interface (default namespace
`/fetch_sim`). See docs/ROS_INTERFACE.md for the protocol.

    python -m fetch_sim_node.node --ros-args -r __ns:=/sim1 -p task:=FetchPush -p num_envs:=4
"""
from __future__ import annotations

import functools
import os
import sys
import time
import traceback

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
from .host import CommandRejected, SimHost
from .ownership import NotOwner, Ownership
from .observation_messages import fill_observation, fill_observation_array
from .sim import GOAL_SPLITS, REWARD_TYPES, TASKS, SimError, UnknownGoalSplitError, UnknownTaskError
from .sim.offscreen_gl import NO_GL_HINT
from .sim.render import table_camera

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


def error_code(exc: BaseException) -> int:
    """The ERROR_* value (ObservationArray, SetTask and Reset share the numbers) of a refusal,
    from the exception's type: a client tells why from it, never by parsing `message`."""
    if isinstance(exc, NotOwner):
        return ObservationArray.ERROR_OWNED
    if isinstance(exc, UnknownTaskError):
        return ObservationArray.ERROR_UNKNOWN_TASK
    if isinstance(exc, UnknownGoalSplitError):
        return ObservationArray.ERROR_UNKNOWN_GOAL_SPLIT
    if isinstance(exc, (CommandRejected, SimError)):
        return ObservationArray.ERROR_BAD_REQUEST
    return ObservationArray.ERROR_INTERNAL


def _guarded(func):
    """Catch and count every exception of a callback (the node must survive)."""
    @functools.wraps(func)
    def wrapper(self, *args):
        try:
            return func(self, *args)
        except Exception as exc:  # noqa: BLE001 - a callback must never raise
            self._internal_error(func.__name__, exc)
            return None
    return wrapper


class FetchSimNode(Node):
    """Hosts `num_envs` Fetch instances; see the module docstring."""

    def __init__(self, parameter_overrides: dict | None = None, namespace: str | None = None, **kwargs):
        overrides = [Parameter(k, value=v) for k, v in (parameter_overrides or {}).items()]
        super().__init__(iface.SIM_NODE_NAME, namespace=namespace or iface.SIM_NAMESPACE,
                         parameter_overrides=overrides, **kwargs)
        p = self._declare_parameters()
        if p["mode"] not in iface.MODES:
            raise ValueError(f"parameter mode must be one of {', '.join(iface.MODES)}, got {p['mode']!r}")
        self.mode = p["mode"]
        self.auto_reset = bool(p["auto_reset"])
        seed = int(p["seed"])
        self.host = SimHost(int(p["num_envs"]), task=p["task"], goal_split=p["goal_split"],
                            reward_type=p["reward_type"], seed=seed if seed >= 0 else None)
        n = self.host.num_envs
        self.held = np.zeros((n, iface.ACTION_SIZE))       # realtime: latest command per instance
        self.held_seq = np.zeros(n, dtype=np.uint64)       # ... and its uint64 seq
        self._last_warning = ""
        self._throttle: dict[str, tuple[float, int]] = {}
        self._status_dirty = True
        self._last_status = 0.0
        self._batch_msg = ObservationArray()
        self._last_reply: tuple[str, int] | None = None  # (session, seq) that _batch_msg answered
        self.owner = Ownership(log=self._info)     # the one learner session served at a time
        self._create_topics_and_services(n)
        self.renderer = None
        self.image_pub = None
        if p["publish_images"]:
            self._start_images(int(p["image_width"]), int(p["image_height"]), float(p["image_rate_hz"]),
                               str(p["image_camera"]))
        self.get_logger().info(
            f"{n} x {self.host.task} ({self.host.goal_split}, {self.host.reward_type} reward), "
            f"mode {self.mode}, seed {seed if seed >= 0 else 'none'}, namespace {self.get_namespace()}")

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

    # ------------------------------------------------------------ logging
    # rclpy's logger raises ValueError when one call site logs at two severities
    # (it keys its state by the calling instruction), so warnings and errors each
    # have their own call below; a callback never picks the severity at run time.
    def _warn(self, text: str) -> None:
        """Log a warning, throttled to one a second per kind (the text up to its first ':')."""
        text = self._throttled(text)
        if text is not None:
            self.get_logger().warning(text)

    def _error(self, text: str) -> None:
        """Log an error, throttled like _warn."""
        text = self._throttled(text)
        if text is not None:
            self.get_logger().error(text)

    def _throttled(self, text: str) -> str | None:
        """The text to log now (with the number suppressed meanwhile), or None to drop it."""
        self._last_warning = text.splitlines()[0][:300]
        kind = text.split(":", 1)[0]
        now = time.monotonic()
        last, suppressed = self._throttle.get(kind, (-1e9, 0))
        if now - last < 1.0:
            self._throttle[kind] = (last, suppressed + 1)
            return None
        self._throttle[kind] = (now, 0)
        return f"{text} ({suppressed} more like this in the last second)" if suppressed else text

    def _info(self, text: str) -> None:
        self.get_logger().info(text)

    def _internal_error(self, what: str, exc: Exception) -> None:
        """Count and log an unexpected exception of a callback."""
        self.host.counters.callback_errors += 1
        self._status_dirty = True
        try:
            self._error(f"{what} failed: {exc!r}\n{traceback.format_exc(limit=4)}")
        except Exception:  # noqa: BLE001 - logging must not be what kills the node
            pass

    def _stamp(self, header) -> None:
        header.stamp = self.get_clock().now().to_msg()
        header.frame_id = iface.WORLD_FRAME

    def publish_observations(self, idx, command_seq: int | None = None, refusal: BaseException | None = None,
                             per_env: bool = True, reply_to: str = iface.WORLD_FRAME) -> None:
        """The batch (a lockstep reply when command_seq is given) and, when someone
        listens, one Observation per addressed instance. `refusal`: why the command was not
        applied (the reply's error code and message). `reply_to` (header.frame_id) is the
        session id of the sender it answers, so each learner tells its replies from others'."""
        batch = self._batch_msg             # reused: publish() serialises at once
        self._stamp(batch.header)
        batch.header.frame_id = reply_to
        batch.command_seq = int(command_seq or 0)
        batch.accepted = refusal is None
        batch.error = ObservationArray.ERROR_NONE if refusal is None else error_code(refusal)
        batch.message = "" if refusal is None else self._refusal_text(refusal)
        fill_observation_array(batch, self.host, idx)
        self.batch_pub.publish(batch)
        self._last_reply = (reply_to, batch.command_seq) if reply_to != iface.WORLD_FRAME else None
        if per_env and self.obs_pub.get_subscription_count() > 0:
            for i in idx:
                msg = Observation()
                msg.header = batch.header
                fill_observation(msg, self.host, int(i))
                self.obs_pub.publish(msg)

    @staticmethod
    def _refusal_text(exc: BaseException) -> str:
        """The human text of a refusal (an unexpected exception says it was one)."""
        return f"internal error: {exc!r}" if error_code(exc) == ObservationArray.ERROR_INTERNAL else str(exc)

    def _rejected(self, text: str) -> None:
        self.host.reject()
        self._status_dirty = True
        self._warn(f"rejected command: {text} ({self.host.counters.commands_rejected} rejected so far)")

    def _hold(self, indices, actions, seq) -> np.ndarray:
        """Realtime mode: keep a command for the next tick (checked completely first)."""
        idx = self.host.check_indices(indices)
        seq = self.host.check_seq(seq)
        self.held[idx] = self.host.check_actions(actions, len(idx))
        self.held_seq[idx] = seq
        return idx

    # ------------------------------------------------------------ ownership
    def _alive(self, node_name: str) -> bool:
        """Whether a client node of that fully qualified name is in the ROS graph."""
        return node_name in self.get_fully_qualified_node_names()

    def _admit(self, frame_id: str) -> dict | None:
        """The sender's session fields (None: anonymous); raises NotOwner (nothing changed)
        unless the sender may change the node now."""
        fields = self.owner.sender(frame_id)
        self.owner.admit(frame_id, fields, self._alive)
        return fields

    def _reply_frame(self, frame_id: str) -> str:
        """header.frame_id of what answers a message: the sender's session id (world: anonymous)."""
        fields = self.owner.sender(frame_id)
        return fields[iface.SESSION_KEY] if fields else iface.WORLD_FRAME

    def _refused_service(self, what: str) -> NotOwner | None:
        """None when an (anonymous) service call may change the node now, else the refusal
        (counted in commands_rejected and logged)."""
        try:
            self._admit("")
        except NotOwner as exc:
            self.host.reject()
            self._status_dirty = True
            self._warn(f"{what} refused: {exc} ({self.owner.refused} foreign requests refused so far)")
            return exc
        return None

    # ------------------------------------------------------------ commands
    @_guarded
    def on_command(self, msg: GripperCommand) -> None:
        """One instance's command: lockstep steps it now, realtime holds it."""
        action = (msg.dx, msg.dy, msg.dz, msg.gripper)
        try:
            self._admit(msg.header.frame_id)
            if self.mode == "lockstep":
                idx = self.host.step([msg.env_index], action, seq=msg.seq)
                self.publish_observations(idx, per_env=False, reply_to=self._reply_frame(msg.header.frame_id))
                out = Observation()
                self._stamp(out.header)
                self.obs_pub.publish(fill_observation(out, self.host, int(idx[0])))
            else:
                self._hold([msg.env_index], action, msg.seq)
        except CommandRejected as exc:
            self._rejected(str(exc))

    @_guarded
    def on_command_batch(self, msg: GripperCommandArray) -> None:
        """Batched lockstep protocol: exactly one ObservationArray reply per message,
        also when the command is rejected or fails (so the client never hangs)."""
        everyone = np.arange(self.host.num_envs)
        reply_to = self._reply_frame(msg.header.frame_id)
        if msg.seq and self._last_reply == (reply_to, msg.seq):
            # the learner asks again for a reply it lost (stalled past its DDS lease, see
            # RosSimClient._wait): answer again, do not step twice
            self.batch_pub.publish(self._batch_msg)
            return
        try:
            idx = self._apply_batch(msg, self._admit(msg.header.frame_id))
        except (CommandRejected, UnknownTaskError, UnknownGoalSplitError) as exc:
            self._rejected(str(exc))
            self.publish_observations(everyone, msg.seq, refusal=exc, per_env=False, reply_to=reply_to)
            return
        except Exception as exc:  # noqa: BLE001 - still answer
            self._internal_error("command_batch", exc)
            self.publish_observations(everyone, msg.seq, refusal=exc, per_env=False, reply_to=reply_to)
            return
        if idx is not None:
            self.publish_observations(idx, msg.seq, reply_to=reply_to)

    def _apply_batch(self, msg: GripperCommandArray, fields: dict | None):
        """Apply one batch command (`fields`: the sender's session frame); the indices to answer
        with, or None when a realtime tick answers. Each host call checks every field before it
        changes anything."""
        op = msg.op
        if op == iface.OP_SET_TASK:
            return self._session_set_task(fields, msg.seed)
        if op == GripperCommandArray.STEP:
            if self.mode == "lockstep":
                return self.host.step(msg.env_indices, msg.actions, seq=msg.seq)
            self._hold(msg.env_indices, msg.actions, msg.seq)
            return None
        if op == GripperCommandArray.RESET:
            idx = self.host.reset(msg.env_indices, seed=msg.seed if msg.seed >= 0 else None)
            self.held[idx] = 0.0
            return idx
        if op == GripperCommandArray.QUERY:
            return self.host.check_indices(msg.env_indices)
        raise CommandRejected(f"unknown op {op} (STEP={GripperCommandArray.STEP}, "
                              f"RESET={GripperCommandArray.RESET}, QUERY={GripperCommandArray.QUERY}, "
                              f"SET_TASK={iface.OP_SET_TASK})")

    def _session_set_task(self, fields: dict | None, seed: int) -> np.ndarray:
        """op SET_TASK: a session's set_task, in line with its steps (task and goal split in its frame)."""
        if not fields or "task" not in fields:
            raise CommandRejected(f"op SET_TASK ({iface.OP_SET_TASK}) needs a session frame with task= "
                                  "(and goal_split=) in header.frame_id")
        try:
            self._switch_task(fields["task"], fields.get("goal_split", ""), seed)
        except (UnknownTaskError, UnknownGoalSplitError):
            raise                      # nothing changed; the reply's error code says which
        except ValueError as exc:      # any other refusal of the host: nothing changed either
            raise CommandRejected(str(exc)) from None
        return np.arange(self.host.num_envs)

    def _switch_task(self, task: str, goal_split: str, seed: int) -> None:
        """Switch every instance (set_task service or op SET_TASK); ValueError changes nothing."""
        self.host.set_task(task, goal_split=goal_split or None, seed=seed if seed >= 0 else None)
        self._sync_task_parameters()
        self.held[:] = 0.0
        self._status_dirty = True
        self.get_logger().info(f"task set: {self.host.task} ({self.host.goal_split})")

    @_guarded
    def on_realtime_tick(self) -> None:
        self.host.step(None, self.held)
        self.host.command_seq[:] = self.held_seq
        idx = np.arange(self.host.num_envs)
        if self.auto_reset:
            done = np.flatnonzero(self.host.step_count >= self.host.max_episode_steps)
            self.publish_observations(idx)
            if len(done):
                self.host.reset(done)
                self.held[done] = 0.0
                self.publish_observations(done)
            return
        self.publish_observations(idx)

    # ------------------------------------------------------------ goals
    @_guarded
    def on_goal(self, msg: PointStamped) -> None:
        """A hand-published goal, applied to every instance of the node."""
        xyz = (msg.point.x, msg.point.y, msg.point.z)
        frame = msg.header.frame_id
        # a session frame (the owner's RosSimClient.set_goal) means the world frame
        if frame not in iface.GOAL_FRAMES and iface.parse_session_frame(frame) is None:
            self._refuse_goal(f"frame_id {frame!r} is not one of "
                              f"{', '.join(repr(f) for f in iface.GOAL_FRAMES)} (goals are in the world frame)")
            return
        try:
            self._admit(frame)
        except NotOwner as exc:
            self._refuse_goal(str(exc))
            return
        try:
            idx = self.host.set_goal(xyz)
        except ValueError as exc:
            self._status_dirty = True
            self._warn(f"goal refused: {exc}")
            return
        self.get_logger().info(f"goal set to ({xyz[0]:.3f}, {xyz[1]:.3f}, {xyz[2]:.3f}) on {len(idx)} instance(s)")
        self.publish_observations(idx, reply_to=self._reply_frame(frame))

    def _refuse_goal(self, why: str) -> None:
        self.host.counters.goals_refused += 1
        self._status_dirty = True
        self._warn(f"goal refused: {why}")

    # ------------------------------------------------------------ services
    def on_set_task(self, request: SetTask.Request, response: SetTask.Response) -> SetTask.Response:
        try:
            refusal = self._refused_service("set_task")
            if refusal:
                self._refuse(response, refusal)
            else:
                self._switch_task(request.task, request.goal_split, request.seed)
                response.success = True
                response.error = SetTask.Response.ERROR_NONE
                response.message = f"{self.host.task} ({self.host.goal_split})"
                self.publish_observations(np.arange(self.host.num_envs))
        except ValueError as exc:
            self._refuse(response, exc)
            self._warn(f"set_task refused: {exc}")
        except Exception as exc:  # noqa: BLE001
            self._internal_error("set_task", exc)
            self._refuse(response, exc)
        self._status_dirty = True
        response.observation_size = self.host.observation_size
        response.goal_size = iface.GOAL_SIZE
        response.action_size = iface.ACTION_SIZE
        response.num_envs = self.host.num_envs
        return response

    def on_reset(self, request: Reset.Request, response: Reset.Response) -> Reset.Response:
        try:
            refusal = self._refused_service("reset")
            if refusal:
                self._refuse(response, refusal)
                return response
            indices = None if request.env_index < 0 else [request.env_index]
            idx = self.host.reset(indices, seed=request.seed if request.seed >= 0 else None)
            if self.mode == "realtime":
                self.held[idx] = 0.0
            stamp = self.get_clock().now().to_msg()
            for i in idx:
                msg = Observation()
                msg.header.stamp = stamp
                msg.header.frame_id = iface.WORLD_FRAME
                response.observations.append(fill_observation(msg, self.host, int(i)))
            response.success = True
            response.error = Reset.Response.ERROR_NONE
            response.message = f"reset {len(idx)} instance(s)"
            self.publish_observations(idx)
        except Exception as exc:  # noqa: BLE001 - includes CommandRejected (bad index)
            self._refuse(response, exc)
            self._warn(f"reset refused: {exc}")
        return response

    def _refuse(self, response, exc: BaseException) -> None:
        """Fill a SetTask / Reset response that refuses: success false, the error code, the text."""
        response.success = False
        response.error = error_code(exc)
        response.message = self._refusal_text(exc)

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
    def status_message(self) -> SimStatus:
        c = self.host.counters
        msg = SimStatus()
        self._stamp(msg.header)
        msg.task = self.host.task
        msg.goal_split = self.host.goal_split
        msg.mode = self.mode
        msg.num_envs = self.host.num_envs
        msg.env_steps = c.env_steps
        msg.resets = c.resets
        msg.commands_rejected = c.commands_rejected
        msg.commands_clipped = c.commands_clipped
        msg.goals_refused = c.goals_refused
        msg.callback_errors = c.callback_errors
        msg.images_enabled = self.renderer is not None
        msg.last_warning = self._last_warning
        return msg

    def on_status_timer(self) -> None:
        try:
            now = time.monotonic()
            if self._status_dirty or now - self._last_status >= 1.0:
                self.status_pub.publish(self.status_message())
                self._status_dirty = False
                self._last_status = now
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(f"status timer failed: {exc!r}", throttle_duration_sec=5.0)

    # ------------------------------------------------------------ images
    def _start_images(self, width: int, height: int, rate_hz: float, camera: str = "") -> None:
        """Offscreen rendering of instance 0; off with a clear error if impossible.
        Rendering runs in the executor (a 320x240 frame took ~15 ms with OSMesa
        here), so lockstep stepping pauses that long per image."""
        try:
            import mujoco
            env = self.host.envs[0]
            if camera:
                if mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
                    names = [mujoco.mj_id2name(env.model, mujoco.mjtObj.mjOBJ_CAMERA, i)
                             for i in range(env.model.ncam)]
                    self.get_logger().error(f"image_camera {camera!r} is not a camera of the model "
                                            f"(cameras: {', '.join(names)}); using the default view")
                    camera = ""
            if camera:
                self._camera = camera
            else:
                self._camera = table_camera()
            self._image_size = (height, width)
            self.renderer = mujoco.Renderer(env.model, height, width)
            self._render_model = env.model
            self.renderer.update_scene(env.data, camera=self._camera)
            self.renderer.render()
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
        env = self.host.envs[0]
        if env.model is not self._render_model:      # set_task loaded another model
            import mujoco
            self.renderer.close()
            self.renderer = None
            self.renderer = mujoco.Renderer(env.model, *self._image_size)
            self._render_model = env.model
        self.renderer.update_scene(env.data, camera=self._camera)
        pixels = self.renderer.render()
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

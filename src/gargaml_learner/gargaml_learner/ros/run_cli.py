"""`gargaml run --checkpoint CKPT`: a trained policy drives the simulator live.

The simulator runs in realtime mode (25 Hz wall clock, holding the latest
command); this process subscribes to its observations, computes the
deterministic action of the checkpoint's policy and publishes it as a
GripperCommand. Goals published by hand (`gargaml goal X Y Z`, or
`ros2 topic pub` of a geometry_msgs/PointStamped on `<ns>/goal`) are followed:
the policy is goal-conditioned and reads the desired goal of every
observation. Prints distance and success once per second and whenever the
goal is reached or changes.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from contextlib import ExitStack

import numpy as np

import fetch_sim_node.interface as iface

FIRST_OBSERVATION_TIMEOUT_S = 60.0  # a simulator starting on a loaded machine takes seconds, not a minute


def register(subparsers: argparse._SubParsersAction) -> None:
    from fetch_sim_node.sim import GOAL_SPLITS, TASKS

    p = subparsers.add_parser("run", help="run a trained policy live (realtime) and follow goals set by hand",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True, help="a policy file (runs/<run>/policy.pt, results/<sweep>/<run>/policy.pt) or a "
                                                          "training checkpoint (checkpoints/last.pt)")
    p.add_argument("--task", choices=TASKS, help="task (default: the checkpoint's evaluation task)")
    p.add_argument("--goal-split", choices=GOAL_SPLITS, default="test", help="zone of the random goals")
    p.add_argument("--namespace", default=iface.SIM_NAMESPACE, help="simulator namespace")
    p.add_argument("--attach", action="store_true", help="use a simulator already running in realtime mode")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--duration", type=float, default=0.0,
                   help="stop this many seconds after the first observation (0: run until Ctrl-C)")
    p.add_argument("--episode-steps", type=int, default=0,
                   help="reset with a new random goal every N steps (0: never; follow goals set by hand)")
    p.add_argument("--publish-images", action="store_true", help="the started simulator publishes camera frames")
    p.set_defaults(func=run)


def check_args(args: argparse.Namespace) -> str | None:
    """What is wrong with the command line (None: nothing), found before a simulator starts."""
    if not (math.isfinite(args.duration) and args.duration >= 0):
        return f"--duration must be a number of seconds >= 0 (0: until Ctrl-C), got {args.duration}"
    if args.episode_steps < 0:
        return f"--episode-steps must be >= 0 (0: never reset), got {args.episode_steps}"
    try:
        iface.check_node_options(args.namespace, args.seed)
    except ValueError as e:
        return str(e)
    return None


def run(args: argparse.Namespace) -> int:
    from ..core import CheckpointError, load_policy

    problem = check_args(args)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    try:
        default_task, policy = load_policy(args.checkpoint, iface.GOAL_SIZE, iface.ACTION_SIZE)
    except (CheckpointError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    task = args.task or default_task

    from gargaml_common.ros_session import RosSession
    from .sim_processes import start_sim_process, stop_sim_process

    ns = iface.normalize_namespace(args.namespace)
    with ExitStack() as stack:
        if not args.attach:
            proc = start_sim_process(ns, task=task, goal_split=args.goal_split, seed=args.seed, mode="realtime",
                                     num_envs=1, publish_images=bool(args.publish_images))
            stack.callback(stop_sim_process, proc)
        # rclpy's own handlers installed: with SignalHandlerOptions.NO the first observation
        # arrived ~2.7 s later here (measured, cause unknown; test_run_policy_of_trained_checkpoint_live).
        # StopSignals then takes SIGINT/SIGTERM/SIGHUP over, so the summary is still printed.
        ros = stack.enter_context(RosSession(rclpy_signal_handlers=True))
        node = ros.create_node("gargaml_run")
        driver = _make_driver(node, ns, policy, args)
        print(f"[run] policy of {args.checkpoint} on {task} via {ns} (realtime 25 Hz); "
              f"set goals with `gargaml goal X Y Z --namespace {ns}`; Ctrl-C stops")
        # --duration counts from the first observation: a simulator still starting (seconds on
        # a loaded machine) would otherwise eat the time the policy was meant to run
        t_end, first_deadline = math.inf, time.monotonic() + FIRST_OBSERVATION_TIMEOUT_S
        while ros.ok() and time.monotonic() < t_end:
            ros.spin_once(timeout_sec=0.1)
            if not driver.last_obs_time and driver.sim_mode == "lockstep":
                print(f"error: the simulator at {ns} runs in lockstep mode (it steps only for a training "
                      f"learner); `gargaml run --attach` needs one in realtime mode: "
                      f"`gargaml sim --mode realtime --namespace {ns}`", file=sys.stderr)
                return 1
            if not driver.last_obs_time and time.monotonic() > first_deadline:
                print(f"error: no observation from {iface.sim_topic(ns, iface.SIM_OBSERVATION)} within "
                      f"{FIRST_OBSERVATION_TIMEOUT_S:g} s: is a simulator running there in realtime mode?",
                      file=sys.stderr)
                return 1
            if args.duration > 0 and t_end == math.inf and driver.last_obs_time:
                t_end = driver.last_obs_time + args.duration
            driver.report_if_due()
            if driver.last_obs_time and time.monotonic() - driver.last_obs_time > 5.0:
                print(f"[run] no observation from {iface.sim_topic(ns, iface.SIM_OBSERVATION)} for 5 s: "
                      "is the simulator in realtime mode?", file=sys.stderr)
                driver.last_obs_time = time.monotonic()
        print(f"[run] {driver.summary()}")
    return 0


def _make_driver(node, ns: str, policy, args: argparse.Namespace) -> "LiveDriver":
    """The LiveDriver wired to the simulator's command / observation topics (and its
    set_task service, for the episode resets of a simulator started here)."""
    from gargaml_msgs.msg import GripperCommand, Observation, SimStatus

    reliable = iface.RELIABLE_10.to_rclpy()
    cmd_pub = node.create_publisher(GripperCommand, iface.sim_topic(ns, iface.SIM_COMMAND), reliable)
    driver = LiveDriver(node, policy, cmd_pub, GripperCommand, episode_steps=args.episode_steps)
    node.create_subscription(Observation, iface.sim_topic(ns, iface.SIM_OBSERVATION), driver.on_observation,
                             reliable)
    # the simulator's latched status says its mode at once: a lockstep one never publishes
    # the realtime observations waited for above
    node.create_subscription(SimStatus, iface.sim_topic(ns, iface.SIM_STATUS), driver.on_status,
                             iface.LATCHED_1.to_rclpy())
    if not args.attach:
        from gargaml_msgs.srv import SetTask
        driver.reset_client = node.create_client(SetTask, iface.sim_topic(ns, iface.SIM_SET_TASK))
    return driver


class LiveDriver:
    """Observation in -> action out, plus the human-readable reporting."""

    def __init__(self, node, policy, cmd_pub, command_type, episode_steps: int = 0) -> None:
        self.node, self.policy, self.cmd_pub, self.Command = node, policy, cmd_pub, command_type
        self.episode_steps = episode_steps
        self.reset_client = None
        self.goal = None
        self.reached_goals = 0
        self.goals = 0
        self.steps = 0
        self.last_obs_time = 0.0
        self._next_report = 0.0
        self._last = None
        self._reached = False
        self.sim_mode = ""  # the simulator's mode, from its latched status ('' until one came)

    def on_status(self, msg) -> None:
        self.sim_mode = msg.mode

    def on_observation(self, msg) -> None:
        obs = np.asarray(msg.observation, np.float32)
        goal = np.asarray(msg.desired_goal, np.float64)
        self.last_obs_time = time.monotonic()
        self._last = msg
        if self.goal is None or np.linalg.norm(goal - self.goal) > 1e-6:
            self.goal, self._reached = goal.copy(), False
            self.goals += 1
            print(f"[run] new goal ({goal[0]:.3f}, {goal[1]:.3f}, {goal[2]:.3f})")
        if msg.success and not self._reached:
            self._reached = True
            self.reached_goals += 1
            print(f"[run] goal reached after {msg.step} steps (distance {self.distance(msg):.3f} m)")
        action = self.policy(obs, goal)
        cmd = self.Command()
        cmd.header.stamp = self.node.get_clock().now().to_msg()
        cmd.env_index = msg.env_index
        cmd.dx, cmd.dy, cmd.dz, cmd.gripper = (float(v) for v in action)
        self.cmd_pub.publish(cmd)
        self.steps += 1
        if self.episode_steps and msg.step >= self.episode_steps and self.reset_client is not None:
            from gargaml_msgs.srv import SetTask
            req = SetTask.Request()
            req.task, req.goal_split, req.seed = msg.task, "", -1
            self.reset_client.call_async(req)

    @staticmethod
    def distance(msg) -> float:
        return float(np.linalg.norm(np.asarray(msg.achieved_goal) - np.asarray(msg.desired_goal)))

    def report_if_due(self) -> None:
        now = time.monotonic()
        if self._last is None or now < self._next_report:
            return
        self._next_report = now + 1.0
        m = self._last
        print(f"[run] step {m.step:>5} distance {self.distance(m):.3f} m success {bool(m.success)}")

    def summary(self) -> str:
        return f"{self.steps} steps, {self.reached_goals}/{self.goals} goals reached"

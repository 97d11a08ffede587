"""`gargaml goal X Y Z`: set a simulator's goal by hand.

Publishes one geometry_msgs/PointStamped on `<namespace>/goal` (the same as
`ros2 topic pub --once /fetch_sim/goal geometry_msgs/msg/PointStamped ...` on a
ROS install) and waits for the simulator's next observation to confirm that
the goal was taken, or reports that it was refused. Ctrl-C / SIGTERM / SIGHUP while it
waits: exit 130.
"""
from __future__ import annotations

import argparse
import math
import sys
import time

import fetch_sim_node.interface as iface


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("goal", help="set the simulator's goal by hand (metres, world frame)")
    parser.add_argument("x", type=float)
    parser.add_argument("y", type=float)
    parser.add_argument("z", type=float)
    parser.add_argument("--namespace", default=iface.SIM_NAMESPACE,
                        help=f"simulator node namespace (default {iface.SIM_NAMESPACE})")
    parser.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for confirmation")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    goal = (args.x, args.y, args.z)
    if not all(math.isfinite(v) for v in goal):
        print(f"error: goal {goal} is not finite")
        return 2
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        print(f"error: --timeout must be a positive number of seconds, got {args.timeout}", file=sys.stderr)
        return 2
    try:  # before rclpy: its error for a bad namespace is a traceback from create_subscription
        ns = iface.check_node_options(args.namespace)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2

    from gargaml_common.ros_session import RosSession

    with RosSession() as ros:
        rc = _publish_and_confirm(ros, ros.create_node("gargaml_goal"), goal, ns, args.timeout)
        if rc is None:   # a stop signal ended a wait
            print("interrupted", file=sys.stderr)
            return 130
        return rc


def _publish_and_confirm(ros, node, goal: tuple[float, float, float], ns: str, timeout: float) -> int | None:
    """Publish the goal once a simulator subscribes and wait for its answer: 0 taken, 1 refused
    or unanswered (said why), None when a stop signal ended a wait."""
    from geometry_msgs.msg import PointStamped

    from gargaml_msgs.msg import Observation, SimStatus

    seen: list[Observation] = []
    node.create_subscription(Observation, iface.sim_topic(ns, iface.SIM_OBSERVATION), seen.append,
                             iface.RELIABLE_10.to_rclpy())
    # the node's latched health counters: a refused goal increments goals_refused and sets
    # last_warning, so a refusal is reported at once, with the simulator's reason
    statuses: list[SimStatus] = []
    node.create_subscription(SimStatus, iface.sim_topic(ns, iface.SIM_STATUS), statuses.append,
                             iface.LATCHED_1.to_rclpy())
    goal_topic = iface.sim_topic(ns, iface.SIM_GOAL)
    pub = node.create_publisher(PointStamped, goal_topic, iface.RELIABLE_10.to_rclpy())
    deadline = time.monotonic() + timeout
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline and ros.ok():
        ros.spin_once(timeout_sec=0.05)
    if not ros.ok():
        return None
    if pub.get_subscription_count() == 0:
        print(f"error: no simulator subscribes to {goal_topic} (is `gargaml sim` running in this ROS_DOMAIN_ID?)")
        return 1
    settle = min(deadline, time.monotonic() + 0.5)  # the latched status arrives soon after matching
    while not statuses and time.monotonic() < settle and ros.ok():
        ros.spin_once(timeout_sec=0.05)
    baseline = int(statuses[-1].goals_refused) if statuses else None
    msg = PointStamped()
    now = node.get_clock().now()
    msg.header.stamp = now.to_msg()
    msg.header.frame_id = iface.WORLD_FRAME
    msg.point.x, msg.point.y, msg.point.z = goal
    seen.clear()
    statuses.clear()
    pub.publish(msg)
    rc = _await_answer(ros, goal, ns, seen, statuses, baseline, now.nanoseconds, deadline)
    if rc is not None or not ros.ok():
        return rc
    print(f"goal published to {goal_topic} but no observation confirmed it within {timeout:.0f} s: "
          "the simulator refused it (outside the workspace?) or is not stepping; see its log")
    return 1


def _await_answer(ros, goal, ns: str, seen: list, statuses: list, baseline, sent_ns: int,
                  deadline: float) -> int | None:
    """Spin until an observation shows the goal (0) or the status reports its refusal (1),
    printing which; None at the deadline or on a stop signal."""
    while time.monotonic() < deadline and ros.ok():
        ros.spin_once(timeout_sec=0.05)
        for obs in seen:
            if all(abs(a - b) < 1e-4 for a, b in zip(obs.desired_goal, goal)):
                print(f"goal set: {goal} (task {obs.task}, distance {_distance(obs):.3f} m)")
                return 0
        for st in statuses:
            stamp_ns = st.header.stamp.sec * 1_000_000_000 + st.header.stamp.nanosec
            if (int(st.goals_refused) > baseline if baseline is not None else
                    stamp_ns >= sent_ns and st.last_warning.startswith("goal refused")):
                print(f"error: goal {goal} refused by {ns}: {st.last_warning.removeprefix('goal refused: ')}")
                return 1
        statuses.clear()
    return None


def _distance(obs) -> float:
    return math.dist(obs.achieved_goal, obs.desired_goal)

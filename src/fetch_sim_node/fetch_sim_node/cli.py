"""`gargaml sim`: run the Fetch simulator node in this process.

The same node as `ros2 run fetch_sim_node sim`; the options are its ROS
parameters (docs/ROS_INTERFACE.md). Stops cleanly on Ctrl-C / SIGTERM.
"""
from __future__ import annotations

import argparse
import sys

from gargaml_common.ros_session import EXECUTORS

from .interface import MODES, SIM_NAMESPACE, check_node_options
from .sim import GOAL_SPLITS, REWARD_TYPES, TASKS


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("sim", help="run the Fetch simulator ROS 2 node",
                                   description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="FetchReach", choices=TASKS)
    parser.add_argument("--seed", type=int, default=-1, help="base seed, instance i gets seed + i (< 0: unseeded)")
    parser.add_argument("--goal-split", default="all", choices=GOAL_SPLITS)
    parser.add_argument("--reward-type", default="binary", choices=REWARD_TYPES)
    parser.add_argument("--mode", default="lockstep", choices=MODES,
                        help="lockstep: one step per command; realtime: 25 Hz with the latest command")
    parser.add_argument("--num-envs", type=int, default=1, help="environment instances in this node")
    parser.add_argument("--namespace", default=SIM_NAMESPACE, help=f"node namespace (default {SIM_NAMESPACE})")
    parser.add_argument("--auto-reset", action="store_true", help="realtime: reset episodes at the time limit")
    parser.add_argument("--publish-images", action="store_true",
                        help="publish <ns>/image (needs offscreen OpenGL: MUJOCO_GL=egl or osmesa)")
    parser.add_argument("--image-rate-hz", type=float, default=5.0)
    parser.add_argument("--executor", default="events", choices=EXECUTORS)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    problem = check_args(args)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    from .node import run as run_node
    params = {
        "task": args.task,
        "seed": int(args.seed),
        "goal_split": args.goal_split,
        "reward_type": args.reward_type,
        "mode": args.mode,
        "num_envs": int(args.num_envs),
        "auto_reset": bool(args.auto_reset),
        "publish_images": bool(args.publish_images),
        "image_rate_hz": float(args.image_rate_hz),
    }
    return run_node(parameter_overrides=params, namespace=args.namespace, executor=args.executor)


def check_args(args: argparse.Namespace) -> str | None:
    """What is wrong with the command line (None: nothing), found before rclpy starts: its own
    errors for these are a traceback or a message about C function objects."""
    if args.num_envs < 1:
        return f"--num-envs must be >= 1, got {args.num_envs}"
    try:
        check_node_options(args.namespace, args.seed)
    except ValueError as e:
        return str(e)
    return None

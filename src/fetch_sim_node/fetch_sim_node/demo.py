"""`gargaml demo`: run a scripted controller in-process on a Fetch task.

No ROS: builds a `FetchEnv` and runs the task's scripted policy
(`sim/scripted.py`) for N episodes, printing per-episode and total success.
`run_scripted_episodes(env, n, ...)` is reusable by other front ends (e.g. one
that drives the simulator over ROS through an object with the same API).
"""
from __future__ import annotations

import argparse
import sys
from typing import Callable

import numpy as np

SCRIPTED_TASKS = ("FetchReach", "FetchPush", "FetchPickAndPlace", "FetchSlide")


def run_scripted_episodes(env, n: int, policy: Callable | None = None, seed: int | None = None,
                          out=None, verbose: bool = True) -> dict:
    """Run `n` episodes of `policy` (default: the task's scripted controller) on `env`
    (anything with the FetchEnv API: reset(seed=) / step / task / max_episode_steps).

    Episode k is reset with seed `seed + k` (seed None: continue the env's generator).
    Success = the step's success flag at the last step of the episode.
    Returns dict(task, episodes, successes, success_rate, per_episode=[...]).
    """
    from .sim.scripted import policy_for

    out = out or sys.stdout
    policy = policy or policy_for(env.task)
    per = []
    for k in range(int(n)):
        obs = env.reset(seed=None if seed is None else seed + k)
        success = False
        steps = 0
        for steps in range(1, env.max_episode_steps + 1):
            obs, _, success = env.step(policy(obs))
        dist = float(np.linalg.norm(np.asarray(obs["achieved_goal"]) - np.asarray(obs["desired_goal"])))
        per.append({"episode": k, "success": bool(success), "final_distance": dist, "steps": steps})
        if verbose:
            print(f"episode {k:4d}  {'success' if success else 'failure'}  "
                  f"final distance {dist:.3f} m", file=out)
    successes = sum(e["success"] for e in per)
    rate = successes / len(per) if per else 0.0
    if verbose:
        print(f"{env.task}: {successes}/{len(per)} episodes succeeded ({100 * rate:.1f}%)", file=out)
    return {"task": env.task, "episodes": len(per), "successes": successes,
            "success_rate": rate, "per_episode": per}


def _run(args: argparse.Namespace) -> int:
    from .sim import FetchEnv

    env = FetchEnv(args.task, goal_split=args.goal_split, seed=args.seed)
    print(f"scripted {args.task}, goal split {args.goal_split}, {args.episodes} episodes, "
          f"seed {args.seed}")
    run_scripted_episodes(env, args.episodes, seed=args.seed)
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "demo", help="run a scripted controller in-process (no ROS) and print success",
        description=__doc__.splitlines()[0])
    p.add_argument("--task", default="FetchPush", choices=SCRIPTED_TASKS)
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--goal-split", default="all", choices=("train", "test", "all"))
    p.set_defaults(func=_run)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="gargaml")
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["demo", *(sys.argv[1:] if argv is None else argv)])
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())

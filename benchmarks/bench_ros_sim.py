"""Env steps/s: in-process FetchVecEnv vs ROS 2 lockstep through RosSimClient.

    python benchmarks/bench_ros_sim.py                     # FetchPush, 1/4/8 envs
    python benchmarks/bench_ros_sim.py --envs 1 --executor single --spin thread

For each N: the in-process FetchVecEnv(N), then the same random actions (reset
every max_episode_steps, as a learner does) through a RosSimClient talking to
one node hosting N instances (and, with --split K, to K nodes hosting N/K
each). In-process and ROS runs alternate episode by episode (order swapped
each episode) and the median of --repeats rounds is reported, because this
machine's CPUs are shared. Steps/s include the resets. Also the pure
round-trip rate of the protocol (QUERY, no physics). Prints a table and the
ratios to in-process.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
if "ROS_DOMAIN_ID" not in os.environ:
    os.environ["ROS_DOMAIN_ID"] = str(100 + os.getpid() % 100)


def run_episode(env, actions: np.ndarray) -> float:
    """Seconds for one reset + len(actions) steps (one episode)."""
    t0 = time.perf_counter()
    env.reset()
    for a in actions:
        env.step(a)
    return time.perf_counter() - t0


def interleaved(vec, client, actions: np.ndarray, horizon: int) -> tuple[float, float]:
    """Total seconds of in-process and ROS runs, alternating episode by episode
    (swapping the order each episode) so both see the same machine load."""
    t_in = t_ros = 0.0
    for e, start in enumerate(range(0, len(actions), horizon)):
        chunk = actions[start:start + horizon]
        pair = (vec, client) if e % 2 == 0 else (client, vec)
        first = run_episode(pair[0], chunk)
        second = run_episode(pair[1], chunk)
        if e % 2 == 0:
            t_in, t_ros = t_in + first, t_ros + second
        else:
            t_in, t_ros = t_in + second, t_ros + first
    return t_in, t_ros


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="FetchPush")
    parser.add_argument("--envs", type=int, nargs="+", default=[1, 4, 8])
    parser.add_argument("--split", type=int, default=0,
                        help="also run N envs over this many nodes (N/K each; 0: off)")
    parser.add_argument("--steps", type=int, default=500, help="vector steps per round")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--executor", default="events", choices=("events", "single"),
                        help="client executor (the node uses events)")
    parser.add_argument("--node-executor", default="events", choices=("events", "single"))
    parser.add_argument("--spin", default="inline", choices=("inline", "thread"))
    args = parser.parse_args(argv)

    from fetch_sim_node.sim import FetchVecEnv
    from gargaml_learner.ros.sim_client import RosSimClient
    from gargaml_learner.ros.sim_processes import start_sim_process, stop_sim_process

    print(f"# {args.task}, {args.steps} vector steps x {args.repeats} rounds, client {args.executor}/{args.spin}, "
          f"node {args.node_executor}, ROS_DOMAIN_ID {os.environ['ROS_DOMAIN_ID']}, {os.cpu_count()} CPUs, "
          f"load {os.getloadavg()[0]:.2f}")
    rows = []
    configs = [(n, 1) for n in args.envs]
    if args.split > 1:
        configs += [(n, args.split) for n in args.envs if n % args.split == 0 and n >= args.split]
    for n, nodes in configs:
        rng = np.random.default_rng(n)
        actions = rng.uniform(-1, 1, size=(args.steps, n, 4))
        ns = [f"/bench_{os.getpid()}_{n}_{k}" for k in range(nodes)]
        procs = [start_sim_process(ns[k], executor=args.node_executor, task=args.task,
                                   num_envs=n // nodes, seed=k * (n // nodes),
                                   stdout=open(os.devnull, "w"), stderr=None)
                 for k in range(nodes)]
        try:
            client = RosSimClient(ns, executor=args.executor, spin=args.spin, connect_timeout=60)
            vec = FetchVecEnv(n, args.task, seed=0)
            interleaved(vec, client, actions[:100], vec.max_episode_steps)   # warm-up
            t_in, t_ros = [], []
            for _ in range(args.repeats):
                a, b = interleaved(vec, client, actions, vec.max_episode_steps)
                t_in.append(a)
                t_ros.append(b)
            # pure protocol round trips (no physics)
            m = 500
            t0 = time.perf_counter()
            for _ in range(m):
                client.query()
            rtt = (time.perf_counter() - t0) / m
            client.close()
        finally:
            for p in procs:
                stop_sim_process(p)
        sps_in = args.steps * n / statistics.median(t_in)
        sps_ros = args.steps * n / statistics.median(t_ros)
        rows.append((n, nodes, sps_in, sps_ros, sps_ros / sps_in, 1.0 / rtt))
        print(f"N={n:<3d} nodes={nodes}: in-process {sps_in:7.0f} env steps/s | ROS lockstep {sps_ros:7.0f} "
              f"env steps/s | ratio {sps_ros / sps_in:.2f} | protocol round trips {1.0 / rtt:6.0f}/s", flush=True)
    print()
    print("| envs | nodes | in-process env steps/s | ROS lockstep env steps/s | ROS / in-process | QUERY round trips/s |")
    print("|---:|---:|---:|---:|---:|---:|")
    for n, nodes, a, b, r, q in rows:
        print(f"| {n} | {nodes} | {a:.0f} | {b:.0f} | {r:.2f} | {q:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

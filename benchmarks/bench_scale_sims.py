"""Scale out over DDS: env steps/s of one learner stepping 1, 2, 4 simulator processes.

    python benchmarks/bench_scale_sims.py                        # FetchPush, 4 envs per simulator
    python benchmarks/bench_scale_sims.py --sims 1 2 --envs-per-sim 2 --steps 300

Each simulator process hosts --envs-per-sim instances; the learner side is one
RosSimClient that publishes a command to every node and then waits for all the
replies (lockstep), with random actions, so the learner is not the bottleneck
(what this measures is how well the simulators run side by side). Configurations
run in rotating order for --repeats rounds; the median is reported, with the ratio
to 1 simulator. Goal (issue 9): 2 simulators >= 1.6x the env steps/s of 1 on this
2-core machine.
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


def steps_per_second(client, steps: int, horizon: int, rng: np.random.Generator) -> float:
    """Env steps/s over `steps` lockstep steps (resets every `horizon`, as a learner does)."""
    n = client.num_envs
    t0 = time.perf_counter()
    for t in range(steps):
        if t % horizon == 0:
            client.reset()
        client.step(rng.uniform(-1, 1, size=(n, 4)))
    return steps * n / (time.perf_counter() - t0)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="FetchPush")
    p.add_argument("--sims", type=int, nargs="+", default=[1, 2, 4])
    p.add_argument("--envs-per-sim", type=int, default=4)
    p.add_argument("--steps", type=int, default=400, help="lockstep steps per round")
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)

    from gargaml_learner.ros.sim_client import RosSimClient
    from gargaml_learner.ros.sim_processes import start_sim_process, stop_process_groups

    print(f"# {args.task}, {args.envs_per_sim} envs per simulator, {args.steps} steps x {args.repeats} rounds, "
          f"{os.cpu_count()} CPUs, load {os.getloadavg()[0]:.2f}, ROS_DOMAIN_ID {os.environ['ROS_DOMAIN_ID']}",
          flush=True)
    results: dict[int, list[float]] = {k: [] for k in args.sims}
    rng = np.random.default_rng(0)
    for r in range(args.repeats):
        order = args.sims[r % len(args.sims):] + args.sims[:r % len(args.sims)]
        for k in order:
            ns = [f"/scale_{os.getpid()}_{k}_{i}" for i in range(k)]
            procs = [start_sim_process(n, task=args.task, num_envs=args.envs_per_sim, seed=i * args.envs_per_sim,
                                       mode="lockstep", stdout=open(os.devnull, "w"), stderr=None)
                     for i, n in enumerate(ns)]
            try:
                with RosSimClient(ns, connect_timeout=60, timeout=30) as client:
                    steps_per_second(client, 50, client.max_episode_steps, rng)  # warm-up
                    results[k].append(steps_per_second(client, args.steps, client.max_episode_steps, rng))
            finally:
                stop_process_groups(procs)
            print(f"round {r + 1}: {k} simulator(s): {results[k][-1]:.0f} env steps/s", flush=True)
    base = statistics.median(results[args.sims[0]])
    print()
    print("| simulators | envs | env steps/s (median) | ratio to 1 |")
    print("|---:|---:|---:|---:|")
    for k in args.sims:
        med = statistics.median(results[k])
        print(f"| {k} | {k * args.envs_per_sim} | {med:.0f} | {med / base:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

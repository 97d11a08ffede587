"""Concurrent tasks: wall time of a GARGAML epoch with a cycle's tasks collected side by side
(one simulator per task) vs one task after the other on the same simulators.

    python benchmarks/bench_parallel_tasks.py                       # FetchReach+FetchPush, 2 sims, tiny config
    python benchmarks/bench_parallel_tasks.py --repeats 5 --set num_envs=4 --set episodes_per_epoch=2

One RosSimClient over --sims simulator processes (num_envs split evenly) and two
trainers on it, identical but for ``parallel_tasks``: sequential (each task on all
simulators in turn, ``Collector.collect``) and parallel (``Collector.collect_tasks`` on
the client's task groups). After a warm-up epoch each, they alternate epoch by epoch
for --repeats rounds; medians are reported, with the collection time (inside
``collect_tasks``) and the env steps of an epoch (equal unless episodes_per_cycle or
meta_episodes is not a multiple of num_envs: sequential rounds them up to num_envs,
parallel to the envs of one group).
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
if "ROS_DOMAIN_ID" not in os.environ:
    os.environ["ROS_DOMAIN_ID"] = str(100 + os.getpid() % 100)
os.environ.setdefault("OMP_NUM_THREADS", "1")

# the tiny configuration of the training tests (test/train_support.py TINY), as config keys
TINY = ["algorithm=gargaml", "episodes_per_epoch=4", "gradient_updates=5", "eval_episodes=4", "num_envs=2",
        "batch_size=64", "cycles=1", "progress=false", "inner_updates=2", "meta_batch_size=32"]


def timed_collection(trainer, totals: dict) -> None:
    """Accumulate the time spent inside trainer.collector.collect_tasks (not in the caller's loop body)."""
    original = trainer.collector.collect_tasks

    def collect_tasks(*args, **kwargs):
        it = original(*args, **kwargs)
        while True:
            t0 = time.perf_counter()
            try:
                item = next(it)
            except StopIteration:
                totals["collect_s"] += time.perf_counter() - t0
                return
            totals["collect_s"] += time.perf_counter() - t0
            yield item
    trainer.collector.collect_tasks = collect_tasks


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tasks", nargs="+", default=["FetchReach", "FetchPush"])
    p.add_argument("--sims", type=int, default=2)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    args = p.parse_args(argv)

    from gargaml_learner.core import Trainer, load_config
    from gargaml_learner.ros.sim_client import RosSimClient
    from gargaml_learner.ros.sim_processes import start_sim_process, stop_process_groups

    cfg = load_config("fast", [*TINY, f"train_tasks=[{', '.join(args.tasks)}]", f"task={args.tasks[0]}",
                               *args.overrides])
    if cfg.num_envs % args.sims:
        sys.exit(f"num_envs {cfg.num_envs} does not split evenly over {args.sims} simulators")
    per_sim = cfg.num_envs // args.sims
    print(f"# GARGAML on {'+'.join(args.tasks)}, {args.sims} simulators x {per_sim} envs, "
          f"{cfg.episodes_per_cycle} episodes per task and cycle, {cfg.cycles} cycle(s), {args.repeats} repeats, "
          f"{os.cpu_count()} CPUs, load {os.getloadavg()[0]:.2f}", flush=True)
    namespaces = [f"/partasks_{os.getpid()}_{k}" for k in range(args.sims)]
    procs = [start_sim_process(ns, task=args.tasks[0], num_envs=per_sim, seed=k * per_sim, mode="lockstep",
                               stdout=open(os.devnull, "w"), stderr=None) for k, ns in enumerate(namespaces)]
    results = {"sequential": [], "parallel": []}
    try:
        with RosSimClient(namespaces, connect_timeout=60, timeout=30) as env:
            trainers, totals = {}, {}
            for mode in results:
                trainers[mode] = Trainer(cfg, env, parallel_tasks=mode == "parallel")
                totals[mode] = {"collect_s": 0.0}
                timed_collection(trainers[mode], totals[mode])
                trainers[mode].train_epoch()  # warm-up
            for r in range(args.repeats):
                for mode in (list(results) if r % 2 == 0 else list(results)[::-1]):
                    t = trainers[mode]
                    totals[mode]["collect_s"] = 0.0
                    steps0 = t.env_steps
                    t0 = time.perf_counter()
                    t.train_epoch()
                    results[mode].append((time.perf_counter() - t0, totals[mode]["collect_s"], t.env_steps - steps0))
                    print(f"round {r + 1}: {mode:10s} epoch {results[mode][-1][0]:.2f} s "
                          f"(collection {results[mode][-1][1]:.2f} s, {results[mode][-1][2]} env steps)", flush=True)
    finally:
        stop_process_groups(procs)
    med = {m: [statistics.median(x[i] for x in v) for i in range(3)] for m, v in results.items()}
    print()
    print("| collection | epoch wall time (s, median) | collection (s) | env steps per epoch | env steps/s in collection |")
    print("|---|---:|---:|---:|---:|")
    for mode, (wall, collect, steps) in med.items():
        print(f"| {mode} | {wall:.2f} | {collect:.2f} | {steps:.0f} | {steps / collect:.0f} |")
    ratio = med["sequential"][0] / med["parallel"][0]
    print(f"\nepoch wall time sequential / parallel: {ratio:.2f} "
          f"(collection: {med['sequential'][1] / med['parallel'][1]:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Sweep throughput of `gargaml experiment` with 2 jobs against 1.

    python benchmarks/bench_experiment.py                       # 4 Reach runs (sac_her, seeds 1-4), fast, 2 epochs
    python benchmarks/bench_experiment.py --epochs 1 --repeats 1 --in-process
    python benchmarks/bench_experiment.py --ray --in-process  # the local pool (2 jobs) against --ray on a
                                                              # 2-node local Ray cluster (2 CPUs a node)

Runs the same tiny sweep (experiment 1 on FetchReach, `--algos sac_her`, 4 seeds,
over ROS unless --in-process, no bags, no report) from scratch in a fresh
directory with --jobs 1 and --jobs 2, alternating (1, 2, 2, 1, ...), and reports
per jobs value the median sweep wall time, runs per hour, the CPU seconds of the
sweep and everything it started (getrusage of the waited-for descendants: the
runner, its train processes, their simulators), and the speed-up of 2 jobs over 1.
The load average before and after each sweep is printed, since other work on the
machine shares the cores.

With --ray, the two engines instead: the local process pool with --jobs 2 against
`--ray ADDRESS` on a `ray.cluster_utils.Cluster` of a head and a worker node with
2 CPUs each on this machine (2 runs at once in both), alternating, in one run of
the benchmark; the difference of their sweep wall times per run is Ray's overhead.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def sweep(jobs, args, base: Path, k: int) -> dict:
    """One sweep; `jobs` an int (the local pool) or 'ray' (args.address)."""
    d = base / f"j{jobs}-{k}"
    engine = ["--ray", args.address] if jobs == "ray" else ["--jobs", str(jobs)]
    cmd = [sys.executable, "-m", "gargaml_learner.cli", "experiment", "goals", "--tasks", "FetchReach",
           "--algos", "sac_her", "--seeds", *map(str, range(1, args.runs + 1)), "--preset", args.preset,
           "--epochs", str(args.epochs), *engine, "--no-report", "--no-tensorboard",
           *(["--allow-dirty"] if args.ray else []),   # both engines run this working tree
           "--sweep-dir", str(d / "work"), "--results-dir", str(d / "results"), "--name", f"bench-j{jobs}"]
    for item in args.set:
        cmd += ["--set", item]
    if args.in_process:
        cmd.append("--in-process")
    load0 = os.getloadavg()[0]
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if res.returncode != 0:
        sys.exit(f"sweep failed ({res.returncode}):\n{res.stdout}\n{res.stderr}")
    runs = [json.loads(p.read_text()) for p in sorted((d / "results").glob("*/run.json"))]
    out = {"jobs": jobs, "wall_s": wall, "cpu_s": (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime),
           "runs": len(runs), "run_process_s": statistics.mean(r["process_wall_time_s"] for r in runs),
           "run_train_s": statistics.mean(r["train_wall_time_s"] for r in runs),
           "load_before": load0, "load_after": os.getloadavg()[0]}
    shutil.rmtree(d, ignore_errors=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=4)
    ap.add_argument("--preset", default="fast")
    ap.add_argument("--epochs", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--repeats", type=int, default=2, help="sweeps per jobs value")
    ap.add_argument("--in-process", action="store_true")
    ap.add_argument("--ray", action="store_true", help="the local pool (2 jobs) against Ray on a local 2-node cluster")
    args = ap.parse_args()
    if args.ray:
        return bench_ray(args)
    base = Path(tempfile.mkdtemp(prefix="bench_experiment_"))
    results: dict[int, list] = {1: [], 2: []}
    order = []
    for k in range(args.repeats):
        order += [1, 2] if k % 2 == 0 else [2, 1]
    print(f"{args.runs} runs of `gargaml train --preset {args.preset} --epochs {args.epochs}` on FetchReach, "
          f"{'in-process' if args.in_process else 'over ROS'}, {os.cpu_count()} cores; order {order}", flush=True)
    for k, jobs in enumerate(order):
        r = sweep(jobs, args, base, k)
        results[jobs].append(r)
        print(f"  jobs {jobs}: {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} CPU s, per run {r['run_process_s']:.1f} s "
              f"process ({r['run_train_s']:.1f} s training), load {r['load_before']:.2f} -> {r['load_after']:.2f}",
              flush=True)
    shutil.rmtree(base, ignore_errors=True)
    print("\n| jobs | sweep wall s (median) | runs/hour | CPU s | per-run process s | per-run training s |")
    print("|---|---|---|---|---|---|")
    med = {}
    for jobs in (1, 2):
        rs = results[jobs]
        wall = statistics.median(r["wall_s"] for r in rs)
        med[jobs] = wall
        print(f"| {jobs} | {wall:.1f} | {3600 * args.runs / wall:.0f} | "
              f"{statistics.median(r['cpu_s'] for r in rs):.1f} | {statistics.median(r['run_process_s'] for r in rs):.1f} | "
              f"{statistics.median(r['run_train_s'] for r in rs):.1f} |")
    print(f"\n2 jobs vs 1: {med[1] / med[2]:.2f}x the throughput")


def bench_ray(args) -> None:
    from ray.cluster_utils import Cluster
    t0 = time.perf_counter()
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 2})
    base = Path(tempfile.mkdtemp(prefix="bench_experiment_ray_"))
    try:
        cluster.add_node(num_cpus=2)
        cluster.wait_for_nodes()
        args.address = cluster.address
        print(f"Ray {__import__('ray').__version__} cluster of 2 nodes x 2 CPUs at {cluster.address}, up in "
              f"{time.perf_counter() - t0:.1f} s; {args.runs} runs of `gargaml train --preset {args.preset} "
              f"--epochs {args.epochs}` on FetchReach, {'in-process' if args.in_process else 'over ROS'}, "
              f"{os.cpu_count()} cores", flush=True)
        results: dict = {2: [], "ray": []}
        order = []
        for k in range(args.repeats):
            order += [2, "ray"] if k % 2 == 0 else ["ray", 2]
        for k, jobs in enumerate(order):
            r = sweep(jobs, args, base, k)
            results[jobs].append(r)
            print(f"  {'ray' if jobs == 'ray' else 'local pool, jobs 2'}: {r['wall_s']:.1f} s wall, per run "
                  f"{r['run_process_s']:.1f} s process ({r['run_train_s']:.1f} s training), "
                  f"load {r['load_before']:.2f} -> {r['load_after']:.2f}", flush=True)
    finally:
        cluster.shutdown()
        shutil.rmtree(base, ignore_errors=True)
    print("\n| engine | sweep wall s (median) | runs/hour | per-run process s | per-run training s |")
    print("|---|---|---|---|---|")
    med = {}
    for jobs, label in ((2, "local pool, --jobs 2"), ("ray", "--ray, 2 nodes x 2 CPUs")):
        rs = results[jobs]
        med[jobs] = statistics.median(r["wall_s"] for r in rs)
        print(f"| {label} | {med[jobs]:.1f} | {3600 * args.runs / med[jobs]:.0f} | "
              f"{statistics.median(r['run_process_s'] for r in rs):.1f} | "
              f"{statistics.median(r['run_train_s'] for r in rs):.1f} |")
    print(f"\nRay's overhead: {(med['ray'] - med[2]) / args.runs:+.1f} s per run "
          f"({med[2] / med['ray']:.2f}x the local pool's throughput)")


if __name__ == "__main__":
    main()

"""Training throughput over ROS vs in-process, and bag write throughput while training.

    python benchmarks/bench_ros_train.py                    # fast preset, FetchReach, 3 epochs
    python benchmarks/bench_ros_train.py --epochs 2 --repeats 3 --set num_envs=8

Runs the same `gargaml train` config (preset, task, epochs, seed: identical
learning, the core is deterministic) as separate processes:

    in-process          --in-process --no-bag  (no ROS at all: the baseline)
    in-process + bag    --in-process           (transitions/episodes/status to the bag)
    ROS                 simulator child process, lockstep over ROS, --no-bag
    ROS + bag           simulator child process + the full bag (the default `gargaml train`)

Env steps/s = env_steps / the trainer's wall_time_s (metrics.csv: collection,
gradient updates and evaluation; process start-up excluded). Bag throughput =
messages and bytes of the bag over the same wall time. The modes alternate
(order rotated each repeat) and medians are reported, because the CPUs may be
shared. Goal: the ROS path (ROS + bag) keeps >= 75 % of in-process throughput.
"""
from __future__ import annotations

import argparse
import csv
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
if "ROS_DOMAIN_ID" not in os.environ:
    os.environ["ROS_DOMAIN_ID"] = str(100 + os.getpid() % 100)
os.environ.setdefault("OMP_NUM_THREADS", "1")

MODES = {
    "in-process": ["--in-process", "--no-bag"],
    "in-process + bag": ["--in-process"],
    "ROS": ["--no-bag"],
    "ROS + bag": [],
}


def run_mode(name: str, flags: list[str], args, workdir: Path, k: int) -> dict:
    cwd = workdir / f"{name.replace(' ', '').replace('+', '_')}-{k}"
    cwd.mkdir(parents=True)
    ns = f"/bench_train_{os.getpid()}_{k}"
    argv = [sys.executable, "-m", "gargaml_learner.cli", "train", "--preset", args.preset, "--task", args.task,
            "--epochs", str(args.epochs), "--seed", str(args.seed), "--run-dir", "runs/b", "--no-progress",
            "--sim-namespace", ns, *flags]
    for s in args.overrides:
        argv += ["--set", s]
    t0 = time.perf_counter()
    proc = subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=args.timeout)
    process_s = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{name}: gargaml train failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    with open(cwd / "runs" / "b" / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    last = rows[-1]
    out = {"mode": name, "env_steps": int(last["env_steps"]), "wall_s": float(last["wall_time_s"]),
           "process_s": process_s, "test_success": last["test_success"],
           "critic_loss": last["critic_loss"], "bag_msgs": 0, "bag_bytes": 0}
    out["steps_s"] = out["env_steps"] / out["wall_s"]
    bag = cwd / "bags" / "b"
    if bag.is_dir():
        meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        out["bag_msgs"] = int(meta["message_count"])
        out["bag_bytes"] = sum(p.stat().st_size for p in bag.glob("*.mcap"))
        out["bag_files"] = len(meta["files"])
    if not args.keep:
        shutil.rmtree(cwd, ignore_errors=True)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="fast")
    parser.add_argument("--task", default="FetchReach")
    parser.add_argument("--epochs", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--modes", nargs="+", default=list(MODES), choices=list(MODES))
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--timeout", type=float, default=900.0)
    parser.add_argument("--keep", action="store_true", help="keep the runs' directories")
    args = parser.parse_args(argv)

    workdir = Path(tempfile.mkdtemp(prefix="bench_ros_train_"))
    print(f"# bench_ros_train: preset {args.preset}, {args.task}, {args.epochs} epochs, seed {args.seed}, "
          f"{args.repeats} repeat(s){', --set ' + ' '.join(args.overrides) if args.overrides else ''}")
    print(f"# {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at start; workdir {workdir}")
    results: dict[str, list[dict]] = {m: [] for m in args.modes}
    k = 0
    for r in range(args.repeats):
        order = args.modes[r % len(args.modes):] + args.modes[:r % len(args.modes)]
        for name in order:
            res = run_mode(name, MODES[name], args, workdir, k)
            k += 1
            results[name].append(res)
            print(f"  repeat {r + 1}: {name:<17} {res['steps_s']:8.1f} env steps/s "
                  f"({res['env_steps']} steps in {res['wall_s']:.1f} s; process {res['process_s']:.1f} s)",
                  flush=True)
    if not args.keep:
        shutil.rmtree(workdir, ignore_errors=True)
    print(f"# load average {os.getloadavg()[0]:.2f} at the end")

    def med(name, key):
        return statistics.median(x[key] for x in results[name])

    base = med("in-process", "steps_s") if "in-process" in results else None
    print()
    print(f"{'mode':<17} {'env steps':>9} {'train s':>8} {'steps/s':>8} {'vs in-proc':>10} "
          f"{'bag msgs':>9} {'bag MB':>7} {'msgs/s':>8} {'MB/s':>6}")
    for name in args.modes:
        wall, steps_s = med(name, "wall_s"), med(name, "steps_s")
        msgs, size = med(name, "bag_msgs"), med(name, "bag_bytes")
        ratio = f"{steps_s / base:9.1%}" if base else "n/a"
        bag_cols = (f"{msgs:9.0f} {size / 1e6:7.2f} {msgs / wall:8.0f} {size / 1e6 / wall:6.2f}" if msgs
                    else f"{'-':>9} {'-':>7} {'-':>8} {'-':>6}")
        print(f"{name:<17} {results[name][0]['env_steps']:9d} {wall:8.2f} {steps_s:8.1f} {ratio:>10} {bag_cols}")
    finals = {(x["test_success"], x["critic_loss"]) for v in results.values() for x in v}
    print(f"\nidentical learning in all modes (final test_success, critic_loss): {len(finals) == 1} {sorted(finals)}")
    if base and "ROS + bag" in results:
        ratio = med("ROS + bag", "steps_s") / base
        print(f"ROS path (sim child + bag) throughput = {ratio:.1%} of in-process: cost {1 - ratio:.1%} "
              f"(goal < 25 %): {'MET' if ratio >= 0.75 else 'NOT MET'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

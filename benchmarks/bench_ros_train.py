"""Training throughput over ROS vs in-process, and bag write throughput while training.

    python benchmarks/bench_ros_train.py                    # fast preset, FetchReach, 3 epochs
    python benchmarks/bench_ros_train.py --epochs 2 --repeats 3 --set num_envs=8

Runs the same `gargaml train` config (preset, task, epochs, seed: identical
learning, the core is deterministic) as separate processes:

    in-process          --in-process --no-bag  (no ROS at all: the baseline)
    in-process + bag    --in-process           (transitions/episodes/status to the bag)
    ROS                 simulator child process, lockstep over ROS, --no-bag
    ROS + bag           simulator child process + the full bag (the default `gargaml train`)

Env steps/s = env steps of epochs 2..E / the trainer's wall time over them
(metrics.csv wall_time_s: collection, gradient updates and evaluation; start-up
and first epoch excluded); also per CPU second of the train process and its
simulator child (/proc), which other load on shared CPUs disturbs far less.
Bag throughput = messages and bytes (on disk, zstd chunks) of the whole bag
over the run's wall_time_s. The modes alternate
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


def _cpu_s(pid: int) -> float:
    """utime + stime (s) of pid and all its live descendants (the simulator child included)."""
    ticks = os.sysconf("SC_CLK_TCK")
    stats, children = {}, {}
    for p in os.listdir("/proc"):
        if not p.isdigit():
            continue
        try:
            with open(f"/proc/{p}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        stats[int(p)] = (int(fields[11]) + int(fields[12])) / ticks
        children.setdefault(int(fields[1]), []).append(int(p))
    total, todo = 0.0, [pid]
    while todo:
        q = todo.pop()
        total += stats.get(q, 0.0)
        todo += children.get(q, [])
    return total


def _rows(path: Path) -> list[dict]:
    try:
        with open(path, newline="") as f:
            return list(csv.DictReader(f))
    except OSError:
        return []


def run_mode(name: str, flags: list[str], args, workdir: Path, k: int) -> dict:
    """One `gargaml train` process. Steady state = epochs 2..E (start-up, imports and the first
    epoch's warm-up excluded): env steps over the trainer's wall time, and over the CPU seconds
    of the train process + its simulator child (robust to other load on shared CPUs)."""
    cwd = workdir / f"{name.replace(' ', '').replace('+', '_')}-{k}"
    cwd.mkdir(parents=True)
    ns = f"/bench_train_{os.getpid()}_{k}"
    argv = [sys.executable, "-m", "gargaml_learner.cli", "train", "--preset", args.preset, "--task", args.task,
            "--epochs", str(args.epochs), "--seed", str(args.seed), "--run-dir", "runs/b", "--no-progress", *flags]
    if "--in-process" not in flags:  # `gargaml train` refuses a namespace it would not use
        argv += ["--sim-namespace", ns]
    for s in args.overrides:
        argv += ["--set", s]
    metrics = cwd / "runs" / "b" / "metrics.csv"
    t0 = time.perf_counter()
    log = open(cwd / "train.log", "w")
    proc = subprocess.Popen(argv, cwd=cwd, stdout=log, stderr=subprocess.STDOUT)
    cpu = {}
    try:
        while proc.poll() is None:
            n = max(0, len(_rows(metrics)))
            if n >= 1 and 1 not in cpu:
                cpu[1] = _cpu_s(proc.pid)
            if n >= args.epochs and args.epochs not in cpu:
                cpu[args.epochs] = _cpu_s(proc.pid)
            if time.perf_counter() - t0 > args.timeout:
                proc.kill()
                raise SystemExit(f"{name}: gargaml train ran over {args.timeout} s")
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        log.close()
    process_s = time.perf_counter() - t0
    if proc.returncode != 0 or len(cpu) < 2:
        raise SystemExit(f"{name}: gargaml train failed ({proc.returncode}):\n"
                         + (cwd / "train.log").read_text()[-3000:])
    rows = _rows(metrics)
    first, last = rows[0], rows[-1]
    steps = int(last["env_steps"]) - int(first["env_steps"])
    wall = float(last["wall_time_s"]) - float(first["wall_time_s"])
    out = {"mode": name, "env_steps": int(last["env_steps"]), "steady_steps": steps, "wall_s": wall,
           "cpu_s": cpu[args.epochs] - cpu[1], "process_s": process_s, "run_wall_s": float(last["wall_time_s"]),
           "test_success": last["test_success"], "critic_loss": last["critic_loss"], "bag_msgs": 0, "bag_bytes": 0}
    out["steps_s"] = steps / wall
    out["steps_cpu_s"] = steps / out["cpu_s"]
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
            print(f"  repeat {r + 1}: {name:<17} {res['steps_s']:8.1f} env steps/s, "
                  f"{res['steps_cpu_s']:7.1f} per CPU s ({res['steady_steps']} steps in {res['wall_s']:.1f} s, "
                  f"{res['cpu_s']:.1f} CPU s; whole process {res['process_s']:.1f} s)", flush=True)
    if not args.keep:
        shutil.rmtree(workdir, ignore_errors=True)
    print(f"# load average {os.getloadavg()[0]:.2f} at the end")

    def med(name, key):
        return statistics.median(x[key] for x in results[name])

    base = med("in-process", "steps_s") if "in-process" in results else None
    base_cpu = med("in-process", "steps_cpu_s") if "in-process" in results else None
    print()
    print(f"steady state (epochs 2..{args.epochs}), medians of {args.repeats}:")
    print(f"{'mode':<17} {'steps/s':>8} {'vs in-proc':>10} {'steps/cpu-s':>11} {'vs in-proc':>10} "
          f"{'bag msgs':>9} {'bag MB':>7} {'msgs/s':>8} {'MB/s':>6}")
    for name in args.modes:
        steps_s, steps_cpu = med(name, "steps_s"), med(name, "steps_cpu_s")
        # bag throughput over the whole run (all its messages, the trainer's wall time)
        wall = med(name, "run_wall_s")
        msgs, size = med(name, "bag_msgs"), med(name, "bag_bytes")
        ratio = f"{steps_s / base:.1%}" if base else "n/a"
        ratio_cpu = f"{steps_cpu / base_cpu:.1%}" if base_cpu else "n/a"
        bag_cols = (f"{msgs:9.0f} {size / 1e6:7.2f} {msgs / wall:8.0f} {size / 1e6 / wall:6.3f}" if msgs
                    else f"{'-':>9} {'-':>7} {'-':>8} {'-':>6}")
        print(f"{name:<17} {steps_s:8.1f} {ratio:>10} {steps_cpu:11.1f} {ratio_cpu:>10} {bag_cols}")
    finals = {(x["test_success"], x["critic_loss"]) for v in results.values() for x in v}
    print(f"\nidentical learning in all modes (final test_success, critic_loss): {len(finals) == 1} {sorted(finals)}")
    if base and "ROS + bag" in results:
        ratio = med("ROS + bag", "steps_s") / base
        ratio_cpu = med("ROS + bag", "steps_cpu_s") / base_cpu
        print(f"ROS path (sim child + bag): {ratio:.1%} of in-process env steps/s (wall), {ratio_cpu:.1%} "
              f"per CPU second; cost {1 - ratio:.1%} (goal < 25 %): {'MET' if ratio >= 0.75 else 'NOT MET'}")
    if "in-process + bag" in results and "ROS + bag" in results:
        ratio = med("ROS + bag", "steps_s") / med("in-process + bag", "steps_s")
        ratio_cpu = med("ROS + bag", "steps_cpu_s") / med("in-process + bag", "steps_cpu_s")
        print(f"ROS + bag against in-process + bag: {ratio:.1%} of its env steps/s (wall), {ratio_cpu:.1%} per "
              f"CPU second (goal >= 90 %): {'MET' if ratio >= 0.9 else 'NOT MET'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

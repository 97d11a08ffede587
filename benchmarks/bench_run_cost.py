"""The CPU cost of one training run against its physical limit, measured in the same run.

    python benchmarks/bench_run_cost.py                         # 10 epochs of Push budget, over ROS, with its bag
    python benchmarks/bench_run_cost.py --in-process --epochs 4
    python benchmarks/bench_run_cost.py --algo sac_her --task FetchPush --preset budget --set batch_size=256

Runs `python -m gargaml_learner.cli train` as a child process, with the section timers of
``run_cost_hook/sitecustomize.py`` in it and in its simulator child, then prints:

- the CPU-seconds (user + system) of each process: learner, simulator(s);
- the breakdown of the learner's main thread (exclusive CPU-s per section, train and
  evaluation phases apart) and of the simulator process, plus the learner's other threads;
- the limit: the run's env steps (training and evaluation) at the raw ``mj_step`` rate on the
  same model (``bench_sim.bench_raw``, env steps per CPU-s), plus its updates at one thread's
  matmul rate at the update's widest shape and dtype (``bench_learner.update_flops`` /
  ``matmul_gflops``: FLOPs per update / GFLOP/s per CPU-s); each rate the best of 3 blocks,
  measured in this process after the run;
- as its last line, cost / limit.

Cost and limit are over the steady state, epochs 2..E: start-up (imports, ROS discovery,
the first epoch's compilation of the update) is left out, as it is spread over 130 epochs in a
full run; the whole-process CPU-s are printed too. CPU-seconds, not wall time, because the
machine may be shared: they are what another process on the same core disturbs least.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
HOOK = HERE / "run_cost_hook"
sys.path.insert(0, str(HERE))

import bench_learner  # noqa: E402  (sets one torch thread: the limit is one thread's)
import bench_sim  # noqa: E402
import torch  # noqa: E402


def run_training(args, workdir: Path) -> dict:
    """One training process with the hook; its CPU-s (user, sys) from getrusage of the children
    this process waited for (the learner, and the simulators it waited for)."""
    out = workdir / "profile"
    out.mkdir()
    src = [args.src / "src" / "gargaml_learner", args.src / "src" / "fetch_sim_node"]
    env = dict(os.environ, BENCH_RUN_COST_OUT=str(out), OMP_NUM_THREADS="1",
               PYTHONPATH=os.pathsep.join([str(HOOK), *map(str, src), os.environ.get("PYTHONPATH", "")]))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
    argv = [sys.executable, "-m", "gargaml_learner.cli", "train", "--algo", args.algo, "--task", args.task,
            "--preset", args.preset, "--epochs", str(args.epochs), "--seed", str(args.seed),
            "--run-dir", "runs/b", "--no-progress"]
    argv += ["--in-process"] if args.in_process else ["--sim-namespace", f"/bench_cost_{os.getpid()}"]
    argv += ["--no-bag"] if args.no_bag else []
    for s in args.overrides:
        argv += ["--set", s]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    w0 = time.perf_counter()
    with open(workdir / "train.log", "w") as log:
        proc = subprocess.run(argv, cwd=workdir, env=env, stdout=log, stderr=subprocess.STDOUT,
                              timeout=args.timeout)
    wall = time.perf_counter() - w0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"training failed ({proc.returncode}):\n" + (workdir / "train.log").read_text()[-3000:])
    learner = json.loads((out / "learner.json").read_text())["snapshots"]
    sims = [json.loads(p.read_text()) for p in sorted(out.glob("sim-*.json"))]
    log_text = (workdir / "train.log").read_text()
    return {"learner": learner, "sims": sims, "wall_s": wall, "log": log_text,
            "tree_user_s": after.ru_utime - before.ru_utime, "tree_sys_s": after.ru_stime - before.ru_stime}


def diff(a: dict, b: dict) -> dict:
    return {k: b.get(k, 0) - a.get(k, 0) for k in set(a) | set(b)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--algo", default="sac_her")
    p.add_argument("--task", default="FetchPush")
    p.add_argument("--preset", default="budget")
    p.add_argument("--epochs", type=int, default=10)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--in-process", action="store_true", help="the simulator in the learner's process, no ROS")
    p.add_argument("--no-bag", action="store_true")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--src", type=Path, default=HERE.parent,
                   help="the checkout whose code trains (default: this one), e.g. a baseline's")
    p.add_argument("--limit-seconds", type=float, default=6.0, help="CPU-s of each limit measurement")
    p.add_argument("--timeout", type=float, default=1800.0)
    p.add_argument("--keep", action="store_true")
    args = p.parse_args(argv)
    if args.epochs < 2:
        p.error("--epochs must be >= 2 (the steady state is epochs 2..E)")

    mode = ("in-process" if args.in_process else "ROS") + ("" if args.no_bag else " + bag")
    workdir = Path(tempfile.mkdtemp(prefix="bench_run_cost_"))
    print(f"# bench_run_cost: {args.algo} {args.task} --preset {args.preset}, {args.epochs} epochs, seed "
          f"{args.seed}, {mode}{', --set ' + ' '.join(args.overrides) if args.overrides else ''}")
    print(f"# code {args.src.resolve()} ({_git_head(args.src)}); {os.cpu_count()} CPUs, torch "
          f"{torch.__version__} {torch.backends.cpu.get_cpu_capability()}; load average "
          f"{os.getloadavg()[0]:.2f} at start")
    run = run_training(args, workdir)
    snaps = run["learner"]
    first, last = snaps[0], snaps[-1]
    print(f"# load average {os.getloadavg()[0]:.2f} after the run; {last['precision']}, "
          f"sac_update {last['sac_update']}, batch {last['batch_size']}")

    # ---- cost
    total = run["tree_user_s"] + run["tree_sys_s"]
    learner_total = last["self_cpu_s"]
    sim_total = total - learner_total
    steady_tree = last["tree_cpu_s"] - first["tree_cpu_s"]
    steady_learner = last["self_cpu_s"] - first["self_cpu_s"]
    steady_sim = steady_tree - steady_learner
    steady_wall = last["wall_s"] - first["wall_s"]
    print(f"\nwhole run: {total:.1f} CPU-s (user {run['tree_user_s']:.1f}, sys {run['tree_sys_s']:.1f}) in "
          f"{run['wall_s']:.1f} s wall: learner {learner_total:.1f}, simulator{'s' if len(run['sims']) > 1 else ''} "
          f"{sim_total:.1f} (start-up and epoch 1 included)")
    print(f"steady state, epochs 2..{args.epochs}: {steady_tree:.1f} CPU-s in {steady_wall:.1f} s wall: "
          f"learner {steady_learner:.1f}, simulator {steady_sim:.1f}")

    # ---- breakdown (steady state)
    cpu, wall, calls = (diff(first[k], last[k]) for k in ("cpu", "wall", "calls"))
    sections = sorted({k.split("/", 1)[1] for k in cpu}, key=lambda s: -sum(cpu.get(f"{ph}/{s}", 0)
                                                                             for ph in ("train", "eval")))
    main_cpu = last["main_thread_cpu_s"] - first["main_thread_cpu_s"]
    print(f"\nlearner main thread, epochs 2..{args.epochs}: exclusive CPU-s (and wall-s) per section")
    print(f"  {'section':<46} {'train':>8} {'eval':>8} {'total':>8} {'share':>6} {'wall':>8} {'calls':>8}")
    timed_sum = 0.0
    for s in sections:
        tr, ev = cpu.get(f"train/{s}", 0.0), cpu.get(f"eval/{s}", 0.0)
        w = wall.get(f"train/{s}", 0.0) + wall.get(f"eval/{s}", 0.0)
        n = calls.get(f"train/{s}", 0) + calls.get(f"eval/{s}", 0)
        timed_sum += tr + ev
        print(f"  {s:<46} {tr:8.2f} {ev:8.2f} {tr + ev:8.2f} {(tr + ev) / steady_tree:6.1%} {w:8.2f} {n:8d}")
    rest = main_cpu - timed_sum
    print(f"  {'the rest (episode arrays, loop, epoch end)':<46} {'':>8} {'':>8} {rest:8.2f} "
          f"{rest / steady_tree:6.1%}")
    eval_cpu = sum(v for k, v in cpu.items() if k.startswith("eval/"))
    print(f"  evaluation, all its sections: {eval_cpu:.2f} CPU-s ({eval_cpu / steady_tree:.1%} of the run)")
    threads = diff(first["threads"], last["threads"])
    others = {k: v for k, v in threads.items() if v > 0.05 and k.split(":")[-1] != str(_main_tid(first))}
    other_sum = steady_learner - main_cpu
    print(f"  other learner threads: {other_sum:.2f} CPU-s"
          + (" (" + ", ".join(f"{k} {v:.2f}" for k, v in sorted(others.items(), key=lambda kv: -kv[1])) + ")"
             if others else ""))
    steps = diff(first["env_steps"], last["env_steps"])
    if run["sims"]:
        sim_cpu = {}
        sim_steps = 0
        for sim in run["sims"]:
            for k, v in sim["cpu"].items():
                sim_cpu[k.split("/", 1)[1]] = sim_cpu.get(k.split("/", 1)[1], 0.0) + v
            sim_steps += sum(sim["env_steps"].values())
        run_steps = sum(last["env_steps"].values())
        # the simulators' timers cover the whole run: their share of epochs 2..E by env steps
        scale = (sum(steps.values()) / run_steps) if run_steps else 0.0
        print(f"simulator process(es), epochs 2..{args.epochs} (whole-run timers x {scale:.3f}, their env-step "
              f"share): {steady_sim:.2f} CPU-s")
        shown = 0.0
        for k, v in sorted(sim_cpu.items(), key=lambda kv: -kv[1]):
            print(f"  {k:<46} {v * scale:8.2f} {v * scale / steady_tree:6.1%}")
            shown += v * scale
        print(f"  {'the rest (ROS node: (de)serialise, executor)':<46} {steady_sim - shown:8.2f} "
              f"{(steady_sim - shown) / steady_tree:6.1%}")

    # ---- the limit, in this process, on this CPU
    n_steps = steps["train"] + steps["eval"]
    n_updates = last["grad_updates"] - first["grad_updates"]
    # the best of 3 blocks each: other load only ever slows a block down
    mj_rate = max(bench_sim.bench_raw(args.limit_seconds / 3)[0] for _ in range(3))
    dtype = torch.bfloat16 if last["precision"] == "bfloat16" else torch.float32
    flops = bench_learner.update_flops(batch_size=last["batch_size"], obs_dim=last["obs_dim"])
    gflops = max(bench_learner.matmul_gflops(dtype, block_s=args.limit_seconds / 9, batch_size=last["batch_size"],
                                             cpu=True) for _ in range(3))
    sim_limit = n_steps / mj_rate
    update_limit = n_updates * flops / (gflops * 1e9)
    limit = sim_limit + update_limit
    print(f"\nlimit, epochs 2..{args.epochs}: {n_steps} env steps ({steps['train']} train + {steps['eval']} eval) "
          f"at {mj_rate:.0f} raw mj_step env steps/CPU-s = {sim_limit:.1f} CPU-s; {n_updates} updates x "
          f"{flops / 1e9:.3f} GFLOP at {gflops:.1f} GFLOP/s ({dtype}, one thread, "
          f"[{last['batch_size']},256]x[256,256]) = {update_limit:.1f} CPU-s; total {limit:.1f} CPU-s")
    upd = cpu.get("train/update", 0.0)
    if upd:
        print(f"  update: {upd:.1f} CPU-s = {update_limit / upd:.1%} of its bound; "
              f"{n_updates / upd:.1f} updates/CPU-s")
    final = [line for line in run["log"].splitlines() if "final test success" in line]
    if final:
        print(f"  {final[-1].strip()}")
    whole_limit = (sum(last["env_steps"].values()) / mj_rate
                   + last["grad_updates"] * flops / (gflops * 1e9))
    print(f"whole run incl. start-up: cost / limit = {total:.1f} / {whole_limit:.1f} CPU-s = {total / whole_limit:.2f}")
    if not args.keep:
        shutil.rmtree(workdir, ignore_errors=True)
    else:
        print(f"  kept {workdir}")
    print(f"cost / limit = {steady_tree:.1f} / {limit:.1f} CPU-s = {steady_tree / limit:.2f}")
    return 0


def _git_head(root: Path) -> str:
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no", "--", "src"],
                               capture_output=True, text=True).stdout.strip()
    except OSError:
        return "no git"
    return head + (" + uncommitted changes in src" if dirty else "")


def _main_tid(snapshot: dict) -> int:
    """The learner's main thread: the one whose id is the process id (its name is python's)."""
    tids = [int(k.rsplit(":", 1)[1]) for k in snapshot["threads"]]
    return min(tids)


if __name__ == "__main__":
    sys.exit(main())

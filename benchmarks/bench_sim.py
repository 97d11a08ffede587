#!/usr/bin/env python3
"""Simulator throughput, single core: env steps/s and ratios to the physics limit.

Rows (all FetchPush, random actions in [-1, 1], a reset every 50 steps):
  raw mj_step x20   the limit: mujoco.mj_step(model, data, nstep=20) on the Push
                    model, the mocap moved by the same 5 cm/unit actions with two
                    numpy lines, no observation, reset = mj_resetData + state copy
  FetchEnv          our in-process env (obs dict, reward, success each step)
  FetchVecEnv N=4   per-env rate (4 x batched steps / s)
  gymnasium-robotics FetchPush-v4 via gymnasium.make (its default wrappers)

Rates are per CPU second of this (single-threaded, one-core-pinned) process
(time.process_time), so other processes' load on a shared machine mostly does
not show; wall-clock rates are printed beside them. Rounds are interleaved;
the table gives the median over rounds, and the ratio column is the median of
the per-round ratios to the limit. Usage:
  python benchmarks/bench_sim.py [--seconds 2] [--rounds 5] [--no-gym]
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

try:
    from fetch_sim_node.sim import FetchEnv, FetchVecEnv
except ImportError:  # running from a checkout without the colcon overlay
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "src", "fetch_sim_node"))
    from fetch_sim_node.sim import FetchEnv, FetchVecEnv
from fetch_sim_node.sim.tasks import get_setup  # noqa: E402

EPISODE = 50


def _timed(step_fn, reset_fn, seconds: float, per_call: int = 1) -> float:
    """env steps/s of step_fn (called in chunks) with reset_fn every EPISODE steps."""
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.0, 1.0, size=(EPISODE, per_call, 4))
    if per_call == 1:
        actions = actions[:, 0]
    n = 0
    reset_fn()
    w0, c0 = time.perf_counter(), time.process_time()
    deadline = c0 + seconds
    while True:
        for k in range(EPISODE):
            step_fn(actions[k])
        n += EPISODE
        reset_fn()
        if time.process_time() >= deadline:
            break
    w, c = time.perf_counter() - w0, time.process_time() - c0
    return n * per_call / c, n * per_call / w


def bench_raw(seconds: float) -> float:
    s = get_setup("FetchPush")
    m = s.model
    d = mujoco.MjData(m)
    mid = m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "robot0:mocap")]
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "robot0:gripper_link")
    mocap, xpos = d.mocap_pos[mid], d.xpos[body]

    def reset():
        mujoco.mj_resetData(m, d)
        d.time = s.initial_time
        d.qpos[:] = s.initial_qpos
        d.qvel[:] = s.initial_qvel
        mujoco.mj_forward(m, d)
        d.mocap_quat[mid] = [1.0, 0.0, 1.0, 0.0]

    def step(a):
        np.multiply(a[:3], 0.05, out=mocap)
        np.add(mocap, xpos, out=mocap)
        mujoco.mj_step(m, d, nstep=20)

    return _timed(step, reset, seconds)


def bench_ours(seconds: float) -> float:
    env = FetchEnv("FetchPush", seed=0)
    return _timed(env.step, env.reset, seconds)


def bench_vec(seconds: float, n: int = 4) -> float:
    venv = FetchVecEnv(n, "FetchPush", seed=0)
    return _timed(venv.step, venv.reset, seconds, per_call=n)


def bench_gym(seconds: float) -> float:
    warnings.filterwarnings("ignore")
    import gymnasium as gym
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    env = gym.make("FetchPush-v4")
    env.reset(seed=0)
    return _timed(env.step, lambda: env.reset(), seconds)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="per row per round")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--no-gym", action="store_true")
    args = ap.parse_args(argv)
    if hasattr(os, "sched_setaffinity"):
        cpu = sorted(os.sched_getaffinity(0))[-1]
        os.sched_setaffinity(0, {cpu})
    rows = [("raw mj_step x20 (limit)", bench_raw), ("FetchEnv in-process", bench_ours),
            ("FetchVecEnv N=4 (per env)", bench_vec)]
    if not args.no_gym:
        rows.append(("gymnasium-robotics FetchPush-v4", bench_gym))
    for _, fn in rows:  # warm up: model loading, caches
        fn(0.2)
    cpu = {name: [] for name, _ in rows}
    wall = {name: [] for name, _ in rows}
    for _ in range(args.rounds):
        for name, fn in rows:
            c, w = fn(args.seconds)
            cpu[name].append(c)
            wall[name].append(w)
    lim = rows[0][0]
    med = {name: statistics.median(v) for name, v in cpu.items()}
    ratio = {name: statistics.median(c / lc for c, lc in zip(cpu[name], cpu[lim])) for name in cpu}
    print(f"mujoco {mujoco.__version__}, numpy {np.__version__}, one core, FetchPush, random actions, "
          f"reset every {EPISODE} steps; {args.rounds} rounds x {args.seconds:.1f} CPU s; median")
    print(f"{'row':34s} {'steps/CPU-s':>12s} {'x limit':>8s} {'steps/wall-s':>13s}   (per round, CPU)")
    for name, _ in rows:
        print(f"{name:34s} {med[name]:12.0f} {ratio[name]:8.2f} {statistics.median(wall[name]):13.0f}   "
              f"({', '.join(f'{x:.0f}' for x in cpu[name])})")
    if not args.no_gym:
        g = "gymnasium-robotics FetchPush-v4"
        r = statistics.median(a / b for a, b in zip(cpu["FetchEnv in-process"], cpu[g]))
        print(f"FetchEnv / gymnasium-robotics: {r:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())

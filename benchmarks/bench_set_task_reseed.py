"""The in-process reseed: a trainer's per-collection ``set_task`` of the task already running
(``FetchVecEnv.set_task`` -> ``reset(seed)``, Task and MjData kept) vs the rebuild it did before
(every instance's Task and MjData made again), alone and within a collection's env work
(set_task + reset + 50 steps of zero actions; no policy).

    python benchmarks/bench_set_task_reseed.py [--reps 200]

Medians in ms. On a loaded machine the collection times vary by tens of percent from run to run;
the set_task times are the stable figure.
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from fetch_sim_node.sim import FetchVecEnv


def rebuild(vec: FetchVecEnv, task: str, goal_split: str, seed: int) -> dict:
    """What FetchVecEnv.set_task did for the running task before the reseed path: rebuild all."""
    for i, env in enumerate(vec.envs):
        env._rng = np.random.default_rng(seed + i)
        env._build(task, goal_split)
        env.reset()
    vec._alloc()
    return vec._gather()


def median_ms(fns, reps: int) -> list[float]:
    """Median ms of each of `fns`, timed in turn (interleaved, so that a change of the machine's
    load during the run weighs on all of them alike)."""
    times: list[list[float]] = [[] for _ in fns]
    for _ in range(reps):
        for fn, out in zip(fns, times):
            start = time.perf_counter()
            fn()
            out.append(time.perf_counter() - start)
    return [1e3 * statistics.median(t) for t in times]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=200, help="set_task calls timed (collections: reps / 5)")
    args = parser.parse_args()
    for task in ("FetchReach", "FetchPush", "FetchPickAndPlace"):
        for n in (1, 4):
            vec = FetchVecEnv(n, task, "train", seed=0)
            zero = np.zeros((n, 4))
            seeds = iter(range(10 ** 9))
            old = lambda: rebuild(vec, task, "train", next(seeds))  # noqa: E731
            new = lambda: vec.set_task(task, "train", seed=next(seeds))  # noqa: E731

            def collection(set_task) -> None:
                set_task()
                vec.reset()
                for _ in range(50):
                    vec.step(zero)
            set_old, set_new = median_ms([old, new], args.reps)
            col_old, col_new = median_ms([lambda: collection(old), lambda: collection(new)], max(1, args.reps // 5))
            print(f"{task:18s} N={n}: set_task {set_old:7.3f} -> {set_new:6.3f} ms; "
                  f"collection (set_task + reset + 50 steps) {col_old:7.2f} -> {col_new:7.2f} ms")


if __name__ == "__main__":
    main()

"""Learning curves of two SAC update paths side by side: float32 autograd vs bfloat16 compiled.

    python benchmarks/bench_precision_curves.py [--task FetchReach] [--seeds 1 2 3 4 5] [--epochs N]
        [--set KEY=VALUE ...]

Trains SAC+HER (the ``budget`` preset's section for the task, in-process, no files
written) once per seed and path, the paths interleaved seed by seed, and prints the
per-epoch mean zone-D success of each with its 95 % bootstrap CI, then final success
and AUC as IQM with CIs (``gargaml_learner.experiment.stats``), whether the CIs overlap
at every epoch, and the wall time of each path. ``--set`` overrides apply to both.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

os.environ.setdefault("OMP_NUM_THREADS", "1")
warnings.filterwarnings("ignore")

import numpy as np  # noqa: E402

PATHS = {"float32 autograd": ["precision=float32", "sac_update=autograd"],
         "bfloat16 compiled": ["precision=bfloat16", "sac_update=compiled"]}


def train_curve(task: str, seed: int, overrides: list[str]) -> tuple[list[float], float]:
    from gargaml_learner.core import Trainer, load_config
    cfg = load_config("budget", ["progress=false", f"seed={seed}", *overrides], algorithm="sac_her", task=task)
    trainer = Trainer(cfg)
    start = time.perf_counter()
    rows = trainer.train()
    return [float(r["test_success"]) for r in rows], time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="FetchReach")
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    p.add_argument("--epochs", type=int, default=None, help="default: the budget preset's for the task")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = p.parse_args(argv)
    import torch
    torch.set_num_threads(1)
    from gargaml_learner.experiment import stats
    extra = list(args.set) + ([f"epochs={args.epochs}"] if args.epochs else [])
    curves: dict[str, list[list[float]]] = {k: [] for k in PATHS}
    walls: dict[str, list[float]] = {k: [] for k in PATHS}
    for seed in args.seeds:
        for name, overrides in PATHS.items():
            curve, wall = train_curve(args.task, seed, overrides + extra)
            curves[name].append(curve)
            walls[name].append(wall)
            print(f"  seed {seed} {name:18s} final {curve[-1]:.2f}  {wall:6.1f} s", flush=True)
    summary = {k: stats.mean_curve_ci(np.array(v)) for k, v in curves.items()}
    names = list(PATHS)
    print(f"\n{args.task}, SAC+HER budget, {len(args.seeds)} seeds: mean zone-D success per epoch [95 % CI]")
    print("epoch " + "".join(f"{n:>28s}" for n in names))
    overlap = True
    for e in range(len(summary[names[0]]["mean"])):
        cells = []
        for n in names:
            s = summary[n]
            cells.append(f"{s['mean'][e]:.2f} [{s['ci_low'][e]:.2f}, {s['ci_high'][e]:.2f}]")
        a, b = summary[names[0]], summary[names[1]]
        overlap &= bool(a["ci_low"][e] <= b["ci_high"][e] and b["ci_low"][e] <= a["ci_high"][e])
        print(f"{e + 1:5d} " + "".join(f"{c:>28s}" for c in cells))
    for label, fn in (("final", stats.final_success), ("AUC", stats.area_under_curve)):
        parts = []
        for n in names:
            r = stats.iqm_ci(fn(np.array(curves[n])))
            parts.append(f"{n} {r['iqm']:.3f} [{r['ci_low']:.3f}, {r['ci_high']:.3f}]")
        print(f"IQM {label}: " + "; ".join(parts))
    print(f"pointwise CIs overlap at every epoch: {'yes' if overlap else 'no'}")
    for n in names:
        print(f"wall time {n}: {np.mean(walls[n]):.1f} s a run (mean of {len(walls[n])})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Learning curves of two SAC update paths side by side: float32 autograd vs bfloat16 compiled.

    python benchmarks/bench_precision_curves.py [--task FetchReach] [--seeds 1 2 3 4 5] [--epochs N]
        [--set KEY=VALUE ...]
    python benchmarks/bench_precision_curves.py --runs-a DIR... --runs-b DIR... [--names A B]

Trains SAC+HER (the ``budget`` preset's section for the task, in-process, no files
written) once per seed and path, the paths interleaved seed by seed, and prints the
per-epoch mean zone-D success of each with its 95 % bootstrap CI, then final success
and AUC as IQM with CIs (``gargaml_learner.experiment.stats``), whether the CIs overlap
at every epoch, and the wall time of each path. ``--set`` overrides apply to both.
With ``--runs-a/--runs-b`` nothing is trained: the two sets of finished runs'
``metrics.csv`` test-success curves are compared the same way, over the epochs all of
them have.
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
    from gargaml_learner.envs import make_env
    cfg = load_config("budget", ["progress=false", f"seed={seed}", *overrides], algorithm="sac_her", task=task)
    trainer = Trainer(cfg, make_env(cfg))
    start = time.perf_counter()
    rows = trainer.train()
    return [float(r["test_success"]) for r in rows], time.perf_counter() - start


def read_curve(run_dir: str) -> list[float]:
    import csv
    with open(os.path.join(run_dir, "metrics.csv"), newline="") as f:
        return [float(r["test_success"]) for r in csv.DictReader(f)]


def compare(curves: dict[str, list[list[float]]], title: str) -> bool:
    """Print the per-epoch mean curves with CIs and IQM final / AUC; True if the CIs overlap at
    every epoch."""
    from gargaml_learner.experiment import stats
    n_epochs = min(len(c) for runs in curves.values() for c in runs)
    arrays = {k: np.array([c[:n_epochs] for c in v]) for k, v in curves.items()}
    summary = {k: stats.mean_curve_ci(a) for k, a in arrays.items()}
    names = list(curves)
    print(f"\n{title}: mean zone-D success per epoch [95 % CI], {n_epochs} epochs")
    print("epoch " + "".join(f"{n:>28s}" for n in names))
    apart = []
    for e in range(n_epochs):
        a, b = summary[names[0]], summary[names[1]]
        if not (a["ci_low"][e] <= b["ci_high"][e] and b["ci_low"][e] <= a["ci_high"][e]):
            apart.append(e + 1)
        print(f"{e + 1:5d} " + "".join(f"{summary[n]['mean'][e]:.2f} [{summary[n]['ci_low'][e]:.2f}, "
                                      f"{summary[n]['ci_high'][e]:.2f}]".rjust(28) for n in names))
    for label, fn in (("final", stats.final_success), ("AUC", stats.area_under_curve)):
        parts = []
        for n in names:
            r = stats.iqm_ci(fn(arrays[n]))
            parts.append(f"{n} {r['iqm']:.3f} [{r['ci_low']:.3f}, {r['ci_high']:.3f}]")
        print(f"IQM {label}: " + "; ".join(parts))
    # pointwise 95 % CIs: over many epochs a few non-overlapping ones are expected by chance
    print(f"pointwise CIs overlap at {n_epochs - len(apart)} of {n_epochs} epochs"
          + (f"; apart at epochs {apart}" if apart else ""))
    return not apart


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="FetchReach")
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    p.add_argument("--epochs", type=int, default=None, help="default: the budget preset's for the task")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--runs-a", nargs="+", help="finished run directories (metrics.csv) of one path")
    p.add_argument("--runs-b", nargs="+", help="... and of the other")
    p.add_argument("--names", nargs=2, default=["A", "B"], metavar=("A", "B"))
    args = p.parse_args(argv)
    if args.runs_a or args.runs_b:
        if not (args.runs_a and args.runs_b):
            p.error("--runs-a and --runs-b go together")
        compare({args.names[0]: [read_curve(d) for d in args.runs_a],
                 args.names[1]: [read_curve(d) for d in args.runs_b]},
                f"{len(args.runs_a)} vs {len(args.runs_b)} finished runs")
        return 0
    import torch
    torch.set_num_threads(1)
    extra = list(args.set) + ([f"epochs={args.epochs}"] if args.epochs else [])
    curves: dict[str, list[list[float]]] = {k: [] for k in PATHS}
    walls: dict[str, list[float]] = {k: [] for k in PATHS}
    for seed in args.seeds:
        for name, overrides in PATHS.items():
            curve, wall = train_curve(args.task, seed, overrides + extra)
            curves[name].append(curve)
            walls[name].append(wall)
            print(f"  seed {seed} {name:18s} final {curve[-1]:.2f}  {wall:6.1f} s", flush=True)
    compare(curves, f"{args.task}, SAC+HER budget, {len(args.seeds)} seeds")
    for n in PATHS:
        print(f"wall time {n}: {np.mean(walls[n]):.1f} s a run (mean of {len(walls[n])})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

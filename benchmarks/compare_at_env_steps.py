"""Two groups of runs side by side at equal env steps: the mean zone-D success of each group's
per-epoch evaluations within +-window env steps of each grid point.

    python benchmarks/compare_at_env_steps.py \
        --a 'results/budget/compiled/sac_her_FetchPush_s*_inproc/metrics.csv' \
        --b 'results/budget/gargaml/gargaml_FetchPush_s*_budget/metrics.csv' --until 260000

Per-epoch evaluations are 20 episodes, so each point averages the epochs in the window (a run's
value), then the runs (mean, min and max over the group). Prints the largest gap of the means.
"""
from __future__ import annotations

import argparse
import csv
import glob

import numpy as np


def load_curve(path: str, column: str) -> tuple[np.ndarray, np.ndarray]:
    rows = list(csv.DictReader(open(path)))
    return (np.array([float(r["env_steps"]) for r in rows]),
            np.array([float(r[column]) if r[column] != "" else np.nan for r in rows]))


def window_mean(curve: tuple[np.ndarray, np.ndarray], at: float, window: float) -> float:
    x, y = curve
    m = (x > at - window) & (x <= at + window)
    return float(np.nanmean(y[m])) if m.any() else float("nan")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--a", required=True, help="glob of the first group's metrics.csv files")
    p.add_argument("--b", required=True, help="glob of the second group's metrics.csv files")
    p.add_argument("--column", default="test_success")
    p.add_argument("--step", type=float, default=20000)
    p.add_argument("--until", type=float, default=260000)
    p.add_argument("--window", type=float, default=10000)
    args = p.parse_args(argv)
    groups = {name: sorted(glob.glob(pattern)) for name, pattern in (("A", args.a), ("B", args.b))}
    for name, files in groups.items():
        if not files:
            p.error(f"--{name.lower()} matches no file")
        print(f"{name}: {len(files)} runs: {', '.join(files)}")
    curves = {name: [load_curve(f, args.column) for f in files] for name, files in groups.items()}
    print(f"{'env steps':>9} | A mean [min, max] | B mean [min, max] | B - A")
    gaps = []
    for at in np.arange(args.step, args.until + 1, args.step):
        cells, means = [], []
        for name in ("A", "B"):
            v = np.array([window_mean(c, at, args.window) for c in curves[name]])
            v = v[~np.isnan(v)]
            if v.size == 0:
                cells.append(f"{'-':>18}")
                means.append(np.nan)
                continue
            cells.append(f"{v.mean():.2f} [{v.min():.2f}, {v.max():.2f}]")
            means.append(v.mean())
        gap = means[1] - means[0]
        gaps.append((gap, at))
        print(f"{at / 1000:8.0f}k | {cells[0]} | {cells[1]} | {gap:+.2f}")
    finite = [(g, at) for g, at in gaps if not np.isnan(g)]
    if finite:
        g, at = min(finite)
        print(f"largest shortfall of B: {g:+.2f} at {at / 1000:.0f}k env steps")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

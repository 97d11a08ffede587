"""Statistics of success-rate curves with rliable (Agarwal et al. 2021): no ROS, no torch.

Scores are arrays [runs x tasks] (rliable's layout; one task: [runs x 1]).

Methods are compared at equal **training env steps**, not epochs (a GARGAML epoch
collects 1.5-2x the env steps of a SAC+HER epoch: its post-adaptation episodes count
too). A run's curve is its test success at the env-step count of each epoch's end
(metrics.csv `env_steps`), anchored at success 0 at 0 env steps (no run is evaluated
before its first epoch); each (figure, panel) has one env-step grid for all its runs.

- grid: GRID_POINTS evenly spaced env-step counts from 0 to the smallest final
  env-step count among the panel's runs, so that no run is extrapolated;
- interpolated curves: each run's curve linearly interpolated onto the grid (numpy.interp);
- final success: a run's test success at its last epoch (whatever its env steps);
- area under the curve (AUC): the trapezoid-rule area under the interpolated curve
  divided by the grid's range (env steps), in [0, 1] like the success rate (1 means
  solved from the first env step); exact for the piecewise-linear curve where the
  runs' epoch ends lie on the grid;
- IQM: interquartile mean over runs (and tasks), `rliable.metrics.aggregate_iqm`,
  with a 95% percentile CI from rliable's stratified bootstrap (runs resampled
  within each task);
- probability of improvement P(X > Y): `rliable.metrics.probability_of_improvement`
  (Mann-Whitney U / (n m), ties counted 1/2, averaged over tasks), with a 95% CI
  from the stratified independent bootstrap;
- curves: the mean over runs at each grid point with a pointwise 95% stratified-bootstrap
  CI (rliable's sample-efficiency-curve recipe).

Bootstrap draws are seeded (`seed`, default 0), so every interval is reproducible.
"""
from __future__ import annotations

import warnings

import numpy as np

DEFAULT_REPS = 2000
CI_SIZE = 0.95
GRID_POINTS = 101      # env-step grid points per panel (100 intervals)


def _rliable():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from rliable import library as rly
        from rliable import metrics
    return rly, metrics


def as_scores(values) -> np.ndarray:
    """[runs] or [runs x tasks] -> float [runs x tasks]."""
    a = np.asarray(values, dtype=np.float64)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[0] == 0:
        raise ValueError(f"scores must be [runs] or [runs x tasks] with at least one run, got shape {a.shape}")
    return a


def final_success(curves) -> np.ndarray:
    """[runs] curves of [epochs_i] (lengths may differ) -> [runs]: each run's last epoch's success."""
    return np.array([np.asarray(c, np.float64)[-1] for c in curves])


def env_step_grid(final_steps, n_points: int = GRID_POINTS) -> np.ndarray:
    """[runs] final env-step counts -> [n_points]: evenly spaced from 0 to the smallest of them."""
    end = float(np.min(final_steps))
    if not end > 0:
        raise ValueError(f"every run needs env steps > 0 to be compared on an env-step grid, got {end}")
    return np.linspace(0.0, end, n_points)


def interpolate_curves(steps, curves, grid) -> np.ndarray:
    """[runs] of [epochs_i] env steps and success, [G] grid -> [runs x G] success on the grid.

    Each run's curve starts at success 0 at 0 env steps and is linear between epoch ends.
    """
    grid = np.asarray(grid, np.float64)
    out = []
    for x, y in zip(steps, curves):
        x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
        if x.shape != y.shape or x.ndim != 1 or not np.all(np.diff(np.r_[0.0, x]) > 0):
            raise ValueError(f"env steps must be [epochs] and increase from 0, got {x.tolist()}")
        if grid[-1] > x[-1]:
            raise ValueError(f"grid ends at {grid[-1]:g} env steps, past the run's last {x[-1]:g}")
        out.append(np.interp(grid, np.r_[0.0, x], np.r_[0.0, y]))
    return np.array(out)


def area_under_curve(curves, grid) -> np.ndarray:
    """[runs x G] success on the grid [G] -> [runs]: trapezoid area / the grid's range (in [0, 1])."""
    grid = np.asarray(grid, np.float64)
    return np.trapezoid(np.asarray(curves, np.float64), grid, axis=1) / (grid[-1] - grid[0])


def _interval(rly, score_dict, func, reps, seed):
    # rliable 1.2's StratifiedBootstrap draws its indices from numpy's global RNG (np.random.choice),
    # whatever random_state says: seed that for reproducible intervals, and put it back afterwards
    saved = np.random.get_state()
    np.random.seed(seed)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")   # arch: random_state is deprecated
            return rly.get_interval_estimates(score_dict, func, reps=reps, confidence_interval_size=CI_SIZE,
                                              random_state=np.random.RandomState(seed))
    finally:
        np.random.set_state(saved)


def iqm(values) -> float:
    _, metrics = _rliable()
    return float(metrics.aggregate_iqm(as_scores(values)))


def iqm_ci(values, reps: int = DEFAULT_REPS, seed: int = 0) -> dict:
    """IQM over runs (and tasks) with its 95% stratified-bootstrap CI."""
    rly, metrics = _rliable()
    scores = as_scores(values)
    point, ci = _interval(rly, {"x": scores}, lambda s: np.array([metrics.aggregate_iqm(s)]), reps, seed)
    return {"iqm": float(point["x"][0]), "ci_low": float(ci["x"][0, 0]), "ci_high": float(ci["x"][1, 0]),
            "mean": float(scores.mean()), "n_runs": int(scores.shape[0]), "n_tasks": int(scores.shape[1])}


def probability_of_improvement(x, y, reps: int = DEFAULT_REPS, seed: int = 0) -> dict:
    """P(X > Y) of runs of X against runs of Y (per task, averaged), with its 95% CI."""
    rly, metrics = _rliable()
    sx, sy = as_scores(x), as_scores(y)
    if sx.shape[1] != sy.shape[1]:
        raise ValueError(f"X and Y must cover the same tasks, got {sx.shape} and {sy.shape}")
    point, ci = _interval(rly, {"xy": [sx, sy]}, metrics.probability_of_improvement, reps, seed)
    return {"p": float(point["xy"]), "ci_low": float(np.ravel(ci["xy"])[0]),
            "ci_high": float(np.ravel(ci["xy"])[1]), "n_x": int(sx.shape[0]), "n_y": int(sy.shape[0])}


def mean_curve_ci(curves, reps: int = DEFAULT_REPS, seed: int = 0) -> dict:
    """[runs x points] -> mean over runs per point and its pointwise 95% bootstrap CI ([points] each)."""
    rly, _ = _rliable()
    c = np.asarray(curves, np.float64)
    if c.ndim != 2 or c.shape[0] == 0:
        raise ValueError(f"curves must be [runs x points], got shape {c.shape}")
    scores = c[:, None, :]                       # [runs x 1 task x points]
    point, ci = _interval(rly, {"x": scores}, lambda s: s.mean(axis=(0, 1)), reps, seed)
    return {"mean": point["x"], "ci_low": ci["x"][0], "ci_high": ci["x"][1], "n_runs": int(c.shape[0])}

"""Statistics of success-rate curves with rliable (Agarwal et al. 2021): no ROS, no torch.

Scores are arrays [runs x tasks] (rliable's layout; one task: [runs x 1]).

- final success: a run's test success at its last epoch;
- area under the curve (AUC): the mean of its per-epoch test success over all
  epochs (the area under the success curve over the epoch axis, divided by the
  number of epochs, so it lies in [0, 1] like the success rate);
- IQM: interquartile mean over runs (and tasks), `rliable.metrics.aggregate_iqm`,
  with a 95% percentile CI from rliable's stratified bootstrap (runs resampled
  within each task);
- probability of improvement P(X > Y): `rliable.metrics.probability_of_improvement`
  (Mann-Whitney U / (n m), ties counted 1/2, averaged over tasks), with a 95% CI
  from the stratified independent bootstrap;
- curves: the mean over runs at each epoch with a pointwise 95% stratified-bootstrap
  CI (rliable's sample-efficiency-curve recipe).

Bootstrap draws are seeded (`seed`, default 0), so every interval is reproducible.
"""
from __future__ import annotations

import warnings

import numpy as np

DEFAULT_REPS = 2000
CI_SIZE = 0.95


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


def final_success(curves: np.ndarray) -> np.ndarray:
    """[runs x epochs] -> [runs]: the last epoch's success."""
    return np.asarray(curves, np.float64)[:, -1]


def area_under_curve(curves: np.ndarray) -> np.ndarray:
    """[runs x epochs] -> [runs]: mean success over the epochs (normalised AUC, in [0, 1])."""
    return np.asarray(curves, np.float64).mean(axis=1)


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
    """[runs x epochs] -> mean over runs per epoch and its pointwise 95% bootstrap CI."""
    rly, _ = _rliable()
    c = np.asarray(curves, np.float64)
    if c.ndim != 2 or c.shape[0] == 0:
        raise ValueError(f"curves must be [runs x epochs], got shape {c.shape}")
    scores = c[:, None, :]                       # [runs x 1 task x epochs]
    point, ci = _interval(rly, {"x": scores}, lambda s: s.mean(axis=(0, 1)), reps, seed)
    return {"mean": point["x"], "ci_low": ci["x"][0], "ci_high": ci["x"][1], "n_runs": int(c.shape[0])}

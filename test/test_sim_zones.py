"""Goal sampling: zones A-D (paper experiment 1), object placement, solved starts."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
try:
    import fetch_sim_node.sim  # noqa: F401
except ImportError:  # checkout without the colcon overlay
    sys.path.insert(0, str(ROOT / "src" / "fetch_sim_node"))

from fetch_sim_node.sim import SPECS, TASKS, FetchEnv, goal_success, zone_of  # noqa: E402

N = 600
CHI2_2DOF_P001 = 13.82  # chi-square critical value, 2 dof, p = 0.001
CHI2_3DOF_P001 = 16.27


def _resets(task, split, n=N, seed=0, **kw):
    env = FetchEnv(task, goal_split=split, seed=seed, **kw)
    goals, ags, grips = [], [], []
    for _ in range(n):
        o = env.reset()
        goals.append(o["desired_goal"])
        ags.append(o["achieved_goal"])
        grips.append(o["observation"][:3])
    return env, np.array(goals), np.array(ags), np.array(grips)


def _chi2(counts):
    counts = np.asarray(counts, dtype=float)
    e = counts.sum() / len(counts)
    return float(((counts - e) ** 2 / e).sum())


def test_zone_geometry():
    c = np.array([1.0, 2.0])
    pts = np.array([[1.0, 2.0], [0.9, 2.0], [0.9, 1.9], [1.0, 1.9], [1.2, 2.3]])
    assert list(zone_of(pts, c)) == ["A", "B", "C", "D", "A"]
    assert zone_of([0.5, 2.5], c) == "B"


@pytest.mark.parametrize("task", TASKS)
def test_goal_zones(task):
    spec = SPECS[task]
    r = spec.target_range
    for split, allowed in (("train", "ABC"), ("test", "D"), ("all", "ABCD")):
        env, goals, ags, grips = _resets(task, split, seed={"train": 1, "test": 2, "all": 3}[split])
        centre = env.goal_centre
        # centre O: initial gripper x-y (+ target offset for Slide)
        np.testing.assert_allclose(centre, env.initial_gripper_xpos[:2] + np.array(spec.target_offset[:2]))
        off = goals[:, :2] - centre
        assert np.all(np.abs(off) <= r + 1e-12), "outside the target_range square"
        zones = zone_of(goals[:, :2], centre)
        counts = [int(np.sum(zones == z)) for z in allowed]
        assert set(zones) == set(allowed), (split, set(zones))  # only allowed, each populated
        assert min(counts) > 0
        chi_crit = {1: 0.0, 3: CHI2_2DOF_P001, 4: CHI2_3DOF_P001}[len(allowed)]
        if len(allowed) > 1:
            assert _chi2(counts) < chi_crit, (split, counts)
        # uniform within each zone's quarter: |offset| ~ U(0, r): mean r/2, var r^2/12
        a = np.abs(off)
        np.testing.assert_allclose(a.mean(axis=0), r / 2, atol=4 * r / np.sqrt(12 * len(a)))
        np.testing.assert_allclose(a.var(axis=0), r * r / 12, rtol=0.25)
        # z as in the reference
        z = goals[:, 2]
        if task == "FetchReach":
            gz = env.initial_gripper_xpos[2]
            assert np.all(np.abs(z - gz) <= r) and z.std() > r / 3
        else:
            h = env._task.height_offset
            on_table = np.isclose(z, h)
            if spec.target_in_the_air:
                assert 0.4 < on_table.mean() < 0.6
                assert np.all((z[~on_table] > h) & (z[~on_table] < h + 0.45))
            else:
                assert on_table.all()


@pytest.mark.parametrize("task", ["FetchPush", "FetchSlide", "FetchPickAndPlace"])
def test_object_placement(task):
    spec = SPECS[task]
    env, goals, ags, grips = _resets(task, "all", n=400)
    g0 = env.initial_gripper_xpos[:2]
    d = ags[:, :2] - g0
    assert np.all(np.abs(d) <= spec.obj_range + 1e-9)
    assert np.all(np.linalg.norm(d, axis=1) >= 0.1)
    np.testing.assert_allclose(ags[:, 2], env._task.height_offset, atol=1e-9)


@pytest.mark.parametrize("task", ["FetchReach", "FetchPush", "FetchPickAndPlace"])
def test_resample_solved_starts(task):
    """Default: no episode starts solved (the HER paper's choice). Off: as the reference."""
    _, goals, ags, _ = _resets(task, "all", n=400)
    assert not goal_success(ags, goals).any()
    _, goals, ags, _ = _resets(task, "all", n=400, resample_solved=False)
    if task == "FetchPush":
        frac = goal_success(ags, goals).mean()
        assert 0.01 < frac < 0.15, frac  # the reference starts ~6% of Push episodes solved
    # the zones still hold when resampling
    env, goals, ags, _ = _resets(task, "test", n=200)
    assert set(zone_of(goals[:, :2], env.goal_centre)) == {"D"}
    assert not goal_success(ags, goals).any()

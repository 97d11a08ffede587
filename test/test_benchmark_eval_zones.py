"""benchmarks/eval_zones.py: the per-zone breakdown behind the FetchSlide diagnosis."""
from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("eval_zones", ROOT / "benchmarks" / "eval_zones.py")
eval_zones = importlib.util.module_from_spec(spec)
spec.loader.exec_module(eval_zones)


def test_zone_breakdown_counts_success_overshoot_and_untouched_per_zone():
    centre = np.array([1.0, 0.5])
    start = np.array([0.6, 0.5, 0.4])
    # zone A (dx >= 0, dy >= 0): one success, one overshoot (went 0.8 m to a goal 0.5 m away)
    # zone D (dx >= 0, dy < 0): one undershoot, one never struck; zone C: one success
    goal = np.array([[1.1, 0.6, 0.4], [1.1, 0.55, 0.4], [1.2, 0.3, 0.4], [1.05, 0.4, 0.4], [0.9, 0.4, 0.4]])
    end = np.array([[1.1, 0.61, 0.4], [1.4, 0.5, 0.4], [0.9, 0.45, 0.4], [0.61, 0.5, 0.4], [0.9, 0.41, 0.4]])
    success = np.array([1.0, 0.0, 0.0, 0.0, 1.0])
    rows = {r["zone"]: r for r in eval_zones.zone_breakdown(goal, np.tile(start, (5, 1)), end, success, centre)}

    assert sorted(rows) == ["A", "C", "D"]              # zone B has no goal: no row
    a, c, d = rows["A"], rows["C"], rows["D"]
    assert (a["episodes"], a["success"], a["failures"]) == (2, 0.5, 1)
    assert (a["overshoot"], a["untouched"]) == (1.0, 0.0)
    assert math.isclose(a["failure_error"], np.linalg.norm(end[1] - goal[1]))
    assert (d["episodes"], d["success"], d["failures"]) == (2, 0.0, 2)
    assert (d["overshoot"], d["untouched"]) == (0.0, 0.5)
    assert math.isclose(d["goal_distance"], np.mean([np.linalg.norm(goal[i, :2] - start[:2]) for i in (2, 3)]))
    assert c["success"] == 1.0 and c["failures"] == 0 and math.isnan(c["overshoot"])
    assert "zone D: success 0.00 of 2" in eval_zones.format_row("run", "test", d)

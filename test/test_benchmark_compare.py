"""benchmarks/compare_at_env_steps.py: the equal-env-steps comparison behind the GARGAML figures."""
from __future__ import annotations

import csv
import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("compare_at_env_steps", ROOT / "benchmarks" / "compare_at_env_steps.py")
compare = importlib.util.module_from_spec(spec)
spec.loader.exec_module(compare)


def write_run(path: Path, steps_per_epoch: int, successes: list[float]) -> str:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["epoch", "env_steps", "test_success"])
        for i, s in enumerate(successes, 1):
            w.writerow([i, i * steps_per_epoch, s])
    return str(path)


def test_groups_are_compared_at_equal_env_steps_not_epochs(tmp_path, capsys):
    # A: 1k env steps an epoch, success = epoch / 10; B: 2k an epoch (post-adaptation episodes),
    # the same success per env step. Compared per epoch B would look twice as fast.
    write_run(tmp_path / "a1" / "metrics.csv", 1000, [i / 10 for i in range(1, 11)])
    write_run(tmp_path / "a2" / "metrics.csv", 1000, [i / 10 for i in range(1, 11)])
    write_run(tmp_path / "b1" / "metrics.csv", 2000, [2 * i / 10 for i in range(1, 6)])
    assert compare.main(["--a", str(tmp_path / "a*" / "metrics.csv"), "--b", str(tmp_path / "b*" / "metrics.csv"),
                         "--step", "2000", "--until", "10000", "--window", "500"]) == 0
    out = capsys.readouterr().out
    assert "A: 2 runs" in out and "B: 1 runs" in out
    rows = [line for line in out.splitlines() if line.strip().endswith(("+0.00", "-0.00"))]
    assert len(rows) == 5, out                       # equal at every grid point
    assert "largest shortfall of B: +0.00" in out or "largest shortfall of B: -0.00" in out


def test_window_mean_and_shortfall(tmp_path, capsys):
    a = write_run(tmp_path / "a" / "metrics.csv", 1000, [0.0, 0.5, 1.0, 1.0])
    b = write_run(tmp_path / "b" / "metrics.csv", 1000, [0.0, 0.1, 0.2, 1.0])
    curve = compare.load_curve(a, "test_success")
    assert compare.window_mean(curve, 2500, 1000) == pytest.approx(0.75)   # epochs 2 and 3
    compare.main(["--a", a, "--b", b, "--step", "1000", "--until", "4000", "--window", "10"])
    assert "largest shortfall of B: -0.80 at 3k env steps" in capsys.readouterr().out


def test_an_empty_group_is_an_error(tmp_path):
    a = write_run(tmp_path / "a" / "metrics.csv", 1000, [0.0])
    with pytest.raises(SystemExit):
        compare.main(["--a", a, "--b", str(tmp_path / "nothing*.csv")])

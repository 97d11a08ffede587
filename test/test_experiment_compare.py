"""`gargaml experiment compare`: several sweeps' results side by side, one arm per folder, on known inputs.

An ablation is one sweep per configuration (docs/results.md, "The meta-step ablation"); a reviewer
compares the arms at equal env steps, with every seed and the probabilities of improvement, from
the committed folders alone. No train process is started here.
"""
from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from gargaml_learner.experiment import stats
from gargaml_learner.experiment.spec import goals_runs

pytest.importorskip("rliable")


def _sweep(root: Path, name: str, reach_at: float, per_epoch: int = 400, epochs: int = 8, seeds=(1, 2, 3),
           finals: list[float] | None = None, wall: float = 5.0) -> Path:
    """results/<name>: a GARGAML FetchReach sweep whose runs' test success rises linearly from 0 at 0 env
    steps to 1 at `reach_at` env steps; with `finals`, its final_eval.csv gives each seed's success."""
    runs = goals_runs(["FetchReach"], ["gargaml"], list(seeds), preset="fast")
    for spec in runs:
        spec.planned_epochs = epochs
    d = root / name
    d.mkdir(parents=True)
    (d / "sweep.yaml").write_text(yaml.safe_dump({
        "experiment": "goals", "name": name, "code_commit": "a" * 40,
        "options": {"command": f"gargaml experiment goals --name {name}"},
        "runs": [r.to_dict() for r in runs]}, sort_keys=False))
    for spec in runs:
        (d / spec.name).mkdir()
        with open(d / spec.name / "metrics.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=["epoch", "env_steps", "test_success"])
            w.writeheader()
            w.writerows({"epoch": e, "env_steps": per_epoch * e, "test_success": min(1.0, per_epoch * e / reach_at)}
                        for e in range(1, epochs + 1))
        (d / spec.name / "run.json").write_text(json.dumps({"process_wall_time_s": wall + spec.seed}))
    if finals is not None:
        with open(d / "final_eval.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["figure", "panel", "method", "run", "seed", "epoch", "env_steps", "episodes", "eval_seed",
                        "success"])
            for spec, s in zip(runs, finals):
                w.writerow(["fig2", "FetchReach", "gargaml", spec.name, spec.seed, epochs, per_epoch * epochs, 100,
                            271828, s])
    return d


def _rows(path: Path) -> list[dict]:
    return list(csv.DictReader(open(path)))


def test_each_folder_is_an_arm_on_one_env_step_grid(tmp_path):
    """Two arms, one reaching success 1 at 1,600 env steps and one at 3,200: each arm's AUC is the area
    under its own ramp on the shared grid, the faster arm is better on every run, and each run keeps
    its own folder's wall time."""
    from gargaml_learner.experiment.compare import make_comparison
    fast = _sweep(tmp_path, "ablation-fast", reach_at=1600, wall=5)
    slow = _sweep(tmp_path, "ablation-slow", reach_at=3200, wall=50)
    comp, out, written = make_comparison([fast, slow], tmp_path / "cmp", reps=200, plots=False)
    stats_rows = {r["method"]: r for r in _rows(tmp_path / "cmp" / "stats.csv")}
    assert set(stats_rows) == {"ablation-fast", "ablation-slow"}
    # over [0, 3200]: the fast ramp's area is (1600 / 2 + 1600) / 3200 = 0.75, the slow one's 0.5
    assert float(stats_rows["ablation-fast"]["auc_iqm"]) == pytest.approx(0.75, abs=1e-6)
    assert float(stats_rows["ablation-slow"]["auc_iqm"]) == pytest.approx(0.5, abs=1e-6)
    curves = _rows(tmp_path / "cmp" / "curves.csv")
    grid = {m: [float(r["env_steps"]) for r in curves if r["method"] == m] for m in stats_rows}
    assert grid["ablation-fast"] == grid["ablation-slow"] == pytest.approx(np.linspace(0, 3200, stats.GRID_POINTS))
    imp = {(r["metric"], r["x"], r["y"]): float(r["p"]) for r in _rows(tmp_path / "cmp" / "improvement.csv")}
    assert imp[("auc", "ablation-fast", "ablation-slow")] == pytest.approx(1.0)
    runs = {r["run"]: r for r in _rows(tmp_path / "cmp" / "runs.csv")}
    assert float(runs["ablation-fast/gargaml-Reach-s2"]["process_wall_time_s"]) == 7.0
    assert float(runs["ablation-slow/gargaml-Reach-s2"]["process_wall_time_s"]) == 52.0
    assert out["mismatches"] == [] and "final_eval" not in out
    summary = (tmp_path / "cmp" / "summary.md").read_text()
    assert "| ablation-slow | " in summary and "3 of 3" in summary and "P(ablation-fast > ablation-slow) = 1.00" in summary
    definition = yaml.safe_load((tmp_path / "cmp" / "compare.yaml").read_text())
    assert [s["sweep"] for s in definition["sources"]] == ["ablation-fast", "ablation-slow"]
    assert definition["sources"][0]["code_commit"] == "a" * 40
    assert not (tmp_path / "cmp" / "final_eval.csv").exists()


def test_final_eval_tables_and_their_improvement(tmp_path):
    from gargaml_learner.experiment.compare import make_comparison
    a = _sweep(tmp_path, "a", reach_at=1600, finals=[0.9, 0.8, 1.0])
    b = _sweep(tmp_path, "b", reach_at=1600, finals=[0.5, 0.6, 0.4])
    _, out, _ = make_comparison([a, b], tmp_path / "cmp", labels=["inner off", "budget"], reps=200, plots=False)
    rows = _rows(tmp_path / "cmp" / "final_eval.csv")
    table = {m: sorted(float(r["success"]) for r in rows if r["method"] == m) for m in ("inner off", "budget")}
    assert table == {"inner off": [0.8, 0.9, 1.0], "budget": [0.4, 0.5, 0.6]}
    (imp,) = out["final_eval_improvement"]
    assert (imp["x"], imp["y"], imp["p"]) == ("inner off", "budget", pytest.approx(1.0))
    # the per-epoch tables give the pair the same way round (the sources' order, not the labels' alphabet)
    assert {(r["x"], r["y"]) for r in _rows(tmp_path / "cmp" / "improvement.csv")} == {("inner off", "budget")}
    summary = (tmp_path / "cmp" / "summary.md").read_text()
    assert "| fig2 | Reach | inner off | 3200 | s1 0.90, s2 0.80, s3 1.00 | 0.90 | 0.90 [" in summary
    assert "P(inner off > budget) = 1.00" in summary


def test_arms_of_unequal_seeds_or_env_steps_are_flagged(tmp_path):
    from gargaml_learner.experiment.compare import make_comparison
    a = _sweep(tmp_path, "a", reach_at=1600)
    b = _sweep(tmp_path, "b", reach_at=1600, seeds=(1, 2), epochs=6)
    _, out, _ = make_comparison([a, b], tmp_path / "cmp", reps=100, plots=False)
    assert len(out["mismatches"]) == 2
    assert "seeds differ: a [1, 2, 3]; b [1, 2]" in out["mismatches"][0]
    assert "final env steps differ: a [3200]; b [2400]" in out["mismatches"][1]
    curves = _rows(tmp_path / "cmp" / "curves.csv")
    assert max(float(r["env_steps"]) for r in curves) == 2400          # the shortest arm's end
    assert "**Not like for like:**" in (tmp_path / "cmp" / "summary.md").read_text()


def test_a_sweep_with_two_methods_gives_an_arm_per_method(tmp_path):
    """goals-fair beside an ablation folder: its SAC+HER and GARGAML stay apart."""
    from gargaml_learner.experiment.compare import Comparison
    fair = tmp_path / "fair"
    runs = goals_runs(["FetchReach"], ["sac_her", "gargaml"], [1], preset="fast")
    for spec in runs:
        spec.resolve()
    fair.mkdir()
    (fair / "sweep.yaml").write_text(yaml.safe_dump({"experiment": "goals", "name": "fair", "options": {},
                                                     "runs": [r.to_dict() for r in runs]}, sort_keys=False))
    for spec in runs:
        (fair / spec.name).mkdir()
        (fair / spec.name / "metrics.csv").write_text(
            "epoch,env_steps,test_success\n" + "".join(f"{e},{400 * e},0.5\n" for e in range(1, spec.planned_epochs + 1)))
    comp = Comparison([fair, _sweep(tmp_path, "abl", reach_at=1600, epochs=runs[0].planned_epochs, seeds=(1,))],
                      tmp_path / "cmp")
    assert comp.methods("fig2", "FetchReach") == ["fair: GARGAML", "fair: SAC+HER", "abl"]   # the sources' order


def test_compare_command_writes_the_folder_and_refuses_bad_input(tmp_path, capsys):
    from gargaml_learner.cli import main
    a = _sweep(tmp_path, "a", reach_at=1600, finals=[1.0, 1.0, 0.9])
    b = _sweep(tmp_path, "b", reach_at=3200, finals=[0.7, 0.8, 0.9])
    r = subprocess.run([sys.executable, "-m", "gargaml_learner.cli", "experiment", "compare", str(a), str(b),
                        "--out", str(tmp_path / "cmp"), "--reps", "100"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "| fig2 | Reach | a | 3200 | s1 1.00, s2 1.00, s3 0.90 |" in r.stdout
    assert (tmp_path / "cmp" / "fig2.png").stat().st_size > 10_000

    def refused(*args) -> str:
        capsys.readouterr()
        assert main(["experiment", "compare", *map(str, args)]) == 2
        return capsys.readouterr().err
    other = ("--out", tmp_path / "other", "--no-plots")
    assert "at least two" in refused(a, *other)
    assert "given twice" in refused(a, a, *other)
    assert "not a sweep results folder" in refused(a, tmp_path / "nope", *other)
    assert "1 labels for 2" in refused(a, b, "--labels", "x", *other)
    assert "same label" in refused(a, b, "--labels", "x", "x", *other)
    assert not (tmp_path / "other").exists()
    assert "is one of the sources" in refused(a, b, "--out", b)
    assert "holds a sweep's results" in refused(a, tmp_path / "cmp", "--out", b)
    assert not (b / "compare.yaml").exists() and not (a / "compare.yaml").exists()
    assert "not a sweep results folder" in refused(a, tmp_path / "cmp", "--out", tmp_path / "c2")  # no sweep

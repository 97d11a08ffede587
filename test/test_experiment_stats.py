"""The experiment runner's statistics, report, figures and TensorBoard events, on known inputs.

The statistics module wraps rliable; it is checked against hand-computed values,
against rliable called directly, and against an independent numpy stratified
bootstrap. No train process is started here.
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
from gargaml_learner.experiment.spec import goals_runs, tasks_runs

rliable = pytest.importorskip("rliable")


# ---------------------------------------------------------------------------- hand-computed answers
def test_iqm_known_values():
    assert stats.iqm(np.arange(8)) == pytest.approx(3.5)            # mean of 2, 3, 4, 5
    assert stats.iqm([0.0, 0.0, 1.0, 1.0]) == pytest.approx(0.5)     # mean of the middle two
    # [runs x tasks]: the IQM pools every score (16 values -> the middle 8)
    scores = np.arange(16, dtype=float).reshape(8, 2)
    assert stats.iqm(scores) == pytest.approx(np.arange(4, 12).mean())
    # 5 runs (the paper's seeds): scipy's trim_mean cuts int(0.25 * 5) = 1 run at each end
    assert stats.iqm([0.0, 0.2, 0.5, 0.9, 1.0]) == pytest.approx((0.2 + 0.5 + 0.9) / 3)


def test_final_and_area_under_curve():
    assert stats.final_success([[0.0, 0.5, 1.0], [0.0, 0.5]]).tolist() == [1.0, 0.5]   # each run's last epoch
    # trapezoids on the grid over its range: (0.25 + 0.75) / 2 and (0 + 0.25) / 2
    grid = [0.0, 100.0, 200.0]
    assert stats.area_under_curve([[0.0, 0.5, 1.0], [0.0, 0.0, 0.5]], grid) == pytest.approx([0.5, 0.125])
    assert stats.area_under_curve([[1.0, 1.0, 1.0]], grid) == pytest.approx([1.0])


def test_env_step_grid_and_interpolation():
    grid = stats.env_step_grid([4800, 3200, 3600], n_points=5)
    assert grid.tolist() == [0, 800, 1600, 2400, 3200]           # from 0 to the shortest run's end
    # from success 0 at 0 env steps, linear between epoch ends; a longer run is cut at the grid's end
    on = stats.interpolate_curves([[1600, 3200], [1200, 2400, 3600]], [[0.5, 1.0], [0.3, 0.6, 0.9]], grid)
    assert on == pytest.approx(np.array([[0, 0.25, 0.5, 0.75, 1.0], [0, 0.2, 0.4, 0.6, 0.8]]))
    with pytest.raises(ValueError):                               # past a run's last env steps
        stats.interpolate_curves([[800, 1600]], [[0.5, 1.0]], grid)
    with pytest.raises(ValueError):                               # env steps that do not increase
        stats.interpolate_curves([[800, 800, 3200]], [[0.1, 0.2, 0.3]], grid)
    with pytest.raises(ValueError):                               # no env steps (offline epochs)
        stats.env_step_grid([0, 3200])


def test_probability_of_improvement_known_values():
    # Mann-Whitney: P(X > Y) + 0.5 P(X = Y) over all pairs of runs
    x, y = [0.2, 0.6, 0.6], [0.4, 0.6]
    # pairs: (.2,.4) 0, (.2,.6) 0, (.6,.4) 1, (.6,.6) .5, (.6,.4) 1, (.6,.6) .5 -> 3 / 6
    r = stats.probability_of_improvement(x, y, reps=200)
    assert r["p"] == pytest.approx(0.5)
    assert stats.probability_of_improvement([1, 2, 3], [0, 0, 0], reps=200)["p"] == pytest.approx(1.0)
    assert stats.probability_of_improvement([0, 0, 0], [1, 2, 3], reps=200)["p"] == pytest.approx(0.0)
    # two tasks: the mean of the per-task probabilities (1 and 0.5)
    two = stats.probability_of_improvement([[1, 0], [1, 0]], [[0, 0], [0, 0]], reps=200)
    assert two["p"] == pytest.approx(0.75)
    assert 0.0 <= r["ci_low"] <= r["p"] <= r["ci_high"] <= 1.0


def test_mean_curve_ci():
    rng = np.random.default_rng(0)
    curves = rng.random((5, 7))
    c = stats.mean_curve_ci(curves, reps=500)
    assert np.allclose(c["mean"], curves.mean(axis=0))
    assert np.all(c["ci_low"] <= c["mean"] + 1e-12) and np.all(c["mean"] <= c["ci_high"] + 1e-12)
    assert np.all(c["ci_low"] >= curves.min(axis=0) - 1e-12) and np.all(c["ci_high"] <= curves.max(axis=0) + 1e-12)
    flat = stats.mean_curve_ci(np.full((3, 4), 0.25), reps=200)
    assert np.allclose(flat["ci_low"], 0.25) and np.allclose(flat["ci_high"], 0.25)


def test_bad_shapes_are_errors():
    with pytest.raises(ValueError):
        stats.iqm_ci(np.zeros((0, 1)))
    with pytest.raises(ValueError):
        stats.probability_of_improvement(np.zeros((3, 2)), np.zeros((3, 1)))


# ---------------------------------------------------------------------------- against rliable itself
def test_iqm_ci_equals_rliable_called_directly():
    from rliable import library as rly, metrics
    rng = np.random.default_rng(1)
    scores = rng.random((5, 3))
    ours = stats.iqm_ci(scores, reps=1000, seed=7)
    import warnings
    np.random.seed(7)            # rliable 1.2 resamples with numpy's global RNG
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        point, ci = rly.get_interval_estimates({"m": scores}, lambda s: np.array([metrics.aggregate_iqm(s)]),
                                               reps=1000, random_state=np.random.RandomState(7))
    assert ours["iqm"] == pytest.approx(float(point["m"][0]))
    assert (ours["ci_low"], ours["ci_high"]) == pytest.approx((ci["m"][0, 0], ci["m"][1, 0]))
    assert ours["iqm"] == pytest.approx(float(metrics.aggregate_iqm(scores)))
    assert ours["n_runs"] == 5 and ours["n_tasks"] == 3
    # same seed, same interval (and numpy's global RNG is left as it was); another seed, another draw
    state = np.random.get_state()[1].copy()
    again = stats.iqm_ci(scores, reps=1000, seed=7)
    assert (again["ci_low"], again["ci_high"]) == (ours["ci_low"], ours["ci_high"])
    assert (np.random.get_state()[1] == state).all()
    other = stats.iqm_ci(scores, reps=1000, seed=8)
    assert other["iqm"] == ours["iqm"] and (other["ci_low"], other["ci_high"]) != (ours["ci_low"], ours["ci_high"])


def test_poi_equals_rliable_called_directly():
    from rliable import metrics
    rng = np.random.default_rng(2)
    x, y = rng.random((5, 2)), rng.random((4, 2))
    assert stats.probability_of_improvement(x, y, reps=300)["p"] == pytest.approx(
        float(metrics.probability_of_improvement(x, y)))


def _numpy_stratified_bootstrap_iqm(scores: np.ndarray, reps: int, seed: int) -> tuple[float, float]:
    """Independent implementation: resample runs with replacement within each task (column)."""
    from scipy.stats import trim_mean
    rng = np.random.default_rng(seed)
    runs, tasks = scores.shape
    idx = rng.integers(0, runs, size=(reps, runs, tasks))
    resampled = np.take_along_axis(scores[None].repeat(reps, 0), idx, axis=1)
    values = trim_mean(resampled.reshape(reps, -1), 0.25, axis=1)
    return tuple(np.percentile(values, [2.5, 97.5]))


def test_stratified_bootstrap_ci_matches_an_independent_implementation():
    rng = np.random.default_rng(3)
    scores = np.concatenate([rng.beta(2, 5, (10, 1)), rng.beta(5, 2, (10, 1))], axis=1)   # 2 unlike tasks
    ours = stats.iqm_ci(scores, reps=4000, seed=0)
    lo, hi = _numpy_stratified_bootstrap_iqm(scores, 4000, 1)
    width = hi - lo
    assert ours["ci_low"] == pytest.approx(lo, abs=0.1 * width)
    assert ours["ci_high"] == pytest.approx(hi, abs=0.1 * width)


# ---------------------------------------------------------------------------- the report on known data
def _synthetic_results(tmp: Path, finals: dict, epochs: int = 4) -> Path:
    """A results folder of experiment 2 (Slide only, 3 inits, 3 seeds) whose runs' success rises
    linearly to the given final values; pre-training runs evaluate Reach and Push."""
    runs = tasks_runs(["FetchReach", "FetchPush"], "FetchSlide", [], ["gargaml", "mtl", "scratch"], [1, 2, 3],
                      preset="fast", epochs=epochs)
    for spec in runs:
        spec.resolve()
    d = tmp / "results"
    d.mkdir()
    (d / "sweep.yaml").write_text(yaml.safe_dump({"experiment": "tasks", "name": "syn", "options": {},
                                                  "runs": [r.to_dict() for r in runs]}, sort_keys=False))
    for spec in runs:
        method = spec.curves[0].method
        final = finals[method][spec.seed - 1] if spec.role == "finetune" else 0.5
        _write_run(d / spec.name, [{"epoch": e, "task": spec.task or "FetchReach", "env_steps": 400 * e,
                                    "wall_time_s": e, "test_success": final * e / epochs}
                                   for e in range(1, epochs + 1)])
    return d


def _write_run(run_dir: Path, rows: list[dict]) -> None:
    """A finished run's metrics.csv (rows) and run.json in run_dir."""
    run_dir.mkdir()
    with open(run_dir / "metrics.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (run_dir / "run.json").write_text(json.dumps({"process_wall_time_s": 5.0, "train_wall_time_s": 4.0}))


def test_report_tables_figures_and_summary(tmp_path):
    from gargaml_learner.experiment.report import make_report
    finals = {"gargaml": [0.9, 1.0, 0.8], "mtl": [0.6, 0.7, 0.5], "scratch": [0.1, 0.0, 0.2]}
    d = _synthetic_results(tmp_path, finals)
    res, out, written = make_report(d, reps=300)
    names = {p.name for p in written}
    assert {"curves.csv", "stats.csv", "stats.json", "improvement.csv", "improvement.json", "runs.csv",
            "summary.md", "fig3.png", "fig3_iqm.png", "fig3_pretrain.png"} <= names
    assert len(res.finished) == len(res.specs) == 15
    rows = {(r["figure"], r["panel"], r["method"]): r for r in csv.DictReader(open(d / "stats.csv"))}
    for method, values in finals.items():
        r = rows[("fig3", "FetchSlide", method)]
        assert float(r["final_iqm"]) == pytest.approx(stats.iqm(values), abs=1e-5)
        # AUC of a ramp from 0 at 0 env steps to f at the last epoch: f / 2
        assert float(r["auc_iqm"]) == pytest.approx(stats.iqm(np.array(values) / 2), abs=1e-5)
        assert float(r["final_env_steps"]) == float(r["auc_env_steps"]) == 1600
        assert float(r["final_ci_low"]) <= float(r["final_iqm"]) <= float(r["final_ci_high"])
        assert int(r["n_runs"]) == 3
    # pre-training: one curve per training task of the run's eval tasks (here the first train task)
    assert ("fig3_pretrain", "FetchReach", "gargaml") in rows
    imp = {(r["panel"], r["metric"], r["x"], r["y"]): float(r["p"]) for r in csv.DictReader(open(d / "improvement.csv"))
           if r["figure"] == "fig3"}
    assert imp[("FetchSlide", "final", "gargaml", "mtl")] == pytest.approx(1.0)
    assert imp[("FetchSlide", "final", "gargaml", "scratch")] == pytest.approx(1.0)
    assert imp[("FetchSlide", "final", "mtl", "scratch")] == pytest.approx(1.0)
    curves = [r for r in csv.DictReader(open(d / "curves.csv")) if r["figure"] == "fig3"]
    assert len(curves) == 3 * stats.GRID_POINTS
    steps = np.array([float(r["env_steps"]) for r in curves if r["method"] == "gargaml"])
    assert steps == pytest.approx(np.linspace(0, 1600, stats.GRID_POINTS))
    ramp = [float(r["mean"]) for r in curves if r["method"] == "gargaml"]
    assert ramp == pytest.approx((0.9 * steps / 1600).tolist(), abs=1e-5)
    summary = (d / "summary.md").read_text()
    assert "P(from GARGAML > from SAC+HER MTL) = 1.00" in summary and "![fig3](fig3.png)" in summary
    import matplotlib.image as mpimg
    for png in ("fig3.png", "fig3_iqm.png"):
        img = mpimg.imread(d / png)
        assert img.shape[0] > 200 and img.shape[1] > 400 and img.std() > 0.05
    stats_json = json.loads((d / "stats.json").read_text())
    assert stats_json["reps"] == 300 and stats_json["ci"] == 0.95


def test_report_counts_unfinished_runs_as_pending(tmp_path):
    from gargaml_learner.experiment.report import Results
    d = _synthetic_results(tmp_path, {"gargaml": [1, 1, 1], "mtl": [1, 1, 1], "scratch": [1, 1, 1]})
    lines = (d / "finetune-Slide-scratch-s3" / "metrics.csv").read_text().splitlines()
    (d / "finetune-Slide-scratch-s3" / "metrics.csv").write_text("\n".join(lines[:-1]) + "\n")   # 3 of 4 epochs
    res = Results(d)
    assert [s.name for s in res.pending] == ["finetune-Slide-scratch-s3"]
    assert res.on_grid("fig3", "FetchSlide", "scratch").shape == (2, stats.GRID_POINTS)


# ---------------------------------------------------------------------------- the env-step axis
def _ramp(x):
    """Success after x env steps: 0 at 0, linear up to 1 at 2,400 env steps, then 1."""
    return np.minimum(1.0, np.asarray(x, np.float64) / 2400)


def _goals_results(tmp: Path, schedule: dict, seeds=(1, 2, 3)) -> Path:
    """An experiment-1 results folder on FetchReach, `schedule`: algo -> (env steps per epoch, epochs);
    every run's test success is _ramp of its env steps."""
    runs = goals_runs(["FetchReach"], list(schedule), list(seeds), preset="fast")
    for spec in runs:
        spec.planned_epochs = schedule[spec.algo][1]
    d = tmp / "results"
    d.mkdir()
    (d / "sweep.yaml").write_text(yaml.safe_dump({"experiment": "goals", "name": "steps", "options": {},
                                                  "runs": [r.to_dict() for r in runs]}, sort_keys=False))
    for spec in runs:
        per_epoch, epochs = schedule[spec.algo]
        _write_run(d / spec.name, [{"epoch": e, "env_steps": per_epoch * e, "test_success": float(_ramp(per_epoch * e))}
                                   for e in range(1, epochs + 1)])
    return d


def _column(path: Path, method: str, column: str) -> list[float]:
    return [float(r[column]) for r in csv.DictReader(open(path)) if r["method"] == method]


def test_runs_with_equal_success_per_env_step_have_equal_curves_and_auc(tmp_path):
    """GARGAML's epochs hold twice SAC+HER's env steps: at equal success per env step their curves
    and AUCs are equal (per epoch, SAC+HER's would be lower: 0.6875 against 0.75)."""
    from gargaml_learner.experiment.report import make_report
    d = _goals_results(tmp_path, {"sac_her": (400, 8), "gargaml": (800, 4)})
    make_report(d, reps=200, plots=False)
    auc = {m: _column(d / "stats.csv", m, "auc_iqm")[0] for m in ("sac_her", "gargaml")}
    # the area under the ramp over [0, 3200] env steps: (1200 + 800) / 3200
    assert auc["sac_her"] == pytest.approx(auc["gargaml"], abs=1e-9) and auc["gargaml"] == pytest.approx(0.625)
    assert _column(d / "curves.csv", "sac_her", "mean") == pytest.approx(_column(d / "curves.csv", "gargaml", "mean"))
    steps = _column(d / "curves.csv", "sac_her", "env_steps")
    assert _column(d / "curves.csv", "sac_her", "mean") == pytest.approx(_ramp(steps).tolist(), abs=1e-5)


def test_env_step_grid_ends_at_the_shortest_run(tmp_path):
    from gargaml_learner.experiment.report import make_report
    d = _goals_results(tmp_path, {"sac_her": (400, 8), "gargaml": (800, 6)})     # 3,200 and 4,800 env steps
    make_report(d, reps=200, plots=False)
    for method, final_steps in (("sac_her", 3200), ("gargaml", 4800)):
        steps = _column(d / "curves.csv", method, "env_steps")
        assert steps[0] == 0 and max(steps) == 3200
        assert _column(d / "stats.csv", method, "auc_env_steps") == [3200]
        assert _column(d / "stats.csv", method, "final_env_steps") == [final_steps]
        assert _column(d / "stats.csv", method, "final_iqm") == [1.0]               # the last epoch's
        assert _column(d / "stats.csv", method, "auc_iqm") == pytest.approx([0.625])
    runs = {r["run"]: r for r in csv.DictReader(open(d / "runs.csv"))}
    assert runs["gargaml-Reach-s1"]["env_steps"] == "4800"
    assert float(runs["gargaml-Reach-s1"]["auc_test_success"]) == pytest.approx(0.625)


def test_figure_plots_success_against_env_steps(tmp_path, monkeypatch):
    from matplotlib.axes import Axes

    from gargaml_learner.experiment import plots
    from gargaml_learner.experiment.report import Results, compute
    res = Results(_goals_results(tmp_path, {"sac_her": (400, 8), "gargaml": (800, 6)}))
    drawn, xlabels = [], []
    plot, set_xlabel = Axes.plot, Axes.set_xlabel

    def spy_plot(ax, x, y, *args, **kwargs):
        drawn.append((np.asarray(x, np.float64), np.asarray(y, np.float64)))
        return plot(ax, x, y, *args, **kwargs)

    def spy_xlabel(ax, label, *args, **kwargs):
        xlabels.append(label)
        return set_xlabel(ax, label, *args, **kwargs)
    monkeypatch.setattr(Axes, "plot", spy_plot)
    monkeypatch.setattr(Axes, "set_xlabel", spy_xlabel)
    plots.draw_curves(res, compute(res, reps=200), "fig2", tmp_path / "fig2.png")
    assert len(drawn) == 2 and xlabels == ["env steps"]
    for x, y in drawn:              # each method's mean on the panel's grid, in %
        assert x == pytest.approx(np.linspace(0, 3200, stats.GRID_POINTS))
        assert y == pytest.approx(100 * _ramp(x), abs=1e-6)


def test_plot_command_redraws_from_the_results_folder(tmp_path):
    d = _synthetic_results(tmp_path, {"gargaml": [1, 1, 0], "mtl": [1, 0, 0], "scratch": [0, 0, 0]})
    r = subprocess.run([sys.executable, "-m", "gargaml_learner.cli", "experiment", "plot", str(d), "--reps", "200"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (d / "fig3.png").stat().st_size > 10_000 and "15/15 runs finished" in r.stdout
    bad = subprocess.run([sys.executable, "-m", "gargaml_learner.cli", "experiment", "plot", str(tmp_path / "nope")],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "not a sweep results folder" in bad.stderr and "Traceback" not in bad.stderr


def test_stats_report_plots_and_compare_import_neither_ros_nor_torch():
    code = ("import sys, gargaml_learner.experiment.stats, gargaml_learner.experiment.report, "
            "gargaml_learner.experiment.plots, gargaml_learner.experiment.compare; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'gargaml_msgs', 'torch', 'mujoco')]; "
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


# ---------------------------------------------------------------------------- specs
def test_specs_resolve_the_presets_per_task_epochs():
    runs = {r.name: r.resolve() for r in goals_runs(["FetchReach", "FetchPush"], ["sac_her", "gargaml"], [1],
                                                    preset="budget")}
    assert runs["sac_her-Reach-s1"].planned_epochs == 10          # budget per_task FetchReach
    assert runs["sac_her-Push-s1"].planned_epochs == 130           # budget per_task FetchPush
    assert runs["gargaml-Push-s1"].planned_epochs == 65            # ... and its gargaml section
    assert runs["gargaml-Push-s1"].train_args()[:4] == ["--algo", "gargaml", "--preset", "budget"]
    assert "--tasks" in runs["gargaml-Push-s1"].train_args() and "--task" not in runs["gargaml-Push-s1"].train_args()
    exp2 = {r.name: r.resolve() for r in tasks_runs(["FetchReach", "FetchPush", "FetchPickAndPlace"], "FetchSlide",
                                                    ["FetchPush"], ["gargaml", "mtl", "scratch"], [1],
                                                    preset="budget", finetune_epochs=7)}
    assert exp2["finetune-Slide-from-mtl-s1"].init_from == "pretrain-mtl-s1"
    assert exp2["finetune-Slide-scratch-s1"].init_from is None
    assert exp2["finetune-Push-from-gargaml-s1"].planned_epochs == 7
    # multitask pre-training evaluates every training task: one curve per task
    assert [c.panel for c in exp2["pretrain-gargaml-s1"].curves] == ["FetchReach", "FetchPush", "FetchPickAndPlace"]
    assert exp2["pretrain-mtl-s1"].planned_epochs == 300 and exp2["pretrain-gargaml-s1"].planned_epochs == 50


def test_pretrain_epochs_per_algorithm():
    """`--pretrain-epochs mtl=30 gargaml=5`: equal env steps need different epoch counts."""
    import argparse

    from gargaml_learner.experiment.cli import _epochs_spec, _pretrain_epochs
    per = _pretrain_epochs([_epochs_spec("mtl=30"), _epochs_spec("gargaml=5")])
    assert per == {"mtl": 30, "gargaml": 5}
    assert _pretrain_epochs([_epochs_spec("12")]) == 12
    for bad in ("sac_her=3", "mtl=x", "0"):
        with pytest.raises(argparse.ArgumentTypeError):
            _epochs_spec(bad)
    runs = {r.name: r.resolve() for r in tasks_runs(["FetchReach", "FetchPush"], "FetchSlide", [], ["gargaml", "mtl"],
                                                    [1], preset="budget", pretrain_epochs=per, finetune_epochs=4)}
    assert runs["pretrain-mtl-s1"].planned_epochs == 30 and runs["pretrain-gargaml-s1"].planned_epochs == 5
    assert runs["finetune-Slide-from-mtl-s1"].planned_epochs == 4


# ---------------------------------------------------------------------------- TensorBoard
def _scalars(run_dir: Path, tag: str) -> dict[int, float]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    acc = EventAccumulator(str(run_dir))
    acc.Reload()
    return {e.step: e.value for e in acc.Scalars(tag)}


def test_tensorboard_events_follow_metrics_csv_and_resume(tmp_path):
    pytest.importorskip("tensorboard")
    from gargaml_learner.tensorboard import MetricsToTensorBoard
    header = "epoch,task,env_steps,test_success,critic_loss,test_success_FetchPush,meta_loss\n"
    (tmp_path / "metrics.csv").write_text(header + "1,FetchReach,400,0.25,0.5,0.0,\n2,FetchReach,800,0.5,0.4,0.1,\n")
    tb = MetricsToTensorBoard(tmp_path)
    assert tb.update() == 2 and tb.update() == 0
    # the run goes on, then is killed in epoch 4 and resumed from its epoch-3 checkpoint:
    # metrics.csv is rewritten to 3 rows and epoch 4 comes again with other values
    with open(tmp_path / "metrics.csv", "a") as f:
        f.write("3,FetchReach,1200,0.75,0.3,0.2,\n4,FetchReach,1600,0.8,0.2,0.3,\n")
    assert tb.update() == 2
    tb.close()
    (tmp_path / "metrics.csv").write_text(header + "1,FetchReach,400,0.25,0.5,0.0,\n2,FetchReach,800,0.5,0.4,0.1,\n"
                                          "3,FetchReach,1200,0.75,0.3,0.2,\n")
    resumed = MetricsToTensorBoard(tmp_path)          # a new process (the rerun sweep)
    assert resumed.update() == 0
    with open(tmp_path / "metrics.csv", "a") as f:
        f.write("4,FetchReach,1600,1.0,0.1,0.4,\n")
    assert resumed.update() == 1
    resumed.close()
    # one step per epoch, at its env steps; the epoch is a scalar of its own
    test = _scalars(tmp_path, "success/test")
    assert test == pytest.approx({400: 0.25, 800: 0.5, 1200: 0.75, 1600: 1.0})
    assert _scalars(tmp_path, "progress/epoch") == pytest.approx({400: 1, 800: 2, 1200: 3, 1600: 4})
    assert _scalars(tmp_path, "success/test_FetchPush")[1600] == pytest.approx(0.4)
    assert _scalars(tmp_path, "loss/critic")[400] == pytest.approx(0.5)
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    acc = EventAccumulator(str(tmp_path))
    acc.Reload()
    assert "loss/meta" not in acc.Tags()["scalars"]          # empty column: no scalar

"""A sweep's results folder -> tables, statistics, figures and a summary (no ROS, no torch).

Reads `results/<sweep>/sweep.yaml` and each finished run's `<run>/metrics.csv`
(and `run.json`), and writes next to them:

    curves.csv                 figure, panel, method, env_steps, n_runs, mean, ci_low, ci_high: per panel
                               on one env-step grid shared by its methods (stats.env_step_grid)
    stats.csv, stats.json      per figure / panel (task, or `all`) / method: final success and AUC
                               (over the panel's env-step grid, up to `auc_env_steps`), IQM with 95%
                               stratified-bootstrap CI, the mean, and the runs' mean final env steps
    improvement.csv, .json     probability of improvement between the methods of each panel
    runs.csv                   every run: labels, epochs, final env steps, final success, AUC, wall times,
                               the sweep and run it was reused from (reuse.py)
    <figure>.png               success against training env steps: mean and 95% CI band per method,
                               one panel per task
    <figure>_iqm.png           IQM of final success and AUC with their CIs
    summary.md                 the tables above in Markdown

`gargaml experiment plot results/<sweep>` runs this again from the committed files.
"""
from __future__ import annotations

import csv
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from . import stats
from ..metrics_csv import read_metrics
from .spec import FIGURES, RunSpec, figure_method_label, short
from .sweep import DEFINITION, completed_epochs, load_yaml

TASK_ORDER = ("FetchReach", "FetchPush", "FetchPickAndPlace", "FetchSlide")
METHOD_ORDER = ("gargaml", "mtl", "sac_her", "scratch")


def in_order(values, order):
    """`values` sorted by their place in `order`; those not in it after, alphabetically."""
    return sorted(values, key=lambda v: (order.index(v) if v in order else len(order), v))


class Results:
    """The finished runs of a results folder, grouped into curves per (figure, panel, method).

    groups[(figure, panel, method)]: "runs" [runs] names, "steps" and "curves" [runs] lists of
    [epochs_i] env steps and success (a run whose column or env steps miss a value is left out).
    """

    def __init__(self, results_dir: str | Path) -> None:
        self.dir = Path(results_dir)
        self.definition = load_yaml(self.dir / DEFINITION)
        if not self.definition:
            raise FileNotFoundError(f"{self.dir / DEFINITION}: not a sweep results folder (no {DEFINITION})")
        self.specs = [RunSpec.from_dict(d) for d in self.definition.get("runs", [])]
        self.finished = [s for s in self.specs
                         if completed_epochs(self.dir / s.name / "metrics.csv") >= max(1, s.planned_epochs)]
        self.pending = [s for s in self.specs if s not in self.finished]
        self.groups: dict[tuple, dict] = defaultdict(lambda: {"runs": [], "steps": [], "curves": []})
        for spec in self.finished:
            rows = read_metrics(self.dir / spec.name / "metrics.csv")[:spec.planned_epochs]
            steps = [_num(r.get("env_steps")) for r in rows]
            for curve in spec.curves:
                values = [_num(r.get(curve.column)) for r in rows]
                if not values or None in values or None in steps:
                    continue
                g = self.groups[(curve.figure, curve.panel, curve.method)]
                g["runs"].append(spec.name)
                g["steps"].append(steps)
                g["curves"].append(values)

    def figures(self) -> list[str]:
        return in_order({k[0] for k in self.groups}, list(FIGURES))

    def panels(self, figure: str) -> list[str]:
        return in_order({k[1] for k in self.groups if k[0] == figure}, TASK_ORDER)

    def methods(self, figure: str, panel: str | None = None) -> list[str]:
        return in_order({k[2] for k in self.groups if k[0] == figure and (panel is None or k[1] == panel)},
                      METHOD_ORDER)

    def grid(self, figure: str, panel: str) -> np.ndarray:
        """[stats.GRID_POINTS] env steps shared by every method of the panel, up to its shortest run."""
        return stats.env_step_grid([s[-1] for (f, p, _), g in self.groups.items() if (f, p) == (figure, panel)
                                    for s in g["steps"]])

    def on_grid(self, figure: str, panel: str, method: str) -> np.ndarray:
        """[runs x stats.GRID_POINTS]: the method's runs' success interpolated onto the panel's grid."""
        g = self.groups[(figure, panel, method)]
        return stats.interpolate_curves(g["steps"], g["curves"], self.grid(figure, panel))

    def label(self, figure: str, method: str) -> str:
        """How tables and figures name a method of a figure."""
        return figure_method_label(figure, method)

    def run_path(self, name: str) -> Path:
        """The folder of a run's committed metrics.csv and run.json."""
        return self.dir / name

    def run_info(self, name: str) -> dict:
        try:
            return json.loads((self.run_path(name) / "run.json").read_text())
        except (OSError, ValueError):
            return {}


def _num(text):
    try:
        v = float(text)
    except (TypeError, ValueError):
        return None
    return v if np.isfinite(v) else None


# ---------------------------------------------------------------------------- computation
def compute(res: Results, reps: int = stats.DEFAULT_REPS, seed: int = 0) -> dict:
    """The tables of a results folder: curves, stats, improvement and runs (lists of row dicts)."""
    curves, table, improvement, run_auc = [], [], [], {}
    for figure in res.figures():
        per_method_final: dict[str, list] = defaultdict(list)
        per_method_auc: dict[str, list] = defaultdict(list)
        for panel in res.panels(figure):
            grid = res.grid(figure, panel)
            finals, aucs = {}, {}
            for method in res.methods(figure, panel):
                g = res.groups[(figure, panel, method)]
                m = res.on_grid(figure, panel, method)
                c = stats.mean_curve_ci(m, reps, seed)
                for i, x in enumerate(grid):
                    curves.append({"figure": figure, "panel": panel, "method": method, "env_steps": float(x),
                                   "n_runs": c["n_runs"], "mean": float(c["mean"][i]),
                                   "ci_low": float(c["ci_low"][i]), "ci_high": float(c["ci_high"][i])})
                finals[method], aucs[method] = stats.final_success(g["curves"]), stats.area_under_curve(m, grid)
                per_method_final[method].append(finals[method])
                per_method_auc[method].append(aucs[method])
                run_auc.update({(figure, panel, method, run): float(a) for run, a in zip(g["runs"], aucs[method])})
                info = {"epochs": min(map(len, g["curves"])),
                        "final_env_steps": float(np.mean([s[-1] for s in g["steps"]])),
                        "auc_env_steps": float(grid[-1])}
                table.append(_row(figure, panel, method, info, finals[method], aucs[method], reps, seed, g["runs"]))
            methods = res.methods(figure, panel)
            for i, a in enumerate(methods):
                for b in methods[i + 1:]:
                    for metric, scores in (("final", finals), ("auc", aucs)):
                        p = stats.probability_of_improvement(scores[a], scores[b], reps, seed)
                        improvement.append({"figure": figure, "panel": panel, "metric": metric, "x": a, "y": b,
                                            **p})
        if len(res.panels(figure)) > 1:       # aggregate over tasks: bootstrap stratified by task
            for method in res.methods(figure):
                finals, aucs = per_method_final[method], per_method_auc[method]
                n = min(len(f) for f in finals)
                if len(finals) < len(res.panels(figure)) or n == 0:
                    continue
                final = np.stack([f[:n] for f in finals], axis=1)
                auc = np.stack([a[:n] for a in aucs], axis=1)
                # the panels' grids differ: no single epoch count or env-step range
                info = {"epochs": None, "final_env_steps": None, "auc_env_steps": None}
                table.append(_row(figure, "all", method, info, final, auc, reps, seed, []))
    return {"curves": curves, "stats": table, "improvement": improvement, "runs": _runs_table(res, run_auc)}


def _row(figure, panel, method, info, final, auc, reps, seed, runs) -> dict:
    """A stats row: `info` (epochs, final_env_steps, auc_env_steps), then IQMs of final [runs (x tasks)]
    and auc [runs (x tasks)] with their CIs."""
    f, a = stats.iqm_ci(final, reps, seed), stats.iqm_ci(auc, reps, seed)
    return {"figure": figure, "panel": panel, "method": method, "n_runs": f["n_runs"], "n_tasks": f["n_tasks"],
            **info,
            "final_iqm": f["iqm"], "final_ci_low": f["ci_low"], "final_ci_high": f["ci_high"], "final_mean": f["mean"],
            "auc_iqm": a["iqm"], "auc_ci_low": a["ci_low"], "auc_ci_high": a["ci_high"], "auc_mean": a["mean"],
            "runs": " ".join(runs)}


def _runs_table(res: Results, run_auc: dict) -> list[dict]:
    """One row per run; its AUC (`run_auc[(figure, panel, method, run)]`) is that of its first curve
    (a single-task run's test success) on that panel's env-step grid."""
    out = []
    for spec in res.specs:
        rows = read_metrics(res.run_path(spec.name) / "metrics.csv")
        info = res.run_info(spec.name)
        finished = spec in res.finished
        test = [_num(r.get("test_success")) for r in rows[:spec.planned_epochs]]
        first = spec.curves[0] if spec.curves else None
        out.append({"run": spec.name, "role": spec.role, "algo": spec.algo, "seed": spec.seed,
                    "task": spec.task or "+".join(short(t) for t in spec.tasks or []),
                    "init_from": spec.init_from or "", "status": "finished" if finished else "pending",
                    "epochs": len(rows), "planned_epochs": spec.planned_epochs,
                    "env_steps": int(_num(rows[-1].get("env_steps")) or 0) if rows else 0,
                    "final_test_success": test[-1] if finished and test and test[-1] is not None else None,
                    "auc_test_success": first and run_auc.get((first.figure, first.panel, first.method, spec.name)),
                    "train_wall_time_s": info.get("train_wall_time_s"),
                    "process_wall_time_s": info.get("process_wall_time_s"),
                    # a run of another sweep copied as the same run (reuse.py): its wall times are that run's
                    "reused_from": info.get("reused_from") or ""})
    return out


# ---------------------------------------------------------------------------- writing
def write(res: Results, out: dict) -> list[Path]:
    d = res.dir
    written = []
    for name, rows in (("curves", out["curves"]), ("stats", out["stats"]), ("improvement", out["improvement"]),
                       ("runs", out["runs"])):
        path = d / f"{name}.csv"
        _write_csv(path, rows)
        written.append(path)
    for name in ("stats", "improvement"):
        path = d / f"{name}.json"
        path.write_text(json.dumps({"sweep": res.definition.get("name"), "reps": out.get("reps"),
                                    "ci": stats.CI_SIZE, name: out[name]}, indent=1))
        written.append(path)
    path = d / "summary.md"
    path.write_text(summary_markdown(res, out))
    written.append(path)
    return written


def _write_csv(path: Path, rows: list[dict]) -> None:
    keys = list(dict.fromkeys(k for r in rows for k in r)) or ["empty"]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: _fmt(v) for k, v in r.items()})


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.6g}"
    return "" if v is None else v


def _pct(v) -> str:
    return "-" if v is None else f"{100 * v:.1f}"


def summary_markdown(res: Results, out: dict) -> str:
    name = res.definition.get("name", res.dir.name)
    opts = res.definition.get("options", {})
    lines = [f"# Sweep `{name}` ({res.definition.get('experiment')})", ""]
    if opts.get("command"):
        lines += ["```", opts["command"], "```", ""]
    lines += [f"{len(res.finished)} of {len(res.specs)} runs finished"
              + (f"; pending: {', '.join(s.name for s in res.pending)}" if res.pending else "") + ".",
              f"IQM and 95% CIs: rliable, stratified bootstrap, {out.get('reps')} resamples. Final = success at "
              "the last epoch (after `final env steps`); AUC = area under the success curve against training env "
              "steps from 0 to `AUC env steps` (the panel's shortest run; linear interpolation between epochs, "
              "success 0 at 0 env steps), divided by that range. Success in %.", ""]
    for figure in res.figures():
        lines += [f"## {FIGURES.get(figure, figure)}", "", f"![{figure}]({figure}.png)", "",
                  "| task | method | runs | epochs | final env steps | AUC env steps | final IQM [95% CI] | final mean "
                  "| AUC IQM [95% CI] | AUC mean |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for r in [r for r in out["stats"] if r["figure"] == figure]:
            lines.append(f"| {r['panel']} | {res.label(figure, r['method'])} | {r['n_runs']} | "
                         f"{r['epochs'] or '-'} | {_steps(r['final_env_steps'])} | {_steps(r['auc_env_steps'])} | "
                         f"{_pct(r['final_iqm'])} [{_pct(r['final_ci_low'])}, "
                         f"{_pct(r['final_ci_high'])}] | {_pct(r['final_mean'])} | {_pct(r['auc_iqm'])} "
                         f"[{_pct(r['auc_ci_low'])}, {_pct(r['auc_ci_high'])}] | {_pct(r['auc_mean'])} |")
        imp = [r for r in out["improvement"] if r["figure"] == figure]
        if imp:
            lines += ["", "| task | metric | P(X > Y) | [95% CI] |", "|---|---|---|---|"]
            for r in imp:
                lines.append(f"| {r['panel']} | {r['metric']} | P({res.label(figure, r['x'])} > "
                             f"{res.label(figure, r['y'])}) = {r['p']:.2f} | "
                             f"[{r['ci_low']:.2f}, {r['ci_high']:.2f}] |")
        lines.append("")
    lines += ["## Runs", "", "| run | status | epochs | final env steps | final | AUC | train s | process s |",
              "|---|---|---|---|---|---|---|---|"]
    for r in out["runs"]:
        status = f"{r['status']} (reused: {r['reused_from']})" if r["reused_from"] else r["status"]
        lines.append(f"| {r['run']} | {status} | {r['epochs']}/{r['planned_epochs']} | {r['env_steps']} | "
                     f"{_pct(r['final_test_success'])} | {_pct(r['auc_test_success'])} | "
                     f"{_secs(r['train_wall_time_s'])} | {_secs(r['process_wall_time_s'])} |")
    return "\n".join(lines) + "\n"


def _secs(v) -> str:
    return "-" if v is None else f"{v:.0f}"


def _steps(v) -> str:
    return "-" if v is None else f"{v:,.0f}"


def make_report(results_dir: str | Path, reps: int = stats.DEFAULT_REPS, seed: int = 0,
                plots: bool = True) -> tuple[Results, dict, list[Path]]:
    """Compute, write and draw everything for a results folder; returns what was written."""
    res = Results(results_dir)
    out = compute(res, reps, seed)
    out["reps"] = reps
    written = write(res, out)
    if plots:
        from .plots import draw_all
        written += draw_all(res, out)
    return res, out, written

"""`gargaml experiment evaluate results/<sweep>`: the final-success table from the committed policies.

Every finished run of the results folder with a committed ``<run>/policy.pt`` (the actor and the
normaliser, copied there as the run lands) is restored in-process and its deterministic policy
runs ``episodes`` fresh episodes of each of its curves' tasks on its evaluation split (zone D),
goals drawn from ``seed`` (by default :data:`~gargaml_learner.core.trainer.FRESH_EVAL_SEED`, a seed
no per-epoch evaluation uses). Only these two files of the results folder are written, so anyone
can recompute the tables of docs/results.md from the repository:

    final_eval.csv               figure, panel, method, run, seed, epoch, env_steps, episodes, eval_seed, success
    final_eval_improvement.json  {"reps", "ci", "improvement": [{figure, panel, metric: "final_eval", x, y,
                                 p, ci_low, ci_high, n_x, n_y}]}: P(X > Y) on those successes, for every
                                 two methods of a panel (X the one listed first in report.METHOD_ORDER)
    (printed)                    both, as Markdown tables: per figure, panel and method every seed's
                                 success, the median and the IQM with its 95% stratified-bootstrap CI
"""
from __future__ import annotations

import csv
import io
import json
import statistics
from collections import defaultdict
from pathlib import Path

from ..files import write_atomic
from . import stats
from .report import METHOD_ORDER, Results, in_order
from .spec import figure_method_label, short

POLICY_FILE = "policy.pt"
IMPROVEMENT_FILE = "final_eval_improvement.json"
COLUMNS = ("figure", "panel", "method", "run", "seed", "epoch", "env_steps", "episodes", "eval_seed", "success")


def evaluate_runs(results: Results, episodes: int, seed: int, log=print) -> tuple[list[dict], list[str]]:
    """One row per finished run and curve (see COLUMNS); and the finished runs with no policy."""
    from ..envs import from_policy
    rows, missing = [], []
    for spec in results.finished:
        path = results.dir / spec.name / POLICY_FILE
        if not path.is_file():
            missing.append(spec.name)
            continue
        trainer = from_policy(path)
        for curve in spec.curves:
            task = curve.panel or trainer.cfg.evaluation_task
            success = trainer.evaluate(task=task, episodes=episodes, seed=seed)
            rows.append({"figure": curve.figure, "panel": task, "method": curve.method, "run": spec.name,
                         "seed": spec.seed, "epoch": trainer.epoch, "env_steps": trainer.env_steps,
                         "episodes": episodes, "eval_seed": seed, "success": round(success, 4)})
            log(f"[evaluate] {spec.name}: {short(task)} {success:.2f} on {episodes} fresh "
                f"{trainer.cfg.eval_goal_split}-split episodes (epoch {trainer.epoch}, {trainer.env_steps} env steps)")
        trainer.env.close()
    return rows, missing


def summary_table(rows: list[dict], reps: int, label=figure_method_label) -> str:
    """Markdown: one line per (figure, panel, method) with each seed's success, median, IQM [CI];
    label(figure, method) names the method."""
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        groups[(r["figure"], r["panel"], r["method"])].append(r)
    lines = ["| figure | task | method | env steps | success per seed | median | IQM [95% CI] |",
             "|---|---|---|---|---|---|---|"]
    for (figure, panel, method), group in groups.items():
        group = sorted(group, key=lambda r: r["seed"])
        values = [r["success"] for r in group]
        ci = stats.iqm_ci(values, reps=reps)
        median = statistics.median(values)
        steps = sorted({r["env_steps"] for r in group})
        span = str(steps[0]) if len(steps) == 1 else f"{steps[0]}-{steps[-1]}"
        per_seed = ", ".join(f"s{r['seed']} {r['success']:.2f}" for r in group)
        lines.append(f"| {figure} | {short(panel)} | {label(figure, method)} | {span} | {per_seed} | "
                     f"{median:.2f} | {ci['iqm']:.2f} [{ci['ci_low']:.2f}, {ci['ci_high']:.2f}] |")
    return "\n".join(lines)


def final_eval_improvement(rows: list[dict], reps: int, order=METHOD_ORDER) -> list[dict]:
    """P(X > Y) with its CI on the final success of `rows`, for every two methods of a panel; X is the
    method first in `order` (unknown names after the known ones; None keeps the order of `rows`)."""
    by: dict[tuple, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        by[(r["figure"], r["panel"])][r["method"]].append(float(r["success"]))
    out = []
    for (figure, panel), methods in by.items():
        names = list(methods) if order is None else in_order(methods, order)
        for i, x in enumerate(names):
            for y in names[i + 1:]:
                p = stats.probability_of_improvement(methods[x], methods[y], reps)
                out.append({"figure": figure, "panel": panel, "metric": "final_eval", "x": x, "y": y, **p})
    return out


def improvement_table(improvement: list[dict], label=figure_method_label) -> str:
    """Markdown: one line per pair of `final_eval_improvement`; label(figure, method) names the method."""
    lines = ["| figure | task | P(X > Y) on the final success | [95% CI] |", "|---|---|---|---|"]
    for r in improvement:
        lines.append(f"| {r['figure']} | {short(r['panel'])} | P({label(r['figure'], r['x'])} > "
                     f"{label(r['figure'], r['y'])}) = {r['p']:.2f} | [{r['ci_low']:.2f}, {r['ci_high']:.2f}] |")
    return "\n".join(lines)


def write_improvement(path: Path, improvement: list[dict], reps: int) -> None:
    write_atomic(path, json.dumps({"reps": reps, "ci": stats.CI_SIZE, "improvement": improvement}, indent=1) + "\n")


def write_csv(path: Path, rows: list[dict]) -> None:
    out = io.StringIO()
    w = csv.DictWriter(out, COLUMNS)
    w.writeheader()
    w.writerows(rows)
    write_atomic(path, out.getvalue())


def register(sub) -> None:
    """`gargaml experiment evaluate` on the experiment command's subparsers."""
    from ..core.trainer import FRESH_EVAL_SEED
    e = sub.add_parser("evaluate", help="the final-success table of a sweep from its committed policies, on fresh "
                                        "test-zone episodes")
    e.add_argument("dir", help="results/<sweep>")
    e.add_argument("--episodes", type=int, default=100, help="fresh episodes per run and task")
    e.add_argument("--seed", type=int, default=FRESH_EVAL_SEED, help="goal seed of the fresh episodes")
    e.add_argument("--reps", type=int, default=2000, help="bootstrap resamples of the IQM's CI")
    e.set_defaults(func=cmd_evaluate)


def cmd_evaluate(args) -> int:
    import sys
    if args.episodes < 1 or args.reps < 1:
        print("error: --episodes and --reps must be >= 1", file=sys.stderr)
        return 2
    try:
        results = Results(args.dir)
    except FileNotFoundError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    rows, missing = evaluate_runs(results, args.episodes, args.seed)
    if missing:
        print(f"[evaluate] no {POLICY_FILE} for {len(missing)} finished run(s) (they predate committed policies): "
              f"{', '.join(missing)}")
    if not rows:
        print(f"error: no finished run of {results.dir} has a {POLICY_FILE}", file=sys.stderr)
        return 2
    improvement = final_eval_improvement(rows, args.reps)
    write_csv(results.dir / "final_eval.csv", rows)
    write_improvement(results.dir / IMPROVEMENT_FILE, improvement, args.reps)
    print(f"\nFinal success on {args.episodes} fresh evaluation-split episodes per run and task (goal seed "
          f"{args.seed}; {results.dir / 'final_eval.csv'}):\n")
    print(summary_table(rows, args.reps))
    if improvement:
        print(f"\nProbability of improvement on that final success ({results.dir / IMPROVEMENT_FILE}):\n")
        print(improvement_table(improvement))
    return 0

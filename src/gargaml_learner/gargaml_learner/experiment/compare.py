"""Sweeps side by side: `gargaml experiment compare results/<a> results/<b> ... --out results/<name>`.

An ablation runs each configuration as its own sweep (the same tasks, seeds and pinned code, one
`--set` apart: docs/results.md, "The meta-step ablation"). Each source folder's finished runs
become one arm, named after its sweep, and the report is `report.compute`'s on their union: per
panel one env-step grid shared by every arm (so arms compare at equal env steps), IQM [95% CI] of
final success and AUC, the probability of improvement between every two arms, and the figures.
Where every source has a `final_eval.csv` (`gargaml experiment evaluate`), the 100-episode
final-success table and its probabilities of improvement come too. Nothing is trained or
evaluated: like `plot`, it reads only committed files. Written into `--out`:

    compare.yaml               the sources: folder, sweep, pinned code commit, command, runs finished
    curves.csv, stats.csv/json, improvement.csv/json, runs.csv, <figure>.png, <figure>_iqm.png
                               as `plot` writes them, the method column naming the arm
    final_eval.csv             the sources' final_eval.csv rows, the method column naming the arm
    summary.md                 the sources, the seeds and env steps per arm, then the tables
"""
from __future__ import annotations

import csv
import dataclasses
from collections import defaultdict
from pathlib import Path

import yaml

from . import stats
from .evaluate import (IMPROVEMENT_FILE, final_eval_improvement, improvement_table, summary_table, write_csv,
                       write_improvement)
from .report import Results, compute, summary_markdown, write
from .spec import figure_method_label, short

DEFINITION = "compare.yaml"


class CompareError(ValueError):
    """Sources that cannot be compared (too few, the same folder twice, nothing finished)."""


class Comparison(Results):
    """The union of several results folders' finished runs, each folder one arm.

    groups[(figure, panel, arm)] as in Results, where `arm` is the source's label, followed by the
    method's label where a source has more than one method in a panel ("<label>: <method>").
    Runs are named "<label>/<run>".
    """

    def __init__(self, sources: list[str | Path], out: str | Path, labels: list[str] | None = None) -> None:
        self.sources = [Results(s) for s in sources]
        if len(self.sources) < 2:
            raise CompareError("compare needs at least two results folders")
        dirs = [s.dir.resolve() for s in self.sources]
        if len(set(dirs)) < len(dirs):
            raise CompareError("the same results folder is given twice")
        self.labels = list(labels) if labels else [s.definition.get("name") or s.dir.name for s in self.sources]
        if len(self.labels) != len(self.sources):
            raise CompareError(f"{len(self.labels)} labels for {len(self.sources)} results folders")
        if len(set(self.labels)) < len(self.labels):
            raise CompareError(f"two sources have the same label {self.labels}: give --labels")
        self.dir = Path(out)
        self.definition = {"experiment": "compare", "name": self.dir.name, "options": {}}
        self.groups = defaultdict(lambda: {"runs": [], "steps": [], "curves": []})
        self.specs, self.finished, self.pending, self._paths = [], [], [], {}
        for label, src in zip(self.labels, self.sources):
            # in the source's own order (its methods by report.METHOD_ORDER): methods() keeps this order
            for figure, panel, method in [(f, p, m) for f in src.figures() for p in src.panels(f)
                                          for m in src.methods(f, p)]:
                g, arm = src.groups[(figure, panel, method)], self.arm(label, src, figure, panel, method)
                self.groups[(figure, panel, arm)] = {"runs": [f"{label}/{r}" for r in g["runs"]],
                                                     "steps": g["steps"], "curves": g["curves"]}
            for spec in src.specs:
                renamed = dataclasses.replace(spec, name=f"{label}/{spec.name}", curves=[
                    dataclasses.replace(c, method=self.arm(label, src, c.figure, c.panel, c.method))
                    for c in spec.curves])
                self._paths[renamed.name] = src.dir / spec.name
                self.specs.append(renamed)
                (self.finished if spec in src.finished else self.pending).append(renamed)
        if not self.groups:
            raise CompareError("no source has a finished run")

    def arm(self, label: str, src: Results, figure: str, panel: str, method: str) -> str:
        """The arm's name of a source's (figure, panel, method): its label, and the method where needed."""
        if len(src.methods(figure, panel)) > 1:
            return f"{label}: {figure_method_label(figure, method)}"
        return label

    def methods(self, figure: str, panel: str | None = None) -> list[str]:
        """The arms in the sources' order (labels, not methods: report.METHOD_ORDER does not apply), so
        improvement.csv and final_eval_improvement.json give each pair the same way round."""
        return list(dict.fromkeys(arm for (f, p, arm) in self.groups if f == figure and panel in (None, p)))

    def label(self, figure: str, method: str) -> str:
        return method  # already the arm's name

    def run_path(self, name: str) -> Path:
        return self._paths[name]

    def sources_table(self) -> list[dict]:
        """One row per source: its label, folder, sweep, pinned code, command, runs finished of planned."""
        return [{"label": label, "dir": str(src.dir), "sweep": src.definition.get("name"),
                 "code_commit": src.definition.get("code_commit"),
                 "command": (src.definition.get("options") or {}).get("command"),
                 "finished": len(src.finished), "runs": len(src.specs)}
                for label, src in zip(self.labels, self.sources)]

    def arms_seen(self) -> list[dict]:
        """Per (figure, panel, arm): its seeds and final env steps, to see whether the arms match."""
        seeds = {spec.name: spec.seed for spec in self.specs}
        return [{"figure": f, "panel": p, "arm": arm, "seeds": sorted(seeds[r] for r in g["runs"]),
                 "final_env_steps": sorted({int(s[-1]) for s in g["steps"]})}
                for (f, p, arm), g in self.groups.items()]

    def final_eval(self) -> list[dict] | None:
        """The sources' final_eval.csv rows with the arm as method, or None where a source has none."""
        rows = []
        for label, src in zip(self.labels, self.sources):
            path = src.dir / "final_eval.csv"
            if not path.is_file():
                return None
            with path.open(newline="") as f:
                for r in csv.DictReader(f):
                    r["method"] = self.arm(label, src, r["figure"], r["panel"], r["method"])
                    r["run"] = f"{label}/{r['run']}"
                    r["seed"], r["env_steps"], r["success"] = int(r["seed"]), int(r["env_steps"]), float(r["success"])
                    rows.append(r)
        return rows


def mismatches(comp: Comparison) -> list[str]:
    """Where the arms of a panel differ in seeds or final env steps (the comparison is then not like for like)."""
    by_panel: dict[tuple, list[dict]] = defaultdict(list)
    for a in comp.arms_seen():
        by_panel[(a["figure"], a["panel"])].append(a)
    out = []
    for (figure, panel), arms in by_panel.items():
        for key, what in (("seeds", "seeds"), ("final_env_steps", "final env steps")):
            if len({tuple(a[key]) for a in arms}) > 1:
                out.append(f"{figure} {short(panel)}: the arms' {what} differ: "
                           + "; ".join(f"{a['arm']} {a[key]}" for a in arms))
    return out


def compare_markdown(comp: Comparison, out: dict) -> str:
    lines = [f"# Comparison `{comp.dir.name}`", "",
             "Each source folder is one arm; curves and AUCs on one env-step grid per panel shared by the arms.", "",
             "| arm | results | code | runs finished | command |", "|---|---|---|---|---|"]
    for s in comp.sources_table():
        code = (s["code_commit"] or "-")[:12]
        lines.append(f"| {s['label']} | `{s['dir']}` | {code} | {s['finished']} of {s['runs']} | "
                     f"`{s['command'] or '-'}` |")
    lines += ["", "| figure | task | arm | seeds | final env steps |", "|---|---|---|---|---|"]
    for a in comp.arms_seen():
        lines.append(f"| {a['figure']} | {short(a['panel'])} | {a['arm']} | {', '.join(map(str, a['seeds']))} | "
                     f"{', '.join(f'{s:,}' for s in a['final_env_steps'])} |")
    for m in out["mismatches"]:
        lines += ["", f"**Not like for like:** {m}."]
    if out.get("final_eval"):
        lines += ["", "## Final success on fresh test-zone episodes (the sources' final_eval.csv)", "",
                  summary_table(out["final_eval"], out["reps"], label=comp.label), "",
                  improvement_table(out["final_eval_improvement"], label=lambda figure, arm: arm)]
    body = summary_markdown(comp, out).split("\n", 1)[1]      # its tables, without its title line
    return "\n".join(lines) + "\n" + body


def make_comparison(sources: list[str | Path], out_dir: str | Path, labels: list[str] | None = None,
                    reps: int = stats.DEFAULT_REPS, plots: bool = True) -> tuple[Comparison, dict, list[Path]]:
    """Compute, write and draw the comparison of `sources` into `out_dir`; returns what was written."""
    comp = Comparison(sources, out_dir, labels)
    out = compute(comp, reps) | {"reps": reps, "mismatches": mismatches(comp)}
    rows = comp.final_eval()
    if rows:
        # the arms in the sources' order, not report.METHOD_ORDER's: they are labels, not methods
        out["final_eval"], out["final_eval_improvement"] = rows, final_eval_improvement(rows, reps, order=None)
    comp.dir.mkdir(parents=True, exist_ok=True)
    written = write(comp, out)
    definition = comp.dir / DEFINITION
    definition.write_text(yaml.safe_dump({"experiment": "compare", "name": comp.dir.name,
                                          "sources": comp.sources_table(), "arms": comp.arms_seen()},
                                         sort_keys=False))
    written.append(definition)
    if rows:
        write_csv(comp.dir / "final_eval.csv", rows)
        write_improvement(comp.dir / IMPROVEMENT_FILE, out["final_eval_improvement"], reps)
        written += [comp.dir / "final_eval.csv", comp.dir / IMPROVEMENT_FILE]
    (comp.dir / "summary.md").write_text(compare_markdown(comp, out))
    if plots:
        from .plots import draw_all
        written += draw_all(comp, out)
    return comp, out, written


def register(sub) -> None:
    """`gargaml experiment compare` on the experiment command's subparsers."""
    c = sub.add_parser("compare", help="several sweeps' results side by side, one arm per folder (an ablation), "
                                       "from committed files")
    c.add_argument("dirs", nargs="+", metavar="DIR", help="results/<sweep> folders, at least two")
    c.add_argument("--out", required=True, help="the folder to write into, e.g. results/<name>")
    c.add_argument("--labels", nargs="+", help="the arms' names (default: each sweep's name)")
    c.add_argument("--reps", type=int, default=2000, help="bootstrap resamples")
    c.add_argument("--no-plots", action="store_true", help="tables only")
    c.set_defaults(func=cmd_compare)


def cmd_compare(args) -> int:
    import sys
    if args.reps < 1:
        print(f"error: --reps must be >= 1 (bootstrap resamples), got {args.reps}", file=sys.stderr)
        return 2
    out_dir = Path(args.out).resolve()
    if any(out_dir == Path(d).resolve() for d in args.dirs):
        print(f"error: --out {args.out} is one of the sources: it would overwrite that sweep's tables",
              file=sys.stderr)
        return 2
    if (out_dir / "sweep.yaml").exists():
        print(f"error: --out {args.out} holds a sweep's results (sweep.yaml): give a folder of its own",
              file=sys.stderr)
        return 2
    try:
        comp, out, written = make_comparison(args.dirs, args.out, args.labels, args.reps, not args.no_plots)
    except (FileNotFoundError, CompareError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for m in out["mismatches"]:
        print(f"[compare] warning: {m}")
    for s in comp.sources_table():
        print(f"[compare] {s['label']}: {s['dir']}, {s['finished']}/{s['runs']} runs finished, "
              f"code {(s['code_commit'] or '-')[:12]}")
    if out.get("final_eval"):
        print(summary_table(out["final_eval"], args.reps, label=comp.label))
    else:
        print("[compare] no final-success table: not every source has a final_eval.csv "
              "(gargaml experiment evaluate results/<sweep>)")
    print(f"[compare] wrote {', '.join(p.name for p in written)} to {args.out}")
    return 0

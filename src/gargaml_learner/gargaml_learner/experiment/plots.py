"""Figures of a sweep (matplotlib, Agg): one PNG per paper figure, drawn from report.compute's tables.

- `<figure>.png`: success rate against training env steps (curves.csv: the panel's
  common env-step grid, from 0 to its shortest run's last env steps), one panel per
  task, per method the mean over runs (line) and its pointwise 95% bootstrap CI (band); the paper's
  Figure 2 (experiment 1) and Figure 3 (experiment 2's fine-tuning), plus the
  pre-training curves of experiment 2;
- `<figure>_iqm.png`: per task and method, the IQM of final success and of AUC
  with their 95% stratified-bootstrap CIs.
"""
from __future__ import annotations

from pathlib import Path

from .spec import FIGURES, short

COLOURS = {"gargaml": "tab:red", "mtl": "tab:blue", "sac_her": "tab:green", "scratch": "tab:gray"}


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def colours(methods) -> dict:
    """One colour per method of a figure, the same in every panel: the paper's methods their own, any
    other (a comparison's arms) the next of matplotlib's cycle."""
    others = iter(("tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan"))  # not in COLOURS
    return {m: COLOURS.get(m) or next(others, "black") for m in methods}


def draw_all(res, out: dict) -> list[Path]:
    written = []
    for figure in res.figures():
        written.append(draw_curves(res, out, figure, res.dir / f"{figure}.png"))
        written.append(draw_iqm(res, out, figure, res.dir / f"{figure}_iqm.png"))
    return written


def draw_curves(res, out: dict, figure: str, path: Path) -> Path:
    plt = _pyplot()
    panels = res.panels(figure)
    colour = colours(res.methods(figure))
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.4), squeeze=False, sharey=True)
    for ax, panel in zip(axes[0], panels):
        for method in res.methods(figure, panel):
            rows = [r for r in out["curves"] if r["figure"] == figure and r["panel"] == panel
                    and r["method"] == method]
            x = [r["env_steps"] for r in rows]
            n = rows[0]["n_runs"] if rows else 0
            ax.plot(x, [100 * r["mean"] for r in rows], color=colour[method], lw=1.8,
                    label=f"{res.label(figure, method)} (n={n})")
            ax.fill_between(x, [100 * r["ci_low"] for r in rows], [100 * r["ci_high"] for r in rows],
                            color=colour[method], alpha=0.2, lw=0)
        ax.set_title(short(panel))
        ax.set_xlabel("env steps")
        ax.set_ylim(-3, 103)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    axes[0][0].set_ylabel("test-zone success rate (%)")
    import textwrap  # one-panel figures are narrow: wrap the title instead of cutting it
    title = textwrap.fill(FIGURES.get(figure, figure), width=max(40, 48 * len(axes[0])))
    fig.suptitle(f"{title}\nmean and 95% bootstrap CI over runs", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def draw_iqm(res, out: dict, figure: str, path: Path) -> Path:
    plt = _pyplot()
    rows = [r for r in out["stats"] if r["figure"] == figure]
    colour = colours(res.methods(figure))
    fig, axes = plt.subplots(1, 2, figsize=(9, 0.45 * max(3, len(rows)) + 1.2), squeeze=False, sharey=True)
    labels = [f"{short(r['panel'])}: {res.label(figure, r['method'])}" for r in rows]
    for ax, metric, title in ((axes[0][0], "final", "final success, IQM"), (axes[0][1], "auc", "AUC, IQM")):
        for i, r in enumerate(rows):
            c = colour[r["method"]]
            lo, hi, mid = 100 * r[f"{metric}_ci_low"], 100 * r[f"{metric}_ci_high"], 100 * r[f"{metric}_iqm"]
            ax.barh(i, hi - lo, left=lo, height=0.6, color=c, alpha=0.35)
            ax.plot([mid, mid], [i - 0.3, i + 0.3], color=c, lw=2)
        ax.set_yticks(range(len(rows)))
        ax.set_yticklabels(labels, fontsize=8)
        ax.set_xlim(-3, 103)
        ax.set_xlabel(f"{title} (%) with 95% CI")
        ax.grid(alpha=0.3, axis="x")
    axes[0][0].invert_yaxis()       # the table's order from the top (the axes share y: invert once)
    fig.suptitle(FIGURES.get(figure, figure), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

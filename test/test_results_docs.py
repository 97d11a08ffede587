"""docs/results.md and the README say what the committed data says: every final-success table in
docs/results.md is the one that `gargaml experiment evaluate` prints from the sweep's committed
`final_eval.csv`, each per-run table (`| run | env steps | ... | process wall time |`) is what the
runs' committed run.json and metrics.csv say, and the README's results table gives the same
per-seed figures and IQMs.

A reviewer recomputes a table with `gargaml experiment evaluate results/<sweep>` (which rewrites
final_eval.csv from the committed policies) and compares it with the docs; this test keeps the docs
and the committed CSV from drifting apart in between (the issue-21 review found wall times and
env steps in the docs that the CSVs did not say). A table belongs to the sweep whose
`results/<sweep>/` its section's heading names.
"""
from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import pytest

from gargaml_learner.experiment.compare import DEFINITION as COMPARE_DEFINITION
from gargaml_learner.experiment.evaluate import final_eval_improvement, improvement_table, summary_table
from gargaml_learner.experiment.report import METHOD_ORDER
from gargaml_learner.metrics_csv import read_metrics

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs" / "results.md"
# a note after the per-seed values, e.g. "s101 0.88, s102 0.85 (2 of 5 seeds)"
SEED_NOTE = re.compile(r"\s*\([^)]*\)\s*$")


def _cells(line: str) -> list[str]:
    """A markdown table line `| a | b |` -> ["a", "b"]."""
    return [c.strip() for c in line.strip().strip("|").split("|")]


def _rows(table: str) -> dict[tuple[str, str, str], list[str]]:
    """Markdown table lines `| fig2 | Push | SAC+HER | ...` -> {(figure, task, method): cells}."""
    out = {}
    for line in table.splitlines():
        cells = _cells(line)
        if len(cells) == 7 and re.fullmatch(r"fig\d\w*", cells[0]):
            cells[4] = SEED_NOTE.sub("", cells[4])
            out[tuple(cells[:3])] = cells
    return out


def _improvement_rows(table: str) -> dict[tuple[str, str, str], list[str]]:
    """Markdown lines `| fig2 | Push | P(GARGAML > SAC+HER) = 0.28 | [0.00, 0.68] |` -> {(figure, task, pair): cells}."""
    out = {}
    for line in table.splitlines():
        cells = _cells(line)
        if len(cells) == 4 and re.fullmatch(r"fig\d\w*", cells[0]) and cells[2].startswith("P("):
            out[(cells[0], cells[1], cells[2].split(" = ")[0])] = cells
    return out


def _docs_tables(parse=_rows) -> dict[str, dict]:
    """{sweep: its rows, as `parse` finds them} for each `###` section whose heading names `results/<sweep>/`."""
    tables: dict[str, dict] = {}
    for section in re.split(r"^#{2,3} ", DOCS.read_text(), flags=re.M)[1:]:
        heading, _, body = section.partition("\n")
        named = re.search(r"results/([\w.-]+)/", heading)
        rows = parse(body)
        if named and rows:
            tables.setdefault(named.group(1), {}).update(rows)
    return tables


def _evaluated() -> list[Path]:
    return sorted((REPO / "results").glob("*/final_eval.csv"))


def _csv_rows(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["seed"], r["env_steps"], r["success"] = int(r["seed"]), int(r["env_steps"]), float(r["success"])
    return rows


def test_every_evaluated_sweep_with_a_docs_table_is_found():
    """The parser finds the fair sweep's tables (if it found nothing, the tests below would pass vacuously)."""
    assert "goals-fair" in _docs_tables()
    assert len(_docs_tables(_improvement_rows)["goals-fair"]) == 3       # one pair per task
    assert REPO / "results" / "goals-fair" / "final_eval.csv" in _evaluated()


@pytest.mark.parametrize("path", _evaluated(), ids=lambda p: p.parent.name)
def test_docs_final_success_table_equals_the_committed_final_eval(path: Path):
    docs = _docs_tables().get(path.parent.name)
    if docs is None:
        pytest.skip(f"docs/results.md gives no final-success table for results/{path.parent.name}/")
    data = _rows(summary_table(_csv_rows(path), reps=2000))
    assert sorted(docs) == sorted(data), "docs/results.md and final_eval.csv cover other (figure, task, method)s"
    for key, cells in data.items():
        assert docs[key] == cells, f"{path.parent.name} {key}: docs/results.md says {docs[key]}, final_eval.csv {cells}"


@pytest.mark.parametrize("path", _evaluated(), ids=lambda p: p.parent.name)
def test_docs_improvement_on_the_finals_equals_the_committed_final_eval(path: Path):
    """The P(X > Y) [CI] lines under a sweep's final-success table are `evaluate`'s, from final_eval.csv."""
    docs = _docs_tables(_improvement_rows).get(path.parent.name)
    if docs is None:
        pytest.skip(f"docs/results.md gives no probability of improvement on results/{path.parent.name}/'s finals")
    # a `compare` folder keeps its arms in the sources' order (its final_eval.csv's), a sweep METHOD_ORDER's
    order = None if (path.parent / COMPARE_DEFINITION).is_file() else METHOD_ORDER
    data = _improvement_rows(improvement_table(final_eval_improvement(_csv_rows(path), reps=2000, order=order)))
    assert sorted(docs) == sorted(data), "docs/results.md and final_eval.csv give other pairs"
    for key, cells in data.items():
        assert docs[key] == cells, f"{path.parent.name} {key}: docs/results.md says {docs[key]}, final_eval.csv {cells}"


WORDS = {"one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6}


def _run_rows(table: str) -> dict[str, dict[str, str]]:
    """Tables headed `| run | env steps | Reach | Push | ... | process wall time |` -> {run: {column: cell}}."""
    out, header = {}, None
    for line in table.splitlines():
        cells = _cells(line)
        if cells[:2] == ["run", "env steps"] and cells[-1] == "process wall time":
            header = cells
        elif header and len(cells) == len(header) and re.fullmatch(r"[\w-]+-s\d+", cells[0]):
            out[cells[0]] = dict(zip(header, cells))
        elif not line.strip():
            header = None
    return out


def test_docs_run_tables_find_the_pretraining_runs():
    """The parser finds tasks-fair's pre-training table (else the test below would pass vacuously)."""
    assert {"pretrain-mtl-s101", "pretrain-gargaml-s101"} <= set(_docs_tables(_run_rows)["tasks-fair"])


@pytest.mark.parametrize("sweep", sorted(_docs_tables(_run_rows)))
def test_docs_run_tables_equal_the_committed_runs(sweep: str):
    """Each per-run row (env steps, last-epoch zone-D success per task, process wall time and the
    number of attempts) is what the run's committed run.json and metrics.csv say."""
    for run, cells in _docs_tables(_run_rows)[sweep].items():
        folder = REPO / "results" / sweep / run
        assert (folder / "run.json").is_file(), f"docs/results.md gives {run}, which results/{sweep}/ does not hold"
        meta = json.loads((folder / "run.json").read_text())
        rows = read_metrics(folder / "metrics.csv")
        assert rows, f"results/{sweep}/{run}/metrics.csv is missing or empty"
        last = rows[-1]
        assert cells["env steps"] == f"{meta['env_steps']:,}", f"{run}: env steps"
        for column, cell in cells.items():
            if f"test_success_Fetch{column}" in last:
                assert cell == f"{float(last[f'test_success_Fetch{column}']):.2f}", f"{run}: {column}"
        wall = cells["process wall time"]
        assert wall.split(" s")[0] == f"{round(meta['process_wall_time_s']):,}", f"{run}: wall time"
        attempts = re.search(r"\((\w+) attempts", wall)
        assert len(meta["attempts"]) == (WORDS[attempts.group(1)] if attempts else 1), f"{run}: attempts"



README = REPO / "README.md"
README_SWEEP = "goals-fair"  # the sweep whose final success the README's results table gives


def _readme_results() -> tuple[list[str], dict[str, list[str]]]:
    """The README's `## Results` table: its header cells and {task cell: cells} of each `| Fetch... |` row."""
    section = README.read_text().split("\n## Results\n", 1)[1].split("\n## ", 1)[0]
    header, rows = [], {}
    for line in section.splitlines():
        cells = _cells(line)
        if not header and cells[0] == "task":
            header = cells
        elif header and re.fullmatch(r"Fetch\w+", cells[0]):
            rows[cells[0]] = cells
    return header, rows


def test_readme_results_table_equals_the_committed_final_eval():
    """Each fair-sweep row of the README gives every seed and the IQM [CI] that final_eval.csv gives
    (`<per seed>; IQM <iqm [ci]>`), in the column of its method, and nothing else claims a column."""
    header, readme = _readme_results()
    data = _rows(summary_table(_csv_rows(REPO / "results" / README_SWEEP / "final_eval.csv"), reps=2000))
    assert header, "README.md's ## Results section has no table with a `task` column"
    tasks = {f"Fetch{task}" for _, task, _ in data}
    assert tasks <= set(readme), f"README.md's results table lacks rows for {sorted(tasks - set(readme))}"
    for (_, task, method), cells in data.items():
        column = next(i for i, h in enumerate(header) if h.startswith(method + ":"))
        row = readme[f"Fetch{task}"]
        assert row[1] == cells[3], f"README {task}: env steps {row[1]}, final_eval.csv {cells[3]}"
        want = f"{cells[4]}; IQM {cells[6]}"
        assert row[column] == want, f"README {task} {method}: says {row[column]!r}, final_eval.csv {want!r}"

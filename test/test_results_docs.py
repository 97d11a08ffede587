"""docs/results.md says what the committed data says: every final-success table there is the one that
`gargaml experiment evaluate` prints from the sweep's committed `final_eval.csv`.

A reviewer recomputes a table with `gargaml experiment evaluate results/<sweep>` (which rewrites
final_eval.csv from the committed policies) and compares it with the docs; this test keeps the docs
and the committed CSV from drifting apart in between (the issue-21 review found wall times and
env steps in the docs that the CSVs did not say). A table belongs to the sweep whose
`results/<sweep>/` its section's heading names.
"""
from __future__ import annotations

import csv
import re
from pathlib import Path

import pytest

from gargaml_learner.experiment.evaluate import summary_table

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs" / "results.md"
# a note after the per-seed values, e.g. "s101 0.88, s102 0.85 (2 of 5 seeds)"
SEED_NOTE = re.compile(r"\s*\([^)]*\)\s*$")


def _rows(table: str) -> dict[tuple[str, str, str], list[str]]:
    """Markdown table lines `| fig2 | Push | SAC+HER | ...` -> {(figure, task, method): cells}."""
    out = {}
    for line in table.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 7 and re.fullmatch(r"fig\d\w*", cells[0]):
            cells[4] = SEED_NOTE.sub("", cells[4])
            out[tuple(cells[:3])] = cells
    return out


def _docs_tables() -> dict[str, dict]:
    """{sweep: its final-success rows} for each `###` section whose heading names `results/<sweep>/`."""
    tables: dict[str, dict] = {}
    for section in re.split(r"^#{2,3} ", DOCS.read_text(), flags=re.M)[1:]:
        heading, _, body = section.partition("\n")
        named = re.search(r"results/([\w.-]+)/", heading)
        rows = _rows(body)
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
    """The parser finds the fair sweep's table (if it found nothing, the test below would pass vacuously)."""
    assert "goals-fair" in _docs_tables()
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


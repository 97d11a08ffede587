"""One precision per sweep: `precision: auto` must resolve on this CPU as it did for the runs done.

`auto` picks bfloat16 where the CPU has native bf16 matmuls (AMX, AVX512-BF16) and float32
elsewhere, and the CPU changes between sessions. A sweep continued on another kind of CPU
would train its remaining runs, and the rest of a resumed one, at another precision than
its finished runs: arms and seeds compared at different precisions. The driver refuses that
before it starts anything (the pinned commit's train processes cannot be told otherwise:
`--set precision=...` would make them other runs).
"""
from __future__ import annotations

from collections import defaultdict
from pathlib import Path

from .sweep import load_yaml, read_json

RECORDS = (("run.json", "results"), ("run.yaml", "run directory"))


def _record(folder: Path, name: str) -> dict:
    return read_json(folder / name) if name.endswith(".json") else load_yaml(folder / name)


def auto_precisions(folders: list[Path]) -> dict[str, set[str]]:
    """precision -> the runs whose `precision: auto` resolved to it, over the runs in ``folders``
    (results folders: <run>/run.json; run directories' parents: <run>/run.yaml)."""
    found: dict[str, set[str]] = defaultdict(set)
    for root in folders:
        if not Path(root).is_dir():
            continue
        for run in sorted(p for p in Path(root).iterdir() if p.is_dir()):
            if load_yaml(run / "config.yaml").get("precision") != "auto":
                continue
            for record, _ in RECORDS:
                for step in _record(run, record).get("execution") or []:
                    if isinstance(step, dict) and step.get("precision"):
                        found[str(step["precision"])].add(f"{Path(root).name}/{run.name}")
    return found


def precision_conflict(name: str, folders: list[Path], here: str | None = None) -> str | None:
    """Why sweep ``name`` cannot go on on this CPU (its runs' `auto` resolved to another precision
    than ``here``, default: what `auto` resolves to now), or None."""
    ran = auto_precisions(folders)
    if not ran:
        return None
    if here is None:
        from ..core.sac import resolve_precision   # imports torch: only once there are runs to compare
        here = resolve_precision("auto")
    other = sorted(p for p in ran if p != here)
    if not other:
        return None
    runs = sorted(set().union(*(ran[p] for p in other)))
    return (f"sweep {name}: {len(runs)} run(s) ran `precision: auto` as {' and '.join(other)} ({', '.join(runs[:3])}"
            f"{', ...' if len(runs) > 3 else ''}), and on this CPU auto is {here}: the rest would train at another "
            f"precision than those. Continue it on a CPU like theirs (run.json's machine)")

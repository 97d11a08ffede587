"""A run's metrics.csv, read back (the trainer writes it; sweeps, reports and TensorBoard read it)."""
from __future__ import annotations

import csv
from pathlib import Path


def read_metrics(path: Path) -> list[dict]:
    """metrics.csv rows as dicts of strings ([] if missing or unreadable)."""
    try:
        with open(path, newline="") as f:
            return [row for row in csv.DictReader(f) if row.get("epoch")]
    except (OSError, csv.Error, UnicodeDecodeError):
        return []

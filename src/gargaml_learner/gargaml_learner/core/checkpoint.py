"""Checkpoint files: ``torch.save`` of state dicts + plain data, read back with
``torch.load(weights_only=True)`` (no arbitrary pickles). Numpy arrays are stored
as tensors. A file that is missing, truncated, not a torch file, or a torch
file of another program raises :class:`CheckpointError`.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

FORMAT = "gargaml-checkpoint"
VERSION = 1


class CheckpointError(RuntimeError):
    """The file is not a (readable) GARGAML checkpoint."""


def save_checkpoint(path: str | os.PathLike, payload: dict[str, Any]) -> Path:
    """Atomically write ``payload`` (plus format/version tags) to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        torch.save({"format": FORMAT, "version": VERSION, **payload}, f)
        f.flush()
        os.fsync(f.fileno())  # the checkpoint is a resumed run's commit point: on disk before it counts
    os.replace(tmp, path)
    return path


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """Read a checkpoint written by :func:`save_checkpoint` (weights_only)."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # truncated zip, pickle of foreign objects, not a torch file ...
        raise CheckpointError(f"{path} is not a readable GARGAML checkpoint "
                              f"({type(e).__name__}: {str(e).splitlines()[0][:200] if str(e) else ''})") from e
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"{path} is a torch file but not a GARGAML checkpoint (no format={FORMAT!r} tag)")
    if int(data.get("version", -1)) > VERSION:
        raise CheckpointError(f"{path} has checkpoint version {data.get('version')}, newer than supported {VERSION}")
    return data

"""Writing files so that a failure (a full disk above all) leaves nothing half-written.

`atomic_output(path)` yields a file object on ``<path>.tmp``; on success the
temporary file is renamed over `path`, on any failure it is removed and the
error propagates. So a reader sees the old file or the new one, and a full
disk leaves no ``.tmp`` behind (the space check before a run, and the resume
after space was freed, can rely on that). The one copy of this logic: the
checkpoint, run.yaml, bag metadata and sweep files all go through here.
"""
from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Iterator


def temporary_path(path: str | os.PathLike) -> Path:
    path = Path(path)
    return path.with_name(path.name + ".tmp")


@contextmanager
def atomic_output(path: str | os.PathLike, mode: str = "w", fsync: bool = False) -> Iterator[IO]:
    """The file to write `path`'s new contents into (mode "w" or "wb"); `fsync`: on disk
    before the rename (commit points: checkpoints, bag metadata)."""
    path = Path(path)
    tmp = temporary_path(path)
    try:
        with open(tmp, mode, **({} if "b" in mode else {"encoding": "utf-8"})) as f:
            yield f
            f.flush()
            if fsync:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        remove_quietly(tmp)
        if e.filename is None:  # a failed write() names no file: name the one being written
            raise OSError(e.errno, e.strerror, str(path)) from e
        raise
    except BaseException:
        remove_quietly(tmp)
        raise


def write_atomic(path: str | os.PathLike, text: str, fsync: bool = False) -> None:
    """Replace `path` by `text` (parents made as needed), all or nothing."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(path, fsync=fsync) as f:
        f.write(text)


def remove_quietly(path: str | os.PathLike) -> None:
    """Unlink `path` if it is there (a failure to is no reason to hide the error being handled)."""
    try:
        os.unlink(path)
    except OSError:
        pass

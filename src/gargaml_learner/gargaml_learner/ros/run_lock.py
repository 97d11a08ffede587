"""One process per run directory: an OS lock (flock) on a directory itself.

`gargaml train` locks its run directory and its bag directory (ros/train_plan.py)
and holds both until it exits, simulator restarts included. The lock is on the
directory, not on a lock file, so nothing is left behind and a directory that
holds nothing else still counts as empty. A second process is refused with the
holder's pid, read from the kernel's lock table (/proc/locks), never from a pid
file that a dead holder could have left. The kernel drops a flock when its last
descriptor closes, however the holder ends (SIGKILL included), so a killed run
never blocks its own resume. The descriptor is close-on-exec: simulator children
do not inherit it, so an orphaned simulator does not keep a run locked.
"""
from __future__ import annotations

import fcntl
import os
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

PROC_LOCKS = "/proc/locks"


class DirectoryInUse(Exception):
    """Another process holds the lock of a directory (`pid`: the holder, None if not visible)."""

    def __init__(self, path: Path, pid: int | None) -> None:
        self.path, self.pid = path, pid
        holder = f"pid {pid}" if pid else "another process (its pid is not visible from here)"
        super().__init__(f"is in use by {holder}")


def lock_holder(path: str | os.PathLike) -> int | None:
    """The pid holding a flock on `path`, from /proc/locks (None: none, or no /proc/locks).

    Lines look like ``1: FLOCK  ADVISORY  WRITE 4242 fe:00:5521937 0 EOF`` (device major:minor
    in hex, then the inode); a waiter's line has ``->`` after the number and is skipped."""
    try:
        st = os.stat(path)
        with open(PROC_LOCKS) as f:
            lines = f.read().splitlines()
    except OSError:
        return None
    key = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    for line in lines:
        fields = line.split()
        if len(fields) >= 6 and fields[1] == "FLOCK" and fields[5] == key and fields[4].isdigit():
            return int(fields[4]) or None  # 0: a holder outside this pid namespace
    return None


@contextmanager
def locked_directory(path: str | os.PathLike) -> Iterator[Path]:
    """Hold an exclusive flock on directory `path` (made if missing) for the with-block.

    Raises DirectoryInUse at once (no waiting) if another process holds it. On a filesystem
    without flock (some NFS mounts) it warns and goes on unlocked: refusing to run there would
    be worse than the race the lock guards against."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)  # os.open: close-on-exec by default
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise DirectoryInUse(path, lock_holder(path)) from None
        except OSError as e:
            print(f"warning: cannot lock {path} ({e.strerror}); nothing keeps a second process from "
                  "using it at the same time", file=sys.stderr)
        yield path
    finally:
        os.close(fd)  # releases the lock

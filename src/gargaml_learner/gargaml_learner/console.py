"""Standard output that can fail: `gargaml ... | head -1`, or stdout on a full disk (/dev/full).

`guard_stdout()` puts a :class:`GuardedStdout` in front of ``sys.stdout``: a
failed write or flush raises :class:`StdoutError` (an OSError), so `cli.main`
can tell it from a failure to write a file and end with one `error:` line (or
quietly, for a closed pipe) instead of a traceback. A long-running command
(`gargaml train`) calls `keep_going_without_stdout()` instead: the first
failure turns stdout off (one note on stderr) and the command goes on, since
its results are files, not its output.
"""
from __future__ import annotations

import os
import sys


class StdoutError(OSError):
    """Writing to standard output failed (closed pipe, full disk, I/O error)."""


class GuardedStdout:
    """A stream wrapper: write/flush errors become StdoutError, or, once `keep_going` is set,
    switch stdout to /dev/null with a note on stderr."""

    def __init__(self, stream) -> None:
        self._stream = stream
        self.keep_going = False
        self.failed: OSError | None = None

    def write(self, text: str) -> int:
        return self._guard(self._stream.write, text)

    def flush(self) -> None:
        self._guard(self._stream.flush)

    def _guard(self, call, *args):
        try:
            return call(*args)
        except StdoutError:
            raise
        except OSError as e:
            if not self.keep_going:
                raise StdoutError(e.errno, e.strerror) from e
            self._turn_off(e)
            return len(args[0]) if args else None

    def _turn_off(self, error: OSError) -> None:
        """Point fd 1 at /dev/null (the buffered rest then flushes there, the exit flush too)."""
        if self.failed is None:
            self.failed = error
            discard_stdout()
            try:
                print(f"[gargaml] note: standard output failed ({error.strerror or error}); "
                      "output stops, the command goes on", file=sys.stderr, flush=True)
            except OSError:
                pass

    def __getattr__(self, name):  # fileno, isatty, encoding, buffer ... of the real stream
        return getattr(self._stream, name)


def guard_stdout() -> GuardedStdout:
    """Install (once) and return the guard in front of sys.stdout."""
    if not isinstance(sys.stdout, GuardedStdout):
        sys.stdout = GuardedStdout(sys.stdout)
    return sys.stdout


def keep_going_without_stdout() -> None:
    """From now on a failing stdout (as guarded by `cli.main`) is switched off instead of raising."""
    if isinstance(sys.stdout, GuardedStdout):
        sys.stdout.keep_going = True


def discard_stdout() -> None:
    """fd 1 -> /dev/null, so that nothing written later (the final flush included) can fail."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.__stdout__.fileno())
        os.close(devnull)
    except (OSError, AttributeError, ValueError):
        pass

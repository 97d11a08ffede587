"""Errors of the bag package."""
from __future__ import annotations


class BagError(Exception):
    """A bag cannot be written, read or understood. The message names the file and problem."""


class BagNotEmpty(BagError):
    """A new bag's directory holds files already (`gargaml bag record` suggests --overwrite)."""


def one_line(exc: BaseException) -> str:
    """An exception's text as one short line, for messages that must stay one line (parsers
    quote whole definitions or YAML snippets in theirs)."""
    text = str(exc).strip()
    return text.splitlines()[0][:200] if text else type(exc).__name__

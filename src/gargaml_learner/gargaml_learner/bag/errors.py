"""Errors of the bag package."""
from __future__ import annotations


class BagError(Exception):
    """A bag cannot be written, read or understood. The message names the file and problem."""

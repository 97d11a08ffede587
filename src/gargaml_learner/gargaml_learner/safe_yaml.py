"""The one YAML reader of the project: bounded in size, nesting and expansion.

Every YAML the learner reads (presets, a run's config.yaml and run.yaml, `--set`
values, a bag's metadata.yaml and the QoS / metadata strings inside its MCAP
files) goes through :func:`load_yaml_text` or :func:`read_yaml_file`. They load
like ``yaml.safe_load`` but refuse, with a :class:`YamlError`:

- aliases (``*name``, merge keys ``<<: *name`` too): a few lines of nested
  aliases expand to gigabytes (the "billion laughs" bomb); no file of the
  project uses them;
- more than MAX_DEPTH levels of nesting (PyYAML recurses per level);
- text over MAX_BYTES (1 MiB; the largest file written here is a bag's
  metadata.yaml, a few kB per epoch);
- values Python cannot build (an integer of more than 4300 digits).

Messages quote at most a short prefix of any value (:func:`short`), so a huge
value never floods the terminal.
"""
from __future__ import annotations

import os
from typing import Any

import yaml

MAX_BYTES = 1 << 20
MAX_DEPTH = 64
SHORT_CHARS = 80


class YamlError(ValueError):
    """A YAML text that is refused: too large, aliased, too deep, or not valid YAML."""


def short(value: Any, limit: int = SHORT_CHARS) -> str:
    """``repr(value)``, cut to `limit` characters (marked ``...``) where it is longer."""
    head = value[:limit + 1] if isinstance(value, (str, bytes)) else value  # no repr of a 1 MiB string
    text = repr(head)
    return text if len(text) <= limit else text[:limit] + "..."


class _BoundedLoader(yaml.SafeLoader):
    """yaml.SafeLoader without aliases and with a nesting limit (checked while composing,
    before anything is expanded or recursed into)."""

    def __init__(self, stream) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise YamlError(f"uses the alias *{event.anchor[:40]} (line {event.start_mark.line + 1}); "
                            "aliases are not accepted (write the values out)")
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise YamlError(f"is nested more than {MAX_DEPTH} levels deep (line {mark.line + 1})")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def load_yaml_text(text: str) -> Any:
    """The value of a YAML document, like yaml.safe_load, within the limits above.

    Raises YamlError; its message completes a sentence about the text ("<what> " + message)."""
    if len(text) > MAX_BYTES:
        raise YamlError(_too_large())
    loader = None
    try:
        loader = _BoundedLoader(text)  # already reads: a NUL character is refused here
        return loader.get_single_data()
    except YamlError:
        raise
    except yaml.YAMLError as e:
        raise YamlError(f"is not valid YAML: {' '.join(str(e).split())[:300]}") from None
    except (ValueError, RecursionError) as e:  # e.g. an int of 5000 digits
        raise YamlError(f"holds a value that cannot be read ({type(e).__name__}: {str(e)[:200]})") from None
    finally:
        if loader is not None:
            loader.dispose()


def _too_large() -> str:
    return f"is over the {MAX_BYTES // (1 << 20)} MiB a YAML file of this project may have"


def read_yaml_file(path: str | os.PathLike) -> Any:
    """The value of a YAML file (load_yaml_text's limits; never more than MAX_BYTES + 1 read).

    Raises YamlError (too large, aliased, not valid YAML, not UTF-8) or OSError (cannot read)."""
    with open(path, "rb") as f:
        data = f.read(MAX_BYTES + 1)
    if len(data) > MAX_BYTES:
        raise YamlError(_too_large())
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise YamlError("is not a text file (not UTF-8)") from None
    return load_yaml_text(text)

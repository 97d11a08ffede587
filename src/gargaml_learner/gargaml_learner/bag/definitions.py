"""Message definitions, type hashes and CDR serialisation for the bag writer.

Definitions are embedded in each MCAP schema the way rosbag2 Jazzy does it
(rosbag2_cpp LocalMessageDefinitionSource): the type's own ``.msg`` text as
installed under ``share/<pkg>/msg/``, then for every dependency (depth first,
each once) a line of 80 ``=``, ``MSG: <dep as written>`` and its text. When a
``.msg`` file is not installed (e.g. a pip-only setup without std_msgs' share
files) the definition is generated from rosbags' Jazzy typestore instead, which
yields the same types and the same RIHS01 hash.

Project types (gargaml_msgs, or any package found through AMENT_PREFIX_PATH /
ament_index_python) are registered in the typestore from their installed
``.msg`` files with ``get_types_from_msg``.
"""
from __future__ import annotations

import json
import os
import re
from functools import lru_cache
from pathlib import Path
from typing import Any

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from .errors import BagError

SEPARATOR = "=" * 80 + "\n"
# rosbag2's regex for field types in .msg text ("foo_msgs/Bar" in "foo_msgs/Bar[] bar")
_MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})
_TYPE_RE = re.compile(r"^([a-zA-Z][a-zA-Z0-9_]*)/(?:([a-zA-Z][a-zA-Z0-9_]*)/)?([a-zA-Z][a-zA-Z0-9_]*)$")


def split_type(msgtype: str) -> tuple[str, str, str]:
    """'pkg/msg/Type' or 'pkg/Type' -> ('pkg', 'msg', 'Type'); BagError otherwise."""
    m = _TYPE_RE.match(msgtype or "")
    if not m:
        raise BagError(f"invalid message type {msgtype!r} (expected 'package/msg/Type')")
    return m.group(1), m.group(2) or "msg", m.group(3)


def normalize_type(msgtype: str) -> str:
    pkg, ns, name = split_type(msgtype)
    return f"{pkg}/{ns}/{name}"


def _share_dirs() -> list[Path]:
    dirs: list[Path] = []
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / "share")
    venv = os.environ.get("VIRTUAL_ENV")
    if venv:
        dirs.append(Path(venv) / "share")
    return dirs


@lru_cache(maxsize=None)
def find_interface_file(pkg: str, ns: str, name: str, ext: str = ".msg") -> Path | None:
    """share/<pkg>/<ns>/<name><ext> via ament_index_python if present, else AMENT_PREFIX_PATH."""
    try:  # pragma: no cover - not on the pip-only setup
        from ament_index_python.packages import get_package_share_directory

        cand = Path(get_package_share_directory(pkg)) / ns / f"{name}{ext}"
        if cand.is_file():
            return cand
    except Exception:
        pass
    for share in _share_dirs():
        cand = share / pkg / ns / f"{name}{ext}"
        if cand.is_file():
            return cand
    return None


def _msg_dependencies(text: str, package: str) -> list[str]:
    deps = set()
    for m in _MSG_FIELD_TYPE.finditer(text):
        typ = m.group(1)
        if typ in _PRIMITIVES:
            continue
        deps.add(typ if "/" in typ else f"{package}/{typ}")
    return sorted(deps)  # std::set order


class TypeRegistry:
    """A rosbags typestore (ROS 2 Jazzy) plus the project's types, with rosbag2 definitions."""

    def __init__(self, typestore: Any = None) -> None:
        self.typestore = typestore if typestore is not None else get_typestore(Stores.ROS2_JAZZY)
        self._definitions: dict[str, str] = {}
        self._hashes: dict[str, str] = {}

    # -- types -------------------------------------------------------------
    def ensure(self, msgtype: str) -> str:
        """Make sure `msgtype` (and its dependencies) are in the typestore; returns 'pkg/msg/T'."""
        msgtype = normalize_type(msgtype)
        if msgtype in self.typestore.fielddefs:
            return msgtype
        types: dict[str, Any] = {}
        self._collect(msgtype, types, set())
        try:
            self.typestore.register(types)
        except Exception as exc:
            raise BagError(f"cannot register message type {msgtype}: {exc}") from None
        return msgtype

    def _collect(self, msgtype: str, types: dict, seen: set) -> None:
        if msgtype in seen or msgtype in self.typestore.fielddefs:
            return
        seen.add(msgtype)
        pkg, ns, name = split_type(msgtype)
        path = find_interface_file(pkg, ns, name)
        if path is None:
            raise BagError(
                f"unknown message type {msgtype}: not in the ROS 2 Jazzy typestore and no "
                f"share/{pkg}/{ns}/{name}.msg found on AMENT_PREFIX_PATH "
                f"(source the workspace: `source scripts/env.sh`)")
        text = path.read_text()
        try:
            types.update(get_types_from_msg(text, msgtype))
        except Exception as exc:
            raise BagError(f"cannot parse {path}: {exc}") from None
        for dep in _msg_dependencies(text, pkg):
            self._collect(normalize_type(dep), types, seen)

    # -- definitions and hashes -------------------------------------------------
    def definition(self, msgtype: str) -> tuple[str, str]:
        """(schema encoding, text) as rosbag2 embeds it: ('ros2msg', full text)."""
        msgtype = self.ensure(msgtype)
        if msgtype not in self._definitions:
            text = self._rosbag2_full_text(msgtype)
            if text is None:
                text, _ = self.typestore.generate_msgdef(msgtype, ros_version=2)
            self._definitions[msgtype] = text
        return "ros2msg", self._definitions[msgtype]

    def _rosbag2_full_text(self, root: str) -> str | None:
        seen: set[str] = set()

        def load(typ: str) -> tuple[str, str]:
            pkg, ns, name = split_type(typ)
            path = find_interface_file(pkg, ns, name)
            if path is None:
                raise LookupError(typ)
            return path.read_text(), pkg

        def append(typ: str, depth: int) -> str:
            if depth <= 0:
                raise LookupError(typ)
            text, pkg = load(typ)
            result = text
            for dep in _msg_dependencies(text, pkg):
                key = normalize_type(dep)
                if key in seen:
                    continue
                seen.add(key)
                result += "\n" + SEPARATOR + f"MSG: {dep}\n" + append(dep, depth - 1)
            return result

        try:
            return append(root, 50)
        except LookupError:
            return None

    def rihs01(self, msgtype: str) -> str:
        """RIHS01 type hash: from the installed rosidl .json when present, else computed."""
        msgtype = self.ensure(msgtype)
        if msgtype not in self._hashes:
            digest = None
            pkg, ns, name = split_type(msgtype)
            path = find_interface_file(pkg, ns, name, ".json")
            if path is not None:
                try:
                    for item in json.loads(path.read_text()).get("type_hashes", []):
                        if item.get("type_name") == msgtype:
                            digest = item.get("hash_string")
                except (OSError, ValueError):
                    digest = None
            self._hashes[msgtype] = digest or self.typestore.hash_rihs01(msgtype)
        return self._hashes[msgtype]

    # -- serialisation -----------------------------------------------------------
    def serialize(self, msg: Any, msgtype: str) -> bytes:
        """CDR bytes of an rclpy message or a rosbags message object."""
        if hasattr(type(msg), "_TYPE_SUPPORT") or hasattr(msg, "get_fields_and_field_types"):
            from rclpy.serialization import serialize_message

            return serialize_message(msg)
        try:
            return bytes(self.typestore.serialize_cdr(msg, msgtype))
        except Exception as exc:
            raise BagError(f"cannot serialise {type(msg).__name__} as {msgtype}: {exc}") from None

    def deserialize(self, data: bytes, msgtype: str) -> Any:
        return self.typestore.deserialize_cdr(data, msgtype)

    # -- layouts -------------------------------------------------------------------
    def layout_mismatch(self, msgtype: str, recorded: str) -> str | None:
        """Why CDR bytes written with the definition text `recorded` (rosbag2's full text, as a
        bag embeds it) do not decode as the installed `msgtype`; None when every field of the
        type and of each type it holds matches in name, type and order (comments, constants and
        whitespace do not count: they change no byte)."""
        try:
            was = get_types_from_msg(recorded, msgtype)
        except Exception as exc:  # noqa: BLE001 - rosbags raises its own parse errors
            return f"its recorded definition of {msgtype} does not parse ({exc})"
        now = get_types_from_msg(self.definition(msgtype)[1], msgtype)
        for typ in sorted(set(was) & set(now)):
            old_fields, new_fields = dict(was[typ][1]), dict(now[typ][1])
            if list(was[typ][1]) == list(now[typ][1]):
                continue
            only_new = [f for f in new_fields if f not in old_fields]
            only_old = [f for f in old_fields if f not in new_fields]
            retyped = [f for f in new_fields if f in old_fields and new_fields[f] != old_fields[f]]
            parts = [f"fields only installed: {', '.join(only_new)}" if only_new else "",
                     f"fields only recorded: {', '.join(only_old)}" if only_old else "",
                     f"fields of another type: {', '.join(retyped)}" if retyped else ""]
            return f"{typ} was recorded with another layout ({'; '.join(p for p in parts if p) or 'fields reordered'})"
        return None


_DEFAULT: TypeRegistry | None = None


def default_registry() -> TypeRegistry:
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = TypeRegistry()
    return _DEFAULT

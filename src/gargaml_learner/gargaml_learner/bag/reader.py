"""Reading bags: `open_bag(path)` over a rosbag2 directory or a single .mcap file.

A healthy bag (metadata.yaml listing exactly the files present, all complete)
is read with rosbags' ``AnyReader``, which decodes every type, custom ones
included, from the definitions embedded in the bag. A damaged bag is recovered
file by file: complete files with ``AnyReader``; a file without summary/footer
(a writer killed mid-file) is read sequentially with a tolerant record walker
(mcap record classes) up to its last complete chunk; missing files and files
not listed in metadata.yaml are reported. `Bag.report()` says what was
recovered. Anything that is not an MCAP rosbag2 bag, or holds types that
cannot be decoded, raises `BagError` naming the file and the problem.
"""
from __future__ import annotations

import logging
import os
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterable, Iterator, NamedTuple

from .definitions import TypeRegistry, default_registry
from .errors import BagError, one_line
from .mcapfile import ChannelInfo, HeaderlessFile, McapScan, iter_records, scan as scan_file
from .metadata import METADATA_FILE, RECORDING_ID, BagInfo, embedded_custom_data, read_metadata
from .qos import parse_qos_yaml
from .writer import split_file_name

log = logging.getLogger(__name__)


class BagMessage(NamedTuple):
    """One message: topic, type ('pkg/msg/Type'), receive timestamp (ns), decoded msg or bytes."""

    topic: str
    type: str
    timestamp: int
    message: Any


@dataclass
class FileReport:
    path: Path
    status: str  # ok | truncated | missing | skipped (empty or headerless: no messages)
    listed: bool  # listed in metadata.yaml
    message_count: int = 0
    topic_counts: dict[str, int] = field(default_factory=dict)
    start_ns: int = 0
    end_ns: int = 0
    size: int = 0
    chunks: int = 0
    truncated_at: int | None = None
    problem: str | None = None
    scan: McapScan | None = None

    def describe(self) -> str:
        name = self.path.name
        if self.status == "missing":
            return f"{name}: MISSING (listed in metadata.yaml, not on disk)"
        if self.status == "skipped":
            return f"{name}: SKIPPED, {self.size} bytes: {self.problem}"
        text = f"{name}: {self.message_count} messages, {self.size} bytes"
        if not self.listed:
            text += " (not listed in metadata.yaml)"
        if self.status == "truncated":
            text += (f"; TRUNCATED: {self.problem}; recovered {self.message_count} messages in "
                     f"{self.chunks} complete chunks, up to byte {self.truncated_at} of {self.size}")
        return text


@dataclass
class TopicInfo:
    name: str
    type: str
    message_count: int
    qos: list[dict[str, Any]]
    type_hash: str = ""
    serialization_format: str = "cdr"
    schema_encoding: str = ""
    definition: str = ""


def _file_sort_key(path: Path) -> tuple:
    parsed = split_file_name(path.name)
    return (0, parsed[0], parsed[1]) if parsed else (1, path.name, 0)


def _fmt_time(ns: int) -> str:
    return datetime.fromtimestamp(ns / 1e9, tz=timezone.utc).strftime("%Y-%m-%d %H:%M:%S.%f UTC")


class Bag:
    """An opened bag (directory or single .mcap). See module doc."""

    def __init__(self, path: str | os.PathLike, registry: TypeRegistry | None = None,
                 verify: bool = False) -> None:
        self.path = Path(path)
        self.verify = verify  # read every record of complete files too (see mcapfile.scan)
        self.registry = registry or default_registry()
        self.metadata: BagInfo | None = None
        self.problems: list[str] = []
        self.files: list[FileReport] = []
        if not self.path.exists():
            raise BagError(f"{self.path}: no such bag (file or directory)")
        if self.path.is_dir():
            self.directory = self.path
            self._open_directory()
        else:
            self.directory = self.path.parent
            self._open_single(self.path)
        self._collect_topics()

    # -- opening ----------------------------------------------------------------
    def _open_single(self, path: Path) -> None:
        s = scan_file(path, verify=self.verify)
        self.files.append(self._report(path, s, listed=True))

    def _open_directory(self) -> None:
        self._read_directory_metadata()
        d = self.path
        present = sorted((p for p in d.iterdir() if p.suffix == ".mcap" and p.is_file()),
                         key=_file_sort_key)
        listed = [Path(f.path).name for f in self.metadata.files] if self.metadata else []
        if not present and not listed:
            others = [p.name for p in d.iterdir()]
            if any(n.endswith(".db3") for n in others):
                raise BagError(f"{d}: sqlite3 (.db3) bag; only MCAP storage is supported")
            raise BagError(f"{d}: not a bag: no .mcap files" + ("" if others else " (empty directory)"))
        for name in listed:
            p = d / name
            if not p.exists():
                self.files.append(FileReport(path=p, status="missing", listed=True))
                self.problems.append(f"{p.name} is listed in metadata.yaml but missing")
        skipped = []
        for p in present:
            try:
                s = scan_file(p, verify=self.verify)
            except HeaderlessFile as exc:
                skipped.append(exc)
                self._skip(p, exc, listed=p.name in listed)
                continue
            rep = self._report(p, s, listed=p.name in listed)
            if not rep.listed and self.metadata is not None:
                self.problems.append(f"{p.name} is not listed in metadata.yaml (recovered)")
            self.files.append(rep)
        if self.metadata is None and not self.readable_files and skipped:
            raise BagError(f"{d}: not a bag: no readable .mcap files and no {METADATA_FILE} "
                           f"({'; '.join(map(str, skipped))})")
        self.files.sort(key=lambda f: _file_sort_key(f.path))
        self._check_counts()
        self._check_one_recording()

    def _read_directory_metadata(self) -> None:
        meta_path = self.path / METADATA_FILE
        if not meta_path.exists():
            self.problems.append(f"{meta_path.name} missing; the bag was recovered from its files")
            return
        try:
            self.metadata = read_metadata(self.path)
        except BagError as exc:
            self.problems.append(f"{exc}; the bag was recovered from its files")
            return
        if self.metadata.storage_identifier not in ("mcap", ""):
            raise BagError(f"{meta_path}: storage {self.metadata.storage_identifier!r} is not "
                           f"supported (only mcap)")
        if self.metadata.compression_mode.lower() in ("file", "message"):
            raise BagError(f"{meta_path}: compression_mode "
                           f"{self.metadata.compression_mode!r} is not supported")

    def _skip(self, path: Path, exc: HeaderlessFile, listed: bool) -> None:
        """An empty or headerless split (a writer killed before its first flush): no messages."""
        size = path.stat().st_size
        problem = str(exc).removeprefix(f"{path}: ")
        self.files.append(FileReport(path=path, status="skipped", listed=listed, size=size,
                                     problem=problem))
        self.problems.append(f"{path.name} skipped: {problem}")
        log.warning("warning: %s: skipping %s: %s (`gargaml bag repair %s` removes it)",
                    self.path, path.name, problem, self.path)

    def _check_counts(self) -> None:
        if self.metadata is None:
            return
        by_name = {Path(f.path).name: f for f in self.metadata.files}
        for rep in self.files:
            m = by_name.get(rep.path.name)
            if m is not None and rep.status == "ok" and m.message_count and \
                    m.message_count != rep.message_count:
                self.problems.append(f"{rep.path.name}: metadata.yaml says {m.message_count} "
                                     f"messages, the file holds {rep.message_count}")

    def _check_one_recording(self) -> None:
        """Every split carries its recording's id (writer.RECORDING_ID): splits of two recordings,
        copied together, are damage even when their run ids and counts agree."""
        ids: dict[str, list[str]] = {}
        listed = self.metadata.custom_data.get(RECORDING_ID) if self.metadata else None
        if listed:
            ids[listed] = [METADATA_FILE]
        for rep in self.files:
            rid = embedded_custom_data(rep.scan).get(RECORDING_ID)
            if rid:
                ids.setdefault(rid, []).append(rep.path.name)
        if len(ids) > 1:
            groups = "; ".join(f"{', '.join(names)} ({rid})" for rid, names in ids.items())
            self.problems.append(f"files of {len(ids)} different recordings put together: {groups}")

    def _report(self, path: Path, s: McapScan, listed: bool) -> FileReport:
        if s.profile != "ros2":
            self.problems.append(f"{path.name}: MCAP profile {s.profile!r}, not ros2 "
                                 f"(not written as a ROS 2 bag)")
        for ch in s.channels.values():
            if ch.message_encoding != "cdr":
                self.problems.append(f"{path.name}: topic {ch.topic} is {ch.message_encoding!r}-"
                                     f"encoded, not cdr")
        rep = FileReport(path=path, status="ok" if s.complete else "truncated", listed=listed,
                         message_count=s.message_count, topic_counts=s.topic_counts(),
                         start_ns=s.start_ns, end_ns=s.end_ns, size=s.size, chunks=s.chunks,
                         truncated_at=None if s.complete else s.truncated_at,
                         problem=s.problem, scan=s)
        if not s.complete:
            self.problems.append(f"{path.name} is truncated: {s.problem}")
        return rep

    def _collect_topics(self) -> None:
        meta_topics = {t.name: t for t in self.metadata.topics} if self.metadata else {}
        topics: dict[str, TopicInfo] = {}
        for rep in self.files:
            if rep.scan is None:
                continue
            for cid, ch in rep.scan.channels.items():
                n = rep.scan.counts.get(cid, 0)
                t = topics.get(ch.topic)
                if t is None:
                    m = meta_topics.get(ch.topic)
                    qos = m.qos if m else parse_qos_yaml(ch.metadata.get("offered_qos_profiles"))
                    topics[ch.topic] = TopicInfo(
                        name=ch.topic, type=ch.schema_name, message_count=n, qos=qos,
                        type_hash=(m.type_description_hash if m else "")
                        or ch.metadata.get("topic_type_hash", ""),
                        serialization_format=ch.message_encoding,
                        schema_encoding=ch.schema_encoding, definition=ch.schema_data)
                else:
                    if t.type != ch.schema_name:
                        raise BagError(f"{rep.path}: topic {ch.topic} has type {ch.schema_name!r} "
                                       f"here but {t.type!r} in an earlier file")
                    t.message_count += n
        for name, m in meta_topics.items():  # topics registered without messages
            if name not in topics:
                topics[name] = TopicInfo(name=name, type=m.type, message_count=0, qos=m.qos,
                                         type_hash=m.type_description_hash,
                                         serialization_format=m.serialization_format)
        self.topics = topics

    # -- properties ----------------------------------------------------------------
    @property
    def readable_files(self) -> list[FileReport]:
        return [f for f in self.files if f.status in ("ok", "truncated")]

    @property
    def message_count(self) -> int:
        return sum(f.message_count for f in self.readable_files)

    @property
    def start_ns(self) -> int:
        starts = [f.start_ns for f in self.readable_files if f.message_count]
        return min(starts) if starts else 0

    @property
    def end_ns(self) -> int:
        ends = [f.end_ns for f in self.readable_files if f.message_count]
        return max(ends) if ends else 0

    @property
    def duration_ns(self) -> int:
        return self.end_ns - self.start_ns if self.message_count else 0

    @property
    def compression(self) -> str:
        kinds = set()
        for f in self.readable_files:
            if f.scan:
                kinds |= f.scan.compression
        kinds.discard("none") if len(kinds) > 1 else None
        return ", ".join(sorted(kinds)) or "none"

    @property
    def damaged(self) -> bool:
        return bool(self.problems)

    @property
    def healthy_directory(self) -> bool:
        return (self.path.is_dir() and self.metadata is not None and not self.problems
                and all(f.status == "ok" and f.listed for f in self.files))

    # -- messages -------------------------------------------------------------------
    def messages(self, topics: Iterable[str] | None = None, raw: bool = False) -> Iterator[BagMessage]:
        """Iterate (topic, type, timestamp, msg) over the bag; raw=True gives CDR bytes.

        A healthy directory is read with AnyReader (timestamp order across files);
        otherwise each readable file in turn (file order within a file)."""
        wanted = set(topics) if topics is not None else None
        if not raw:
            self._check_decodable(wanted)
        if self.healthy_directory:
            yield from self._anyreader_messages(self.path, wanted, raw, self.readable_files)
            return
        for rep in self.readable_files:
            if rep.status == "ok" and rep.scan.profile == "ros2":
                yield from self._anyreader_messages(rep.path, wanted, raw, [rep])
            else:
                yield from self._recovered_messages(rep, wanted, raw)

    __iter__ = messages

    def _check_decodable(self, wanted: set[str] | None) -> None:
        for rep in self.readable_files:
            for ch in rep.scan.channels.values():
                if wanted is not None and ch.topic not in wanted:
                    continue
                if ch.message_encoding != "cdr":
                    raise BagError(f"{rep.path}: topic {ch.topic} has message encoding "
                                   f"{ch.message_encoding!r}, not cdr: not a ROS 2 recording "
                                   f"(read it with raw=True)")
                if ch.schema_encoding not in ("ros2msg", "ros2idl", ""):
                    raise BagError(f"{rep.path}: topic {ch.topic} type {ch.schema_name!r} has a "
                                   f"{ch.schema_encoding!r} schema, not a ROS 2 definition")
                if not ch.schema_data and not self.registry_knows(ch.schema_name):
                    raise BagError(f"{rep.path}: topic {ch.topic}: no definition of "
                                   f"{ch.schema_name!r} in the bag and the type is not known here")

    def registry_knows(self, msgtype: str) -> bool:
        try:
            self.registry.ensure(msgtype)
            return True
        except BagError:
            return False

    def _anyreader_messages(self, path: Path, wanted: set[str] | None, raw: bool,
                            reps: list[FileReport]) -> Iterator[BagMessage]:
        from rosbags.highlevel import AnyReader

        try:
            reader = AnyReader([path], default_typestore=self.registry.typestore)
            reader.open()
        except Exception as exc:
            # rosbags refuses the bag (e.g. a type hash it computes differently): read the
            # files with the record walker and our own typestore instead
            self.problems.append(f"{path.name}: rosbags AnyReader refused it ({one_line(exc)}); "
                                 f"read with the MCAP record reader")
            for rep in reps:
                yield from self._recovered_messages(rep, wanted, raw)
            return
        try:
            conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
            if not conns:
                return
            for conn, ts, data in reader.messages(connections=conns):
                if raw:
                    yield BagMessage(conn.topic, conn.msgtype, ts, bytes(data))
                else:
                    msg = _decode(reader.deserialize, data, conn.msgtype, path, conn.topic, ts)
                    yield BagMessage(conn.topic, conn.msgtype, ts, msg)
        except BagError:
            raise
        except Exception as exc:
            raise BagError(f"{path}: read failed: {type(exc).__name__}: {one_line(exc)} "
                           f"(`gargaml bag repair` keeps what is intact)") from None
        finally:
            reader.close()

    def _typestore_for(self, rep: FileReport):
        from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

        store = get_typestore(Stores.EMPTY)
        types: dict[str, Any] = {}
        for ch in rep.scan.channels.values():
            try:
                if ch.schema_encoding == "ros2msg" and ch.schema_data:
                    types.update(get_types_from_msg(ch.schema_data, ch.schema_name))
                elif ch.schema_encoding == "ros2idl" and ch.schema_data:
                    sep = "=" * 80 + "\n"
                    for part in ch.schema_data.split(sep):
                        if part.startswith("IDL: "):
                            part = part.split("\n", 1)[1]
                        if part.strip():
                            types.update(get_types_from_idl(part))
                else:
                    self.registry.ensure(ch.schema_name)
                    types.update({k: v for k, v in self.registry.typestore.fielddefs.items()})
            except BagError:
                raise
            except Exception as exc:
                raise BagError(f"{rep.path}: definition of {ch.schema_name!r} (topic {ch.topic}) "
                               f"does not parse: {one_line(exc)}") from None
        try:
            store.register(types)
        except Exception as exc:
            raise BagError(f"{rep.path}: inconsistent type definitions: {one_line(exc)}") from None
        return store

    def _recovered_messages(self, rep: FileReport, wanted: set[str] | None, raw: bool) -> Iterator[BagMessage]:
        store = None if raw else self._typestore_for(rep)
        for ch, ts, _seq, data in iter_records(rep.path):
            if wanted is not None and ch.topic not in wanted:
                continue
            if raw:
                yield BagMessage(ch.topic, ch.schema_name, ts, data)
            else:
                msg = _decode(store.deserialize_cdr, data, ch.schema_name, rep.path, ch.topic, ts)
                yield BagMessage(ch.topic, ch.schema_name, ts, msg)

    # -- reporting ---------------------------------------------------------------------
    def report(self) -> str:
        """Human-readable summary (like `ros2 bag info`) plus a recovery report."""
        lines = [f"Bag:               {self.path}"]
        if self.metadata is not None:
            lines.append(f"Format:            rosbag2 v{self.metadata.version}, storage "
                         f"{self.metadata.storage_identifier or '?'}, ros_distro "
                         f"{self.metadata.ros_distro or '?'}")
        lines.append(f"Files:             {len(self.files)}")
        for f in self.files:
            lines.append(f"  {f.describe()}")
        lines.append(f"Compression:       {self.compression} (chunks)")
        lines.append(f"Duration:          {self.duration_ns / 1e9:.3f} s")
        if self.message_count:
            lines.append(f"Start:             {_fmt_time(self.start_ns)} ({self.start_ns})")
            lines.append(f"End:               {_fmt_time(self.end_ns)} ({self.end_ns})")
        lines.append(f"Messages:          {self.message_count}")
        lines.append(f"Topics:            {len(self.topics)}")
        width = max([len(t) for t in self.topics] or [0])
        for t in sorted(self.topics.values(), key=lambda t: t.name):
            lines.append(f"  {t.name:<{width}}  {t.type}  {t.message_count} msgs  "
                         f"serialization {t.serialization_format}")
        if self.metadata is not None and self.metadata.custom_data:
            lines.append("Custom data:       " + ", ".join(
                f"{k}={v}" for k, v in sorted(self.metadata.custom_data.items())))
        if self.problems:
            lines.append("Recovery report:   DAMAGED bag, what could be read was recovered")
            for p in self.problems:
                lines.append(f"  - {p}")
            lines.append("  (`gargaml bag repair DIR` rewrites metadata.yaml and damaged files, deletes empty ones)")
        else:
            lines.append("Recovery report:   bag is complete")
        return "\n".join(lines)


def _decode(deserialize, data, msgtype: str, path, topic: str, ts: int):
    """deserialize(data, msgtype), any failure a BagError naming the file, topic and time."""
    try:
        return deserialize(data, msgtype)
    except Exception as exc:
        raise BagError(f"{path}: cannot decode a {msgtype} message on {topic} at {ts}: "
                       f"{one_line(exc)}") from None


def open_bag(path: str | os.PathLike, registry: TypeRegistry | None = None,
             verify: bool = False) -> Bag:
    """Open a bag directory or a single .mcap file (BagError if it is not a readable bag).

    verify=True reads every record of the complete files as well, so damage their summary
    hides (a corrupt chunk) is found when opening, not when reading that chunk."""
    return Bag(path, registry=registry, verify=verify)


def read_messages(path: str | os.PathLike, topics: Iterable[str] | None = None,
                  raw: bool = False) -> Iterator[BagMessage]:
    """Shorthand: iterate (topic, type, timestamp, msg) of the bag at `path`."""
    yield from open_bag(path).messages(topics=topics, raw=raw)


__all__ = ["Bag", "BagMessage", "FileReport", "TopicInfo", "open_bag", "read_messages", "ChannelInfo"]

"""BagWriter: rosbag2 directories with MCAP storage, as ROS 2 Jazzy writes them.

Layout of a bag directory ``<dir>/`` (name = the directory's name)::

    <dir>/metadata.yaml       rosbag2 bag information, version 9
    <dir>/<name>_0.mcap       one MCAP file per split (zstd-compressed chunks)
    <dir>/<name>_1.mcap
    ...

Each MCAP file is self-contained like rosbag2's: profile ``ros2``, one schema per
type (encoding ``ros2msg``, the full definition with dependencies), one channel
per topic (``cdr``, metadata ``offered_qos_profiles`` + ``topic_type_hash``),
messages in chunks, a ``rosbag2`` metadata record (``serialized_metadata``),
summary and footer. metadata.yaml is rewritten atomically each time a file is
closed (`split()` / `close()`), listing exactly the closed files, so a writer
killed at any moment leaves a directory that `ros2 bag info/play` open (up to
the last split) and that `gargaml bag info/repair` recover further.

The MCAP bytes are written with the maintained `mcap` package writer; the
metadata.yaml is ours (see metadata.py for the format).
"""
from __future__ import annotations

import os
import re
import secrets
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer as McapWriter

from .definitions import TypeRegistry, default_registry, normalize_type
from .errors import BagError, BagNotEmpty
from .mcapfile import has_footer, scan as scan_file
from .metadata import (METADATA_FILE, RECORDING_ID, BagInfo, FileInfo, TopicMeta, embedded_custom_data,
                       read_metadata, write_metadata)
from .qos import normalize_qos_list, parse_qos_yaml, qos_yaml

#: mcap C++ writer default chunk size (what rosbag2's MCAP plugin uses by default)
DEFAULT_CHUNK_SIZE = 768 * 1024
LIBRARY = "gargaml_learner.bag (python mcap writer)"
_FILE_RE = re.compile(r"^(?P<name>.+)_(?P<index>\d+)\.mcap$")


def bag_file_name(name: str, index: int) -> str:
    return f"{name}_{index}.mcap"


def split_file_name(filename: str) -> tuple[str, int] | None:
    """'<name>_<N>.mcap' -> (name, N); None for other names."""
    m = _FILE_RE.match(filename)
    return (m.group("name"), int(m.group("index"))) if m else None


def _split_files(directory: Path) -> tuple[dict[int, Path], str]:
    """The bag's ``<name>_<N>.mcap`` files by N, and the bag name (the directory's if none)."""
    files, names = {}, set()
    for p in directory.iterdir():
        parsed = split_file_name(p.name)
        if parsed:
            files[parsed[1]] = p
            names.add(parsed[0])
    if len(names) > 1:
        raise BagError(f"{directory}: files of several bags ({', '.join(sorted(names))})")
    return files, (names.pop() if names else directory.resolve().name)


def _recording_id(meta: BagInfo | None, first: Path | None) -> str | None:
    """The recording id of a bag being resumed: metadata.yaml's, else its first split's."""
    if meta is not None and meta.custom_data.get(RECORDING_ID):
        return meta.custom_data[RECORDING_ID]
    if first is None or not has_footer(first):
        return None
    return embedded_custom_data(scan_file(first)).get(RECORDING_ID)


def _check_complete(path: Path):
    """The scan of a split that a resumed bag keeps; BagError if it is incomplete."""
    if not has_footer(path):
        raise BagError(f"{path}: incomplete (no footer); it cannot be kept. Resume from an "
                       f"earlier checkpoint or run `gargaml bag repair`")
    s = scan_file(path)
    if not s.complete:
        raise BagError(f"{path}: incomplete ({s.problem}); it cannot be kept")
    return s


@dataclass
class Topic:
    """A registered topic (returned by `BagWriter.add_topic`, accepted by `write`)."""

    name: str
    type: str
    qos: list[dict[str, Any]]
    type_hash: str
    schema_encoding: str
    definition: str
    count: int = 0  # messages in closed files
    _channel: int = 0  # channel id in the current file (0: not registered there)
    _file_count: int = 0  # messages in the current file
    _seq: int = 0


class BagWriter:
    """Write a rosbag2 (MCAP, metadata v9) bag directory.

    ``BagWriter(directory)`` creates the directory (refused if it exists and is not
    empty, unless ``overwrite=True``, which removes only bag files). Register
    topics with `add_topic(name, 'pkg/msg/Type', qos)`, then `write(topic, msg)`
    where msg is CDR bytes (fast path) or an rclpy / rosbags message object.
    `split()` closes the current file (next one opens on the next write);
    `close()` closes everything. Use as a context manager.
    """

    def __init__(self, directory: str | os.PathLike, *, overwrite: bool = False,
                 compression: str = "zstd", chunk_size: int = DEFAULT_CHUNK_SIZE,
                 custom_data: dict[str, str] | None = None,
                 registry: TypeRegistry | None = None, name: str | None = None,
                 fsync: bool = True, _resume: bool = False) -> None:
        self.directory = Path(directory)
        self.name = name or self.directory.resolve().name
        if compression not in ("zstd", "lz4", "none", ""):
            raise BagError(f"unsupported chunk compression {compression!r} (zstd, lz4 or none)")
        self._compression = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}.get(
            compression, CompressionType.NONE)
        self.chunk_size = int(chunk_size)
        self.registry = registry or default_registry()
        self.fsync = fsync
        self.info = BagInfo(custom_data={str(k): str(v) for k, v in (custom_data or {}).items()})
        self._topics: dict[str, Topic] = {}
        self._index = 0  # index of the next/current file
        self._fh = None
        self._mcap: McapWriter | None = None
        self._schemas: dict[str, int] = {}
        self._file_start = 0
        self._file_end = 0
        self._file_count = 0
        self._closed = False
        if not _resume:
            self._prepare_directory(overwrite)
            self.info.custom_data.setdefault(RECORDING_ID, secrets.token_hex(8))

    # -- set-up ---------------------------------------------------------------
    def _prepare_directory(self, overwrite: bool) -> None:
        d = self.directory
        if d.exists() and not d.is_dir():
            raise BagError(f"{d}: exists and is not a directory")
        if d.exists() and any(d.iterdir()):
            if not overwrite:
                raise BagNotEmpty(f"{d}: exists and is not empty (not overwriting a bag)")
            others = [p.name for p in d.iterdir()
                      if not (p.suffix == ".mcap" or p.name.startswith(METADATA_FILE))]
            if others:
                raise BagError(f"{d}: holds files that are not part of a bag ({', '.join(others[:5])}); "
                               f"refusing to overwrite")
            for p in d.iterdir():
                p.unlink()
        d.mkdir(parents=True, exist_ok=True)

    @classmethod
    def open_for_resume(cls, directory: str | os.PathLike, keep_files: int, **kwargs: Any) -> "BagWriter":
        """Continue a bag written by an interrupted run.

        Keeps the first `keep_files` files (``<name>_0.mcap`` .. ``<name>_{n-1}.mcap``,
        which must be complete), deletes every later file (the partial file of the
        killed run and anything written after the checkpoint), rewrites metadata.yaml
        for the kept files and continues numbering at ``n``. Topics of the kept files
        stay registered (same QoS/type), so nothing is duplicated or lost when the
        run continues from the checkpoint that recorded ``keep_files`` (the value
        `split()` returned).
        """
        directory = Path(directory)
        keep_files = int(keep_files)
        files, name = cls.check_resumable(directory, keep_files, kwargs.get("name"))
        if not directory.exists():
            return cls(directory, **kwargs)
        kwargs.pop("name", None)
        old_meta = None
        if (directory / METADATA_FILE).exists():
            try:
                old_meta = read_metadata(directory)
            except BagError:
                old_meta = None
        kwargs.setdefault("custom_data", old_meta.custom_data if old_meta else None)
        writer = cls(directory, name=name, _resume=True, **kwargs)
        recording = _recording_id(old_meta, files.get(0))
        if recording:  # the continued bag stays one recording
            writer.info.custom_data[RECORDING_ID] = recording
        old_qos = {t.name: t.qos for t in (old_meta.topics if old_meta else [])}
        for i in range(keep_files):
            writer._keep_file(files[i], old_qos)
        # metadata first: killed in between, the later files are merely unlisted (tolerated),
        # never listed and missing
        writer._index = keep_files
        writer._write_metadata()
        for i, path in sorted(files.items()):
            if i >= keep_files:
                path.unlink()
        for p in directory.iterdir():
            if p.name.endswith(".tmp"):
                p.unlink()
        for t in writer._topics.values():
            t._seq = t.count  # sequence numbers continue as in an uninterrupted run
        return writer

    @staticmethod
    def check_resumable(directory: str | os.PathLike, keep_files: int,
                        name: str | None = None) -> tuple[dict[int, Path], str]:
        """What `open_for_resume(directory, keep_files)` would refuse, checked without writing
        anything (a resumed run asks before it starts a simulator): the first `keep_files`
        splits must all be there and complete. Returns the splits by index and the bag name."""
        directory = Path(directory)
        if keep_files < 0:
            raise BagError(f"keep_files must be >= 0, got {keep_files}")
        if not directory.exists():
            if keep_files:
                raise BagError(f"{directory}: does not exist, cannot keep {keep_files} files")
            return {}, name or directory.name
        if not directory.is_dir():
            raise BagError(f"{directory}: not a directory")
        files, found = _split_files(directory)
        name = name or found
        missing = [i for i in range(keep_files) if i not in files]
        if missing:
            raise BagError(f"{directory}: cannot keep {keep_files} files, "
                           f"{bag_file_name(name, missing[0])} is missing")
        for i in range(keep_files):
            _check_complete(files[i])
        return files, name

    def _keep_file(self, path: Path, old_qos: dict[str, list]) -> None:
        """List a complete file of the interrupted run and register its topics."""
        s = _check_complete(path)
        self.info.files.append(FileInfo(
            path=path.name, starting_time_ns=s.start_ns,
            duration_ns=max(0, s.end_ns - s.start_ns), message_count=s.message_count))
        for cid, ch in sorted(s.channels.items()):
            qos = old_qos.get(ch.topic) or parse_qos_yaml(ch.metadata.get("offered_qos_profiles"))
            t = self._topics.get(ch.topic)
            if t is None:
                t = self._add_topic_meta(ch.topic, ch.schema_name, qos, ch.schema_encoding,
                                         ch.schema_data, ch.metadata.get("topic_type_hash"))
            t.count += s.counts.get(cid, 0)

    # -- topics ---------------------------------------------------------------
    def _add_topic_meta(self, name: str, msgtype: str, qos: list, encoding: str | None,
                        definition: str | None, type_hash: str | None) -> Topic:
        if not encoding or not definition:
            encoding, definition = self.registry.definition(msgtype)
        if not type_hash:
            type_hash = self.registry.rihs01(msgtype)
        t = Topic(name=name, type=msgtype, qos=qos, type_hash=type_hash,
                  schema_encoding=encoding, definition=definition)
        self._topics[name] = t
        if self._mcap is not None:
            self._register_in_file(t)
        return t

    def add_topic(self, name: str, msgtype: str, qos: Any = None) -> Topic:
        """Register a topic: name, type 'pkg/msg/Type', offered QoS (rclpy QoSProfile, rosbags
        Qos, Jazzy dict, or a list of them; None = default publisher). Returns a handle for
        `write`. Registering the same topic again returns the existing handle."""
        if self._closed:
            raise BagError(f"{self.directory}: writer is closed")
        if not name.startswith("/"):
            raise BagError(f"topic name {name!r} must be absolute (start with '/')")
        msgtype = normalize_type(msgtype)
        existing = self._topics.get(name)
        if existing is not None:
            if existing.type != msgtype:
                raise BagError(f"topic {name} already registered with type {existing.type}, "
                               f"not {msgtype}")
            return existing
        self.registry.ensure(msgtype)
        return self._add_topic_meta(name, msgtype, normalize_qos_list(qos), None, None, None)

    @property
    def topics(self) -> dict[str, Topic]:
        return dict(self._topics)

    # -- files ----------------------------------------------------------------
    @property
    def current_path(self) -> Path:
        return self.directory / bag_file_name(self.name, self._index)

    @property
    def closed_files(self) -> int:
        """Number of complete files (what to pass as keep_files when resuming)."""
        return len(self.info.files)

    def _open_file(self) -> None:
        path = self.current_path
        try:
            self._fh = open(path, "xb")
        except FileExistsError:
            raise BagError(f"{path}: exists already, not overwriting") from None
        self._mcap = McapWriter(self._fh, chunk_size=self.chunk_size, compression=self._compression)
        self._mcap.start(profile="ros2", library=LIBRARY)
        self._schemas = {}
        self._file_count = 0
        for t in self._topics.values():
            t._channel = 0
            t._file_count = 0
        for t in self._topics.values():
            self._register_in_file(t)

    def _register_in_file(self, t: Topic) -> None:
        assert self._mcap is not None
        sid = self._schemas.get(t.type)
        if sid is None:
            sid = self._mcap.register_schema(t.type, t.schema_encoding, t.definition.encode("utf-8"))
            self._schemas[t.type] = sid
        t._channel = self._mcap.register_channel(
            topic=t.name, message_encoding="cdr", schema_id=sid,
            metadata={"offered_qos_profiles": qos_yaml(t.qos), "topic_type_hash": t.type_hash})

    def write(self, topic: str | Topic, msg: Any, timestamp: int | None = None) -> None:
        """Write one message: CDR bytes (bytes/bytearray/memoryview) or a message object.

        timestamp: nanoseconds since the epoch (default: now), the rosbag2 receive time.
        """
        t = topic if isinstance(topic, Topic) else self._topics.get(topic)
        if t is None:
            raise BagError(f"topic {topic!r} is not registered (add_topic first)")
        if self._mcap is None:
            if self._closed:
                raise BagError(f"{self.directory}: writer is closed")
            self._open_file()
        if not isinstance(msg, (bytes, bytearray, memoryview)):
            msg = self.registry.serialize(msg, t.type)
        if timestamp is None:
            timestamp = time.time_ns()
        if self._file_count == 0:
            self._file_start = self._file_end = timestamp
        elif timestamp < self._file_start:
            self._file_start = timestamp
        elif timestamp > self._file_end:
            self._file_end = timestamp
        t._seq += 1
        self._mcap.add_message(t._channel, timestamp, msg, timestamp, t._seq)
        t._file_count += 1
        self._file_count += 1

    def _pending_info(self) -> BagInfo:
        """Metadata of closed files plus the file about to be closed."""
        info = BagInfo(files=list(self.info.files), custom_data=self.info.custom_data)
        if self._file_count:
            info.files.append(FileInfo(self.current_path.name, self._file_start,
                                       self._file_end - self._file_start, self._file_count))
        info.topics = [TopicMeta(t.name, t.type, t.qos, t.type_hash, t.count + t._file_count)
                       for t in self._topics.values()]
        return info

    def split(self) -> int:
        """Close the current file (if it holds messages) and rewrite metadata.yaml.

        The next write opens ``<name>_<N+1>.mcap``. Returns the number of complete
        files, the value to give `open_for_resume(keep_files=...)`.
        """
        if self._mcap is None:
            if not self._closed and not (self.directory / METADATA_FILE).exists():
                self._write_metadata()
            return self.closed_files
        if self._file_count == 0:
            return self.closed_files  # nothing to close; keep the open (empty) file
        info = self._pending_info()
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": info.dump(top_level=False)})
        self._mcap.finish()
        self._fh.flush()
        if self.fsync:
            os.fsync(self._fh.fileno())
        self._fh.close()
        self._fh = None
        self._mcap = None
        self.info.files = info.files
        for t in self._topics.values():
            t.count += t._file_count
            t._file_count = 0
            t._channel = 0
        self._file_count = 0
        self._index += 1
        self._write_metadata()
        return self.closed_files

    def _write_metadata(self) -> None:
        self.info.topics = [TopicMeta(t.name, t.type, t.qos, t.type_hash, t.count)
                            for t in self._topics.values()]
        write_metadata(self.directory, self.info)

    def close(self) -> None:
        """Close the current file and write the final metadata.yaml."""
        if self._closed:
            return
        if self._mcap is not None and self._file_count == 0:
            # an opened file without messages: drop it rather than leave an empty file
            self._fh.close()
            self._fh = None
            self._mcap = None
            self.current_path.unlink(missing_ok=True)
        self.split()
        self._write_metadata()
        self._closed = True

    def abort(self) -> None:
        """Close the open file without summary (as a crash would); metadata.yaml stays as is."""
        if self._fh is not None:
            self._fh.close()
        self._fh = None
        self._mcap = None
        self._closed = True

    def topic_message_counts(self) -> dict[str, int]:
        """Messages per topic so far (closed files and the open one)."""
        return {name: t.count + t._file_count for name, t in self._topics.items()}

    @property
    def message_count(self) -> int:
        return self.info.message_count + self._file_count

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()

"""What an MCAP file holds, also when it is damaged.

`scan(path)` tells whether a file is complete (footer + summary) and what it
holds. A complete file is described from its summary (`mcap.reader`); a file
without one (a writer killed mid-file) is read with `mcap.stream_reader.
StreamReader` up to the first record that is cut off or corrupt, so everything
up to the last complete chunk is recovered (a chunk counts whole or not at all;
its CRC is checked). `iter_records` yields the messages of such a file.

What the library does not do, and this module adds: telling a split that a
killed writer left without even a header (`HeaderlessFile`, skipped by the
readers) from a file that is not MCAP at all, and saying where and why a
damaged file stops.
"""
from __future__ import annotations

import hashlib
import mmap
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

from mcap.records import (AttachmentIndex, Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Message,
                          Metadata, MetadataIndex, Schema, Statistics, SummaryOffset)
from mcap.opcode import Opcode
from mcap.stream_reader import StreamReader, breakup_chunk

from .errors import BagError, one_line

MAGIC = b"\x89MCAP0\r\n"
OP_FOOTER = 0x02
_FOOTER = struct.Struct("<BQQQI")  # opcode, length, summary_start, summary_offset_start, summary_crc
_FOOTER_SIZE = _FOOTER.size
_RECORD_HEAD = struct.Struct("<BQ")  # opcode, length
_KNOWN_OPCODES = frozenset(int(op) for op in Opcode)


class HeaderlessFile(BagError):
    """A file that is empty or ends before its MCAP header is complete: a split whose writer
    was killed before it flushed anything. It holds no messages; readers skip it."""


@dataclass
class ChannelInfo:
    id: int
    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    schema_data: str
    metadata: dict[str, str]


@dataclass
class McapScan:
    path: Path
    size: int
    profile: str = ""
    library: str = ""
    complete: bool = False
    channels: dict[int, ChannelInfo] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)
    start_ns: int = 0
    end_ns: int = 0
    chunks: int = 0
    compression: set[str] = field(default_factory=set)
    truncated_at: int | None = None  # end of the last complete record (damaged files)
    problem: str | None = None  # why reading stopped early
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    duplicate_chunks: int = 0  # chunks found twice, read once

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())

    def topic_counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for cid, n in self.counts.items():
            ch = self.channels.get(cid)
            if ch is not None:
                out[ch.topic] = out.get(ch.topic, 0) + n
        return out

    def count_message(self, channel_id: int, log_time: int) -> None:
        if self.message_count == 0:
            self.start_ns = self.end_ns = log_time
        else:
            self.start_ns = min(self.start_ns, log_time)
            self.end_ns = max(self.end_ns, log_time)
        self.counts[channel_id] = self.counts.get(channel_id, 0) + 1


def _channel_info(channel: Channel, schema: Schema | None) -> ChannelInfo:
    return ChannelInfo(
        id=channel.id, topic=channel.topic, message_encoding=channel.message_encoding,
        schema_name=schema.name if schema else "", schema_encoding=schema.encoding if schema else "",
        schema_data=bytes(schema.data).decode("utf-8", "replace") if schema else "",
        metadata=dict(channel.metadata))


def _check_start(path: Path, size: int, head: bytes) -> None:
    """BagError unless `head` (the first bytes) can start an MCAP file."""
    if size == 0:
        raise HeaderlessFile(f"{path}: empty file (0 bytes), not an MCAP file")
    if len(head) < len(MAGIC) and MAGIC.startswith(head):
        raise HeaderlessFile(f"{path}: only {len(head)} bytes of the MCAP magic (a split whose "
                             f"writer was killed before it wrote its header)")
    if head[:len(MAGIC)] != MAGIC:
        raise BagError(f"{path}: not an MCAP file (bad magic {head[:8]!r})")


def _raise_for_header(path: Path, view: mmap.mmap, size: int, exc: Exception) -> None:
    """The first record after the magic did not read: cut off (killed writer) or corrupt."""
    start = len(MAGIC)
    cut = size - start < _RECORD_HEAD.size or \
        _RECORD_HEAD.unpack_from(view, start)[1] > size - start - _RECORD_HEAD.size
    if cut:
        raise HeaderlessFile(f"{path}: the file ends inside its MCAP header ({size} bytes; a split "
                             f"whose writer was killed before it wrote its header)")
    raise BagError(f"{path}: not an MCAP file (corrupt header record: {type(exc).__name__}: {one_line(exc)})")


def _damage(view: mmap.mmap, end: int, size: int, exc: Exception) -> str:
    """Why reading stopped at byte `end` (the end of the last complete record)."""
    remaining = size - end
    if remaining == 0:
        return "file ends without footer (writer did not close it)"
    if remaining < _RECORD_HEAD.size:
        return "file ends inside a record header"
    op, length = _RECORD_HEAD.unpack_from(view, end)
    if length > remaining - _RECORD_HEAD.size:
        return f"record (opcode {op:#04x}, {length} bytes) at byte {end} is cut off: file has {size} bytes"
    return f"corrupt record (opcode {op:#04x}) at byte {end}: {type(exc).__name__}: {one_line(exc)}"


def _check_framing(view: mmap.mmap, start: int, stop: int, record) -> None:
    """ValueError for what the StreamReader skips or reads without complaint in a damaged file:
    a record of unknown opcode (zeroed bytes read as opcode 0x00; a flipped opcode byte) and a
    chunk record longer than its fields (a zeroed chunk body reads as an empty chunk). Without
    this check a reader would skip the damage and go on after a hole. (Unknown records are
    legal MCAP, for later versions; only a file without a usable summary is walked here.)"""
    pos = start
    while pos < stop:
        op, length = _RECORD_HEAD.unpack_from(view, pos)
        if op not in _KNOWN_OPCODES:
            raise ValueError(f"unknown opcode {op:#04x} at byte {pos}")
        last, pos = length, pos + _RECORD_HEAD.size + length
    if isinstance(record, Chunk):
        fields = 8 + 8 + 8 + 4 + 4 + len(record.compression.encode()) + 8 + len(record.data)
        if last != fields:
            raise ValueError(f"chunk record of {last} bytes holds {fields} bytes of fields")


#: records that only the summary section holds (MCAP spec); in the data section they are damage
_SUMMARY_ONLY = (AttachmentIndex, ChunkIndex, MetadataIndex, Statistics, SummaryOffset)


class _Records:
    """Turns the StreamReader's records into scan entries and messages, a chunk at a time."""

    def __init__(self, scan: McapScan) -> None:
        self.scan = scan
        self.schemas: dict[int, Schema] = {}
        self.chunk_digests: set[bytes] = set()
        self.in_summary = False  # after DataEnd: copies of what came before, not trusted
        self.header_seen = False

    def take(self, record) -> list[tuple[ChannelInfo, int, int, bytes]]:
        scan = self.scan
        if isinstance(record, DataEnd):
            # the file is walked because its summary is unusable: its schemas and channels
            # are repeats of the data section's and may be the damaged part
            self.in_summary = True
        elif self.in_summary:
            return []
        elif isinstance(record, _SUMMARY_ONLY) or (isinstance(record, Header) and self.header_seen):
            # e.g. a chunk whose opcode byte flipped to 0x0e: read on, it would leave a hole
            raise ValueError(f"a {type(record).__name__} record inside the data section")
        elif isinstance(record, Header):
            scan.profile, scan.library = record.profile, record.library
            self.header_seen = True
        elif isinstance(record, Metadata):
            scan.metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Chunk):
            # a chunk written twice (a damaged copy) would repeat its messages: read it once
            digest = hashlib.blake2b(record.data, digest_size=16).digest()
            if digest in self.chunk_digests:
                scan.duplicate_chunks += 1
                return []
            messages = self._apply(breakup_chunk(record, validate_crc=True))
            self.chunk_digests.add(digest)
            scan.chunks += 1
            scan.compression.add(record.compression or "none")
            return messages
        elif isinstance(record, (Schema, Channel, Message)):
            return self._apply([record])
        return []

    def _apply(self, records: list) -> list[tuple[ChannelInfo, int, int, bytes]]:
        """Schemas, channels and messages of one chunk; nothing is kept if one of them is bad."""
        schemas, channels = dict(self.schemas), dict(self.scan.channels)
        messages = []
        for r in records:
            if isinstance(r, Schema):
                schemas[r.id] = r
            elif isinstance(r, Channel):
                channels[r.id] = _channel_info(r, schemas.get(r.schema_id))
            elif isinstance(r, Message):
                ch = channels.get(r.channel_id)
                if ch is None:
                    raise ValueError(f"message on unknown channel {r.channel_id}")
                messages.append((ch, r.log_time, r.sequence, r.data))
        self.schemas, self.scan.channels = schemas, channels
        for cid in channels:
            self.scan.counts.setdefault(cid, 0)
        for ch, log_time, _seq, _data in messages:
            self.scan.count_message(ch.id, log_time)
        return messages


def _walk(path: Path, view: mmap.mmap, scan: McapScan) -> Iterator[tuple[ChannelInfo, int, int, bytes]]:
    # record_size_limit: no record is longer than the file; a damaged length must not make
    # the reader allocate more
    records = StreamReader(view, emit_chunks=True, validate_crcs=True,
                           record_size_limit=scan.size).records
    taker = _Records(scan)
    end, last = len(MAGIC), None
    while True:
        try:
            record = next(records)
            _check_framing(view, end, view.tell(), record)
            messages = taker.take(record)
        except StopIteration:  # footer and closing magic read
            scan.complete, scan.truncated_at, scan.problem = True, None, None
            return
        except Exception as exc:  # cut off or corrupt: stop here, keep what came before
            if last is None:
                _raise_for_header(path, view, scan.size, exc)
            scan.truncated_at = end
            scan.problem = ("footer not followed by the closing magic" if isinstance(last, Footer)
                            else _damage(view, end, scan.size, exc))
            return
        if last is None and not isinstance(record, Header):
            raise BagError(f"{path}: not an MCAP file (first record is a {type(record).__name__}, "
                           f"not a Header)")
        last, end = record, view.tell()
        scan.truncated_at = end
        yield from messages


def _read(path: Path, scan: McapScan) -> Iterator[tuple[ChannelInfo, int, int, bytes]]:
    try:
        with open(path, "rb") as fh:
            _check_start(path, scan.size, fh.read(len(MAGIC)))
            view = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
    except OSError as exc:
        raise BagError(f"{path}: cannot open: {exc.strerror}") from None
    with view:
        yield from _walk(path, view, scan)


def has_footer(path: Path) -> bool:
    """Cheap check: ends with a footer record and the MCAP magic."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size < len(MAGIC) * 2 + _FOOTER_SIZE:
            return False
        with open(path, "rb") as fh:
            if fh.read(len(MAGIC)) != MAGIC:
                return False
            fh.seek(-(_FOOTER_SIZE + len(MAGIC)), 2)
            tail = fh.read(_FOOTER_SIZE + len(MAGIC))
        return tail[-len(MAGIC):] == MAGIC and tail[0] == OP_FOOTER
    except OSError:
        return False


def _summary_crc_ok(fh, size: int) -> bool:
    """The footer's summary CRC (which mcap's reader does not check) matches, or is not set."""
    fh.seek(size - len(MAGIC) - _FOOTER_SIZE)
    _op, _length, summary_start, _offsets, crc = _FOOTER.unpack(fh.read(_FOOTER_SIZE))
    if crc == 0:
        return True
    crc_at = size - len(MAGIC) - 4  # the CRC covers the summary and the footer up to itself
    if not len(MAGIC) <= summary_start <= crc_at:
        return False
    fh.seek(summary_start)
    return zlib.crc32(fh.read(crc_at - summary_start)) == crc


def _scan_summary(path: Path, size: int) -> McapScan | None:
    """Summary-based scan of a complete file; None when the summary is unusable."""
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as fh:
            if not _summary_crc_ok(fh, size):
                return None
            fh.seek(0)
            reader = make_reader(fh)
            header = reader.get_header()
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                return None
            scan = McapScan(path=path, size=size, profile=header.profile,
                            library=header.library, complete=True)
            for cid, c in summary.channels.items():
                scan.channels[cid] = _channel_info(c, summary.schemas.get(c.schema_id))
                scan.counts[cid] = 0
            stats = summary.statistics
            scan.counts.update(stats.channel_message_counts)
            if stats.message_count:
                scan.start_ns, scan.end_ns = stats.message_start_time, stats.message_end_time
            scan.chunks = stats.chunk_count
            scan.compression = {ci.compression or "none" for ci in summary.chunk_indexes}
            scan.metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            return scan
    except Exception:  # a damaged summary: read the file from the start instead
        return None


def scan(path: Path | str, verify: bool = False) -> McapScan:
    """What a file holds and whether it is complete.

    A complete file is described from its summary; verify=True reads every record too (CRCs
    checked) and calls the file damaged where they disagree. BagError if it is not MCAP at
    all; HeaderlessFile (a BagError) if it is empty or its header is cut off."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise BagError(f"{path}: cannot open: {exc.strerror}") from None
    footer = has_footer(path)
    summary = _scan_summary(path, size) if footer else None
    if summary is not None and not verify:
        return summary
    walked = McapScan(path=path, size=size)
    for _ in _read(path, walked):
        pass
    problems = [walked.problem] if walked.problem else []
    if footer and walked.complete and summary is None:
        # every record reads, yet the summary does not: readers that seek by it (rosbags) fail
        problems.append("its summary section does not read (records read from the start)")
    elif walked.complete and summary is not None and summary.counts != walked.counts:
        problems.append(f"its summary counts {summary.message_count} messages, its records "
                        f"{walked.message_count}")
    if walked.duplicate_chunks:
        problems.append(f"{walked.duplicate_chunks} chunks stored twice (read once)")
    if not problems:
        return summary or walked
    walked.complete, walked.problem = False, "; ".join(problems)
    walked.truncated_at = walked.truncated_at or size
    return walked


def iter_records(path: Path | str) -> Iterator[tuple[ChannelInfo, int, int, bytes]]:
    """(channel, log_time, sequence, CDR bytes) in file order, up to the last complete record."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise BagError(f"{path}: cannot open: {exc.strerror}") from None
    yield from _read(path, McapScan(path=path, size=size))

"""Low-level, tolerant inspection of MCAP files.

`scan(path)` tells whether a file is complete (footer + summary) and what it
holds; for a file without summary/footer (a writer killed mid-file) it walks
the records from the start and stops at the first incomplete or corrupt one,
so everything up to the last complete chunk is recovered. `iter_records`
yields the messages of such a file. Parsing uses the `mcap` package's record
classes; decompression zstandard/lz4.
"""
from __future__ import annotations

import io
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Chunk, Metadata, Schema

from .errors import BagError

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_METADATA, OP_DATA_END = 0x0C, 0x0F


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


def _check_magic(path: Path, fh) -> None:
    head = fh.read(8)
    if not head:
        raise BagError(f"{path}: empty file (0 bytes), not an MCAP file")
    if head != MAGIC:
        raise BagError(f"{path}: not an MCAP file (bad magic {head[:8]!r})")


def _decompress(chunk: Chunk) -> bytes:
    if chunk.compression == "zstd":
        import zstandard

        data = zstandard.ZstdDecompressor().decompress(
            chunk.data, max_output_size=chunk.uncompressed_size)
    elif chunk.compression == "lz4":
        import lz4.frame  # type: ignore

        data = lz4.frame.decompress(chunk.data)
    elif chunk.compression == "":
        data = bytes(chunk.data)
    else:
        raise ValueError(f"unsupported chunk compression {chunk.compression!r}")
    if len(data) != chunk.uncompressed_size:
        raise ValueError("chunk size mismatch")
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ValueError("chunk CRC mismatch")
    return data


def _walk(buf: memoryview) -> Iterator[tuple[int, memoryview]]:
    """(opcode, body) of the records in an in-memory run of records (chunk contents)."""
    pos, end = 0, len(buf)
    while pos < end:
        if end - pos < 9:
            raise ValueError("partial record header inside chunk")
        op, length = struct.unpack_from("<BQ", buf, pos)
        pos += 9
        if length > end - pos:
            raise ValueError("record overruns chunk")
        yield op, buf[pos:pos + length]
        pos += length


class _Walker:
    """Sequential record reader of one file, tolerant of a truncated tail."""

    def __init__(self, path: Path, want_messages: bool) -> None:
        self.path = Path(path)
        self.want_messages = want_messages
        self.scan = McapScan(path=self.path, size=self.path.stat().st_size)
        self._schemas: dict[int, Schema] = {}

    def _on_record(self, op: int, body: memoryview) -> Iterator[tuple[ChannelInfo, int, int, bytes]]:
        scan = self.scan
        if op == OP_SCHEMA:
            s = Schema.read(ReadDataStream(io.BytesIO(body)))
            self._schemas[s.id] = s
        elif op == OP_CHANNEL:
            c = Channel.read(ReadDataStream(io.BytesIO(body)))
            s = self._schemas.get(c.schema_id)
            scan.channels[c.id] = ChannelInfo(
                id=c.id, topic=c.topic, message_encoding=c.message_encoding,
                schema_name=s.name if s else "", schema_encoding=s.encoding if s else "",
                schema_data=bytes(s.data).decode("utf-8", "replace") if s else "",
                metadata=dict(c.metadata))
            scan.counts.setdefault(c.id, 0)
        elif op == OP_MESSAGE:
            channel_id, sequence, log_time, _pub = struct.unpack_from("<HIQQ", body, 0)
            ch = scan.channels.get(channel_id)
            if ch is None:
                raise ValueError(f"message on unknown channel {channel_id}")
            scan.counts[channel_id] = scan.counts.get(channel_id, 0) + 1
            if scan.message_count == 1:
                scan.start_ns = scan.end_ns = log_time
            else:
                scan.start_ns = min(scan.start_ns, log_time)
                scan.end_ns = max(scan.end_ns, log_time)
            if self.want_messages:
                yield ch, log_time, sequence, bytes(body[22:])
        elif op == OP_METADATA:
            m = Metadata.read(ReadDataStream(io.BytesIO(body)))
            scan.metadata[m.name] = dict(m.metadata)

    def records(self) -> Iterator[tuple[ChannelInfo, int, int, bytes]]:
        scan = self.scan
        with open(self.path, "rb") as fh:
            _check_magic(self.path, fh)
            offset = 8
            first = True
            while True:
                hdr = fh.read(9)
                if not hdr:
                    scan.problem = "file ends without footer (writer did not close it)"
                    break
                if len(hdr) < 9:
                    scan.problem = "file ends inside a record header"
                    break
                op, length = struct.unpack("<BQ", hdr)
                if first:
                    first = False
                    if op != OP_HEADER:
                        raise BagError(f"{self.path}: not an MCAP file (first record opcode {op:#x})")
                if length > scan.size - offset - 9:
                    scan.problem = (f"record (opcode {op:#04x}, {length} bytes) at byte {offset} "
                                    f"is cut off: file has {scan.size} bytes")
                    break
                body = memoryview(fh.read(length))
                try:
                    if op == OP_HEADER:
                        stream = ReadDataStream(io.BytesIO(body))
                        scan.profile = stream.read_prefixed_string()
                        scan.library = stream.read_prefixed_string()
                    elif op == OP_FOOTER:
                        scan.truncated_at = None
                        scan.problem = None
                        scan.complete = fh.read(8) == MAGIC
                        if not scan.complete:
                            scan.problem = "footer not followed by the closing magic"
                            scan.truncated_at = offset
                        return
                    elif op == OP_CHUNK:
                        chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
                        data = _decompress(chunk)
                        # parse the whole chunk before yielding: a chunk counts whole or not at all
                        pending = []
                        for iop, ibody in _walk(memoryview(data)):
                            pending.extend(self._on_record(iop, ibody))
                        scan.chunks += 1
                        scan.compression.add(chunk.compression or "none")
                        yield from pending
                    elif op == OP_DATA_END:
                        pass
                    else:
                        yield from self._on_record(op, body)
                except BagError:
                    raise
                except Exception as exc:  # corrupt record: stop here, keep what came before
                    scan.problem = f"corrupt record (opcode {op:#04x}) at byte {offset}: {exc}"
                    break
                offset += 9 + length
                scan.truncated_at = offset
        scan.truncated_at = offset


def has_footer(path: Path) -> bool:
    """Cheap check: ends with a footer record and the MCAP magic."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size < 8 + 9 + 37:
            return False
        with open(path, "rb") as fh:
            if fh.read(8) != MAGIC:
                return False
            fh.seek(-37, 2)
            tail = fh.read(37)
        return tail[-8:] == MAGIC and tail[0] == OP_FOOTER
    except OSError:
        return False


def _scan_summary(path: Path) -> McapScan | None:
    """Summary-based scan of a complete file; None when the summary is unusable."""
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as fh:
            reader = make_reader(fh)
            header = reader.get_header()
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                return None
            scan = McapScan(path=path, size=path.stat().st_size, profile=header.profile,
                            library=header.library, complete=True)
            for cid, c in summary.channels.items():
                s = summary.schemas.get(c.schema_id)
                scan.channels[cid] = ChannelInfo(
                    id=cid, topic=c.topic, message_encoding=c.message_encoding,
                    schema_name=s.name if s else "", schema_encoding=s.encoding if s else "",
                    schema_data=bytes(s.data).decode("utf-8", "replace") if s else "",
                    metadata=dict(c.metadata))
                scan.counts[cid] = 0
            for cid, n in summary.statistics.channel_message_counts.items():
                scan.counts[cid] = n
            if summary.statistics.message_count:
                scan.start_ns = summary.statistics.message_start_time
                scan.end_ns = summary.statistics.message_end_time
            scan.chunks = summary.statistics.chunk_count
            scan.compression = {ci.compression or "none" for ci in summary.chunk_indexes.values()}
            try:
                for m in reader.iter_metadata():
                    scan.metadata[m.name] = dict(m.metadata)
            except Exception:
                pass
            return scan
    except Exception:
        return None


def scan(path: Path | str) -> McapScan:
    """What a file holds and whether it is complete (BagError if it is not MCAP at all)."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            _check_magic(path, fh)
    except OSError as exc:
        raise BagError(f"{path}: cannot open: {exc.strerror}") from None
    if has_footer(path):
        result = _scan_summary(path)
        if result is not None:
            return result
    walker = _Walker(path, want_messages=False)
    for _ in walker.records():
        pass
    return walker.scan


def iter_records(path: Path | str) -> Iterator[tuple[ChannelInfo, int, int, bytes]]:
    """(channel, log_time, sequence, CDR bytes) in file order, up to the last complete record."""
    walker = _Walker(Path(path), want_messages=True)
    yield from walker.records()


def stream_scan(path: Path | str) -> McapScan:
    """Full sequential scan (ignores the summary)."""
    walker = _Walker(Path(path), want_messages=False)
    for _ in walker.records():
        pass
    return walker.scan

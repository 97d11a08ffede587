"""`repair(path)`: make a damaged bag directory whole again (like `ros2 bag reindex`).

- every truncated MCAP file (no summary/footer: a killed writer) is rewritten
  as a complete file holding the messages recovered from it (all complete
  chunks); the original is kept beside it as ``<file>.damaged`` (not a
  ``.mcap``, so no reader picks it up) unless ``keep_damaged=False``;
- a file from which nothing could be recovered is moved aside the same way;
- an empty or headerless split (a writer killed before its first flush; no
  messages) is deleted;
- metadata.yaml is rewritten from the files actually present (QoS and
  custom_data kept from the old metadata.yaml when it is readable, otherwise
  taken from the files' channel metadata).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from mcap.writer import CompressionType, Writer as McapWriter

from ..files import remove_quietly
from .errors import BagError
from .mcapfile import iter_records
from .metadata import METADATA_FILE, BagInfo, FileInfo, TopicMeta, embedded_custom_data, write_metadata
from .reader import open_bag
from .writer import DEFAULT_CHUNK_SIZE, LIBRARY


@dataclass
class RepairResult:
    directory: Path
    files: list[str] = field(default_factory=list)  # files listed in the new metadata.yaml
    rewritten: list[str] = field(default_factory=list)  # truncated files made complete
    set_aside: list[str] = field(default_factory=list)  # originals kept as .damaged
    dropped_missing: list[str] = field(default_factory=list)  # listed before, not on disk
    removed: list[str] = field(default_factory=list)  # empty or headerless splits deleted
    message_count: int = 0
    changed: bool = False

    def describe(self) -> str:
        lines = [f"Repaired {self.directory}: {len(self.files)} files, {self.message_count} messages"]
        for f in self.rewritten:
            lines.append(f"  rewrote truncated {f} as a complete file (recovered messages only)")
        for f in self.set_aside:
            lines.append(f"  kept the damaged original as {f}")
        for f in self.dropped_missing:
            lines.append(f"  removed missing {f} from metadata.yaml")
        for f in self.removed:
            lines.append(f"  deleted {f}: empty or without MCAP header (no messages)")
        if not self.changed:
            lines.append("  nothing to repair: the bag was complete (metadata.yaml rewritten anyway)")
        return "\n".join(lines)


def _embedded_custom_data(bag) -> dict[str, str]:
    for rep in bag.readable_files:
        custom = embedded_custom_data(rep.scan)
        if custom:
            return custom
    return {}


def _rewrite(rep, info: BagInfo, dst: Path) -> int:
    count = 0
    with open(dst, "xb") as fh:
        w = McapWriter(fh, chunk_size=DEFAULT_CHUNK_SIZE, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library=LIBRARY + " (repair)")
        schemas: dict[str, int] = {}
        channels: dict[int, int] = {}
        for cid, ch in sorted(rep.scan.channels.items()):
            sid = schemas.get(ch.schema_name)
            if sid is None:
                sid = w.register_schema(ch.schema_name, ch.schema_encoding, ch.schema_data.encode())
                schemas[ch.schema_name] = sid
            channels[cid] = w.register_channel(ch.topic, ch.message_encoding, sid, dict(ch.metadata))
        for ch, ts, seq, data in iter_records(rep.path):
            w.add_message(channels[ch.id], ts, data, ts, seq)
            count += 1
        w.add_metadata("rosbag2", {"serialized_metadata": info.dump(top_level=False)})
        w.finish()
        fh.flush()
        os.fsync(fh.fileno())
    return count


def _new_info(bag) -> BagInfo:
    """metadata.yaml's contents for the files that hold messages (QoS, custom_data kept)."""
    old_topics = {t.name: t for t in bag.metadata.topics} if bag.metadata else {}
    custom = bag.metadata.custom_data if bag.metadata else _embedded_custom_data(bag)
    info = BagInfo(custom_data=dict(custom))
    for rep in bag.readable_files:
        if rep.message_count == 0 and rep.status == "truncated":
            continue
        info.files.append(FileInfo(rep.path.name, rep.start_ns, max(0, rep.end_ns - rep.start_ns),
                                   rep.message_count))
    for name, t in sorted(bag.topics.items(), key=lambda kv: kv[0]):
        old = old_topics.get(name)
        info.topics.append(TopicMeta(
            name=name, type=t.type, qos=old.qos if old else t.qos,
            type_description_hash=(old.type_description_hash if old else "") or t.type_hash,
            message_count=t.message_count, serialization_format=t.serialization_format))
    if old_topics:  # keep metadata.yaml's topic order
        order = {n: i for i, n in enumerate(old_topics)}
        info.topics.sort(key=lambda t: (order.get(t.name, len(order)), t.name))
    return info


def _fix_truncated(rep, info: BagInfo, keep_damaged: bool, result: RepairResult) -> None:
    """Rewrite a truncated file with its recovered messages; the original goes aside."""
    aside = rep.path.with_name(rep.path.name + ".damaged")
    if aside.exists():
        raise BagError(f"{aside}: exists already; move it away before repairing again")
    tmp = rep.path.with_name(rep.path.name + ".repair.tmp")
    if rep.message_count:
        tmp.unlink(missing_ok=True)
        try:
            n = _rewrite(rep, info, tmp)
        except OSError as e:  # a full disk: nothing of the bag was changed yet
            remove_quietly(tmp)
            raise BagError(f"cannot write {tmp}: {e.strerror or e}; the bag is unchanged "
                           "(free some space and repair again)") from None
        if n != rep.message_count:
            tmp.unlink()
            raise BagError(f"{rep.path}: recovered {n} messages on rewrite, expected "
                           f"{rep.message_count}; the file changed while repairing?")
        result.rewritten.append(rep.path.name)
    if keep_damaged:
        os.replace(rep.path, aside)
        result.set_aside.append(aside.name)
    else:
        rep.path.unlink()
    if rep.message_count:
        os.replace(tmp, rep.path)


def repair(path: str | os.PathLike, keep_damaged: bool = True) -> RepairResult:
    """Repair the bag directory at `path` (see module doc). BagError if it is not a bag."""
    directory = Path(path)
    if not directory.is_dir():
        raise BagError(f"{directory}: repair needs a bag directory")
    bag = open_bag(directory, verify=True)  # damage behind an intact summary is repaired too
    result = RepairResult(directory=directory, changed=bag.damaged)
    info = _new_info(bag)
    result.dropped_missing = [rep.path.name for rep in bag.files if rep.status == "missing"]
    for rep in bag.files:
        if rep.status == "truncated":
            _fix_truncated(rep, info, keep_damaged, result)
    write_metadata(directory, info)
    for p in directory.iterdir():
        if p.name == METADATA_FILE + ".tmp":
            p.unlink()
    for rep in bag.files:  # after metadata.yaml: it never lists them, so any moment is safe
        if rep.status == "skipped":
            rep.path.unlink()
            result.removed.append(rep.path.name)
    result.files = [f.path for f in info.files]
    result.message_count = info.message_count
    return result

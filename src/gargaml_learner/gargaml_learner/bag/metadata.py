"""metadata.yaml (rosbag2 bag information, version 9) as ROS 2 Jazzy writes it."""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..files import atomic_output
from ..safe_yaml import YamlError, load_yaml_text, read_yaml_file
from .errors import BagError, one_line
from .qos import parse_qos_yaml

METADATA_FILE = "metadata.yaml"
METADATA_VERSION = 9
ROS_DISTRO = "jazzy"


@dataclass
class FileInfo:
    """One storage file of a bag, as listed in metadata.yaml `files`."""

    path: str  # relative to the bag directory
    starting_time_ns: int
    duration_ns: int
    message_count: int


@dataclass
class TopicMeta:
    """One topic of a bag (topics_with_message_count entry)."""

    name: str
    type: str
    qos: list[dict[str, Any]]
    type_description_hash: str
    message_count: int = 0
    serialization_format: str = "cdr"


@dataclass
class BagInfo:
    files: list[FileInfo] = field(default_factory=list)
    topics: list[TopicMeta] = field(default_factory=list)
    custom_data: dict[str, str] = field(default_factory=dict)
    storage_identifier: str = "mcap"
    compression_format: str = ""
    compression_mode: str = ""
    ros_distro: str = ROS_DISTRO
    version: int = METADATA_VERSION

    @property
    def message_count(self) -> int:
        return sum(f.message_count for f in self.files)

    @property
    def starting_time_ns(self) -> int:
        starts = [f.starting_time_ns for f in self.files if f.message_count]
        return min(starts) if starts else 0

    @property
    def end_time_ns(self) -> int:
        ends = [f.starting_time_ns + f.duration_ns for f in self.files if f.message_count]
        return max(ends) if ends else 0

    @property
    def duration_ns(self) -> int:
        return max(0, self.end_time_ns - self.starting_time_ns) if self.message_count else 0

    def to_dict(self) -> dict[str, Any]:
        """The `rosbag2_bagfile_information` mapping, keys in Jazzy's order."""
        return {
            "version": self.version,
            "storage_identifier": self.storage_identifier,
            "duration": {"nanoseconds": self.duration_ns},
            "starting_time": {"nanoseconds_since_epoch": self.starting_time_ns},
            "message_count": self.message_count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type,
                        "serialization_format": t.serialization_format,
                        "offered_qos_profiles": [dict(q) for q in t.qos],
                        "type_description_hash": t.type_description_hash,
                    },
                    "message_count": t.message_count,
                }
                for t in self.topics
            ],
            "compression_format": self.compression_format,
            "compression_mode": self.compression_mode,
            "relative_file_paths": [f.path for f in self.files],
            "files": [
                {
                    "path": f.path,
                    "starting_time": {"nanoseconds_since_epoch": f.starting_time_ns},
                    "duration": {"nanoseconds": f.duration_ns},
                    "message_count": f.message_count,
                }
                for f in self.files
            ],
            "custom_data": dict(self.custom_data) or None,
            "ros_distro": self.ros_distro,
        }

    def dump(self, top_level: bool = True) -> str:
        data = {"rosbag2_bagfile_information": self.to_dict()} if top_level else self.to_dict()
        return yaml.safe_dump(data, sort_keys=False, default_flow_style=False, width=1000)


#: custom_data key naming one recording: made when a bag is created, kept when it is resumed, and
#: embedded in every split, so splits of two recordings (same run id or not) cannot pass as one bag
RECORDING_ID = "recording_id"


def embedded_custom_data(scan) -> dict[str, str]:
    """The custom_data of the rosbag2 metadata record a split carries ({} if none or unreadable)."""
    record = scan.metadata.get("rosbag2") if scan is not None else None
    if not record or not record.get("serialized_metadata"):
        return {}
    try:
        custom = load_yaml_text(record["serialized_metadata"]).get("custom_data") or {}
        return {str(k): str(v) for k, v in custom.items()}
    except Exception:  # noqa: BLE001 - a damaged record is reported by the reader's other checks
        return {}


def write_metadata(directory: Path, info: BagInfo) -> Path:
    """Atomically (tmp + fsync + rename) write `directory/metadata.yaml`."""
    directory = Path(directory)
    path = directory / METADATA_FILE
    with atomic_output(path, fsync=True) as fh:
        fh.write(info.dump())
    try:
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:
        pass
    return path


def read_metadata(directory: Path) -> BagInfo:
    """Parse `directory/metadata.yaml` (versions 4..9); BagError naming the problem."""
    path = Path(directory) / METADATA_FILE
    try:
        data = read_yaml_file(path)
    except FileNotFoundError:
        raise
    except YamlError as exc:
        raise BagError(f"{path} {exc}") from None
    except OSError as exc:
        raise BagError(f"{path}: cannot read: {one_line(exc)}") from None
    try:
        info = data["rosbag2_bagfile_information"]
        return BagInfo(
            files=_file_infos(info),
            topics=_topic_metas(info),
            custom_data={str(k): str(v) for k, v in (info.get("custom_data") or {}).items()},
            storage_identifier=str(info.get("storage_identifier", "")),
            compression_format=str(info.get("compression_format") or ""),
            compression_mode=str(info.get("compression_mode") or ""),
            ros_distro=str(info.get("ros_distro", "")),
            version=int(info.get("version", 0)),
        )
    except (KeyError, TypeError, ValueError, AttributeError, BagError) as exc:  # BagError: its QoS strings
        raise BagError(f"{path}: not a rosbag2 metadata file ({type(exc).__name__}: {one_line(exc)})") from None


def _file_infos(info: dict) -> list[FileInfo]:
    """The `files` entries; where there are none, `relative_file_paths` (older metadata
    versions: no times or counts, zeros)."""
    if info.get("files"):
        return [FileInfo(path=str(f["path"]),
                         starting_time_ns=int(f["starting_time"]["nanoseconds_since_epoch"]),
                         duration_ns=int(f["duration"]["nanoseconds"]),
                         message_count=int(f["message_count"]))
                for f in info["files"]]
    return [FileInfo(str(rel), 0, 0, 0) for rel in info.get("relative_file_paths") or []]


def _topic_metas(info: dict) -> list[TopicMeta]:
    """The `topics_with_message_count` entries; BagError on a QoS string it cannot parse."""
    topics = []
    for t in info.get("topics_with_message_count") or []:
        meta = t["topic_metadata"]
        topics.append(TopicMeta(
            name=str(meta["name"]),
            type=str(meta["type"]),
            qos=parse_qos_yaml(meta.get("offered_qos_profiles")),
            type_description_hash=str(meta.get("type_description_hash", "")),
            message_count=int(t.get("message_count", 0)),
            serialization_format=str(meta.get("serialization_format", "cdr")),
        ))
    return topics

"""QoS profiles as rosbag2 Jazzy stores them (metadata.yaml version 9).

A profile is kept as a plain dict in Jazzy's v9 form: policy names as lower-case
strings (``keep_last``, ``reliable``, ``transient_local`` ...) and durations as
``{sec, nsec}``. Conversions from/to rclpy ``QoSProfile`` and rosbags ``Qos``.
rclpy is imported only when a conversion to rclpy is asked for.
"""
from __future__ import annotations

from typing import Any, Iterable

import yaml

from ..safe_yaml import YamlError, load_yaml_text
from .errors import BagError

INFINITE_NS = 2**63 - 1

_POLICY_NAMES = {
    "history": ("system_default", "keep_last", "keep_all", "unknown"),
    "reliability": ("system_default", "reliable", "best_effort", "unknown", "best_available"),
    "durability": ("system_default", "transient_local", "volatile", "unknown", "best_available"),
    "liveliness": ("system_default", "automatic", "manual_by_node", "manual_by_topic",
                   "unknown", "best_available"),
}
_DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")


def _duration(ns: int) -> dict[str, int]:
    ns = int(ns)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def default_qos(depth: int = 10, reliability: str = "reliable",
                durability: str = "volatile") -> dict[str, Any]:
    """The profile of a default rclpy/rclcpp publisher (durations 0 = policy default)."""
    return {
        "history": "keep_last",
        "depth": int(depth),
        "reliability": reliability,
        "durability": durability,
        "deadline": _duration(0),
        "lifespan": _duration(0),
        "liveliness": "automatic",
        "liveliness_lease_duration": _duration(0),
        "avoid_ros_namespace_conventions": False,
    }


def _policy_name(kind: str, value: Any) -> str:
    if isinstance(value, str):
        name = value.lower()
    elif hasattr(value, "name") and isinstance(value.name, str):  # enum (rclpy or rosbags)
        name = value.name.lower()
    else:
        names = _POLICY_NAMES[kind]
        idx = int(value)  # rmw/rclpy numbering (liveliness 2 = deprecated manual_by_node)
        name = names[idx] if 0 <= idx < len(names) else "unknown"
    if name not in _POLICY_NAMES[kind]:
        raise ValueError(f"unknown {kind} policy {value!r}")
    return name


def _duration_ns(value: Any) -> int:
    if isinstance(value, dict):
        return int(value["sec"]) * 1_000_000_000 + int(value["nsec"])
    if hasattr(value, "nanoseconds"):  # rclpy Duration
        return int(value.nanoseconds)
    if hasattr(value, "sec") and hasattr(value, "nsec"):  # rosbags QosTime
        return int(value.sec) * 1_000_000_000 + int(value.nsec)
    return int(value)


def normalize_qos(profile: Any) -> dict[str, Any]:
    """One profile (dict, rclpy QoSProfile or rosbags Qos) -> Jazzy v9 dict."""
    if isinstance(profile, dict):
        base = default_qos()
        base.update(profile)
        get = base.__getitem__
    else:
        def get(key: str) -> Any:
            return getattr(profile, key)
    out = {
        "history": _policy_name("history", get("history")),
        "depth": int(get("depth")),
        "reliability": _policy_name("reliability", get("reliability")),
        "durability": _policy_name("durability", get("durability")),
        "deadline": _duration(_duration_ns(get("deadline"))),
        "lifespan": _duration(_duration_ns(get("lifespan"))),
        "liveliness": _policy_name("liveliness", get("liveliness")),
        "liveliness_lease_duration": _duration(_duration_ns(get("liveliness_lease_duration"))),
        "avoid_ros_namespace_conventions": bool(get("avoid_ros_namespace_conventions")),
    }
    return out


def normalize_qos_list(qos: Any) -> list[dict[str, Any]]:
    """None / one profile / a list of profiles -> list of Jazzy v9 dicts.

    None gives the default publisher profile (keep_last 10, reliable, volatile).
    """
    if qos is None:
        return [default_qos()]
    if isinstance(qos, (list, tuple)):
        return [normalize_qos(p) for p in qos]
    if isinstance(qos, str):
        return parse_qos_yaml(qos)
    return [normalize_qos(qos)]


def qos_yaml(profiles: Iterable[dict[str, Any]]) -> str:
    """The YAML string rosbag2 stores in the MCAP channel's ``offered_qos_profiles``."""
    profiles = list(profiles)
    if not profiles:
        return ""
    return yaml.safe_dump(profiles, sort_keys=False, default_flow_style=False).strip()


def parse_qos_yaml(text: str | list | None) -> list[dict[str, Any]]:
    """Parse offered_qos_profiles (a YAML string or an already-parsed list; v8 ints too)."""
    if not text:
        return []
    try:
        items = load_yaml_text(text) if isinstance(text, str) else text
    except YamlError as e:  # read from a bag file: a bag of someone else's, maybe hostile
        raise BagError(f"offered_qos_profiles {e}") from None
    if not items:
        return []
    out = []
    for item in items:
        prof = dict(item)
        for kind in _POLICY_NAMES:
            if kind in prof:
                val = prof[kind]
                if isinstance(val, int):
                    # v8 stores rmw enum values; rmw liveliness: 0 sys, 1 auto, 2 (node), 3 topic
                    names = _POLICY_NAMES[kind]
                    prof[kind] = names[val] if 0 <= val < len(names) else "unknown"
        out.append(normalize_qos(prof))
    return out


def to_rclpy_qos(profiles: list[dict[str, Any]], depth: int = 100):
    """A publisher profile for replaying topics recorded with `profiles`.

    Like `ros2 bag play`: reliable only if every recorded publisher was reliable,
    transient_local only if every one was; keep_last with a generous depth.
    """
    recorded_depth = max([int(p.get("depth", 0)) for p in profiles] or [0])
    return compatible_qos(profiles, max(depth, recorded_depth))


def compatible_qos(profiles: list[dict[str, Any]], depth: int):
    """keep_last(depth), reliable / transient_local only if every profile offers it: a
    subscription matching all those publishers, or a publisher replaying them."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    reliable = bool(profiles) and all(p.get("reliability") == "reliable" for p in profiles)
    latched = bool(profiles) and all(p.get("durability") == "transient_local" for p in profiles)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )

"""QoS profiles as rosbag2 (metadata version 9) serializes them: plain dicts, YAML text.

A profile is a dict with the keys ``history``, ``depth``, ``reliability``, ``durability``,
``deadline``, ``lifespan``, ``liveliness``, ``liveliness_lease_duration`` and
``avoid_ros_namespace_conventions``; policies are lower-case names (``keep_last``,
``reliable``, ``transient_local``, ...) and durations are ``{'sec': s, 'nsec': ns}``.
"""

from __future__ import annotations

from typing import Any

import yaml

__all__ = [
    'INFINITE',
    'QosDict',
    'dump_profiles',
    'duration_from_ns',
    'load_profiles',
    'make_profile',
    'reliable_profile',
    'sensor_data_profile',
]

QosDict = dict[str, Any]

# RMW_DURATION_INFINITE as rosbag2 writes it.
INFINITE = {'sec': 9223372036, 'nsec': 854775807}
_INFINITE_NS = 9223372036854775807
_KEYS = ('history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
         'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions')


def duration_from_ns(ns: int) -> dict[str, int]:
    """``{'sec', 'nsec'}`` of a duration in nanoseconds; 2**63-1 and above are infinite."""
    if ns >= _INFINITE_NS:
        return dict(INFINITE)
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def make_profile(
    *,
    history: str = 'keep_last',
    depth: int = 10,
    reliability: str = 'reliable',
    durability: str = 'volatile',
    deadline_ns: int = 0,
    lifespan_ns: int = 0,
    liveliness: str = 'automatic',
    lease_ns: int = 0,
    avoid_ros_namespace_conventions: bool = False,
) -> QosDict:
    """A profile dict; durations in nanoseconds (0 is the unspecified default)."""
    return {
        'history': history,
        'depth': int(depth),
        'reliability': reliability,
        'durability': durability,
        'deadline': duration_from_ns(deadline_ns),
        'lifespan': duration_from_ns(lifespan_ns),
        'liveliness': liveliness,
        'liveliness_lease_duration': duration_from_ns(lease_ns),
        'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions),
    }


def reliable_profile(depth: int = 10) -> QosDict:
    """Reliable, volatile, keep-last ``depth``: the project's publisher default."""
    return make_profile(depth=depth)


def sensor_data_profile() -> QosDict:
    """Best-effort, volatile, keep-last 5 (``rclpy.qos.qos_profile_sensor_data``)."""
    return make_profile(depth=5, reliability='best_effort')


def dump_profiles(profiles: list[QosDict]) -> str:
    """YAML text of a profile list, as stored in an MCAP channel's ``offered_qos_profiles``."""
    if not profiles:
        return ''
    ordered = [{k: p[k] for k in _KEYS} for p in profiles]
    text: str = yaml.safe_dump(ordered, sort_keys=False, default_flow_style=False)
    return text.rstrip('\n')


def load_profiles(value: str | list[Any] | None) -> list[QosDict]:
    """Profiles from a YAML string (channel metadata, metadata v8) or a list (v9)."""
    if not value:
        return []
    items = yaml.safe_load(value) if isinstance(value, str) else value
    if not isinstance(items, list):
        return []
    return [dict(item) for item in items if isinstance(item, dict)]

"""Pure pieces of playback: topic selection, remapping and the timing of each message.

A message recorded at bag time ``t`` is due at ``wall0 + (t - bag0 - offset) / rate`` on a
monotonic clock, where ``bag0`` is the bag's first message time, ``offset`` the start
offset and ``wall0`` the moment playback started. Playback publishes each message when it
is due; the bag time that corresponds to a wall instant is what ``/clock`` carries.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from .errors import BagError

__all__ = ['PlaybackClock', 'parse_remaps', 'parse_topics', 'remap']


def parse_topics(text: str) -> list[str]:
    """Topic names separated by spaces or commas; empty text gives an empty list."""
    return [t for t in text.replace(',', ' ').split() if t]


def parse_remaps(items: Iterable[str] | str) -> dict[str, str]:
    """``from:=to`` pairs (a string of them separated by spaces or commas, or a list).

    Raises:
        BagError: an item is not ``from:=to``.
    """
    if isinstance(items, str):
        items = parse_topics(items)
    remaps: dict[str, str] = {}
    for item in items:
        source, sep, target = item.partition(':=')
        if not sep or not source or not target:
            msg = f'remap {item!r}: expected from:=to'
            raise BagError(msg)
        remaps[source] = target
    return remaps


def remap(topic: str, remaps: Mapping[str, str]) -> str:
    """The name ``topic`` is published under (unchanged if not remapped)."""
    return remaps.get(topic, topic)


@dataclass(frozen=True)
class PlaybackClock:
    """Map between bag time and a monotonic wall clock, both in integer ns.

    Attributes:
        bag_start_ns: bag time played first (first message time plus the start offset).
        wall_start_ns: monotonic time at which ``bag_start_ns`` is played.
        rate: playback speed factor (> 0).
    """

    bag_start_ns: int
    wall_start_ns: int
    rate: float = 1.0

    def __post_init__(self) -> None:
        if not self.rate > 0.0:
            msg = f'rate: must be > 0, got {self.rate}'
            raise BagError(msg)

    def due(self, bag_ns: int) -> int:
        """Monotonic time (ns) at which the message of bag time ``bag_ns`` is published."""
        return self.wall_start_ns + round((bag_ns - self.bag_start_ns) / self.rate)

    def bag_time(self, wall_ns: int) -> int:
        """Bag time (ns) that corresponds to monotonic time ``wall_ns``."""
        return self.bag_start_ns + round((wall_ns - self.wall_start_ns) * self.rate)

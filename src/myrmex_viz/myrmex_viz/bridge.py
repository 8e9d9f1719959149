"""The Foxglove server's decisions, without ROS: which topics to serve, with which QoS.

A topic is served when it has exactly one type and is named in the ``topics`` list (every
topic when the list is empty), minus ``exclude``. It is subscribed reliable only when every
publisher is reliable, and transient local only when every publisher is (then its last
message is kept and sent again to each new Foxglove subscriber, as a latched topic must be:
``robot_description``, ``tf_static``), the rule of the bag recorder.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

__all__ = ['TopicPlan', 'plan_topic', 'wanted']


@dataclass(frozen=True)
class TopicPlan:
    """How to serve one topic: its type and the subscription's QoS choices."""

    topic: str
    type_name: str
    reliable: bool
    latched: bool


def _absolute(name: str) -> str:
    return name if name.startswith('/') else '/' + name


def wanted(topic: str, topics: Sequence[str], exclude: Sequence[str], namespace: str) -> bool:
    """Is ``topic`` (fully qualified) selected by the ``topics`` / ``exclude`` lists, whose
    relative names are taken in the node's ``namespace``?"""
    ns = namespace.rstrip('/')

    def resolve(name: str) -> str:
        return name if name.startswith('/') else f'{ns}/{name}'

    if topic in {resolve(t) for t in exclude}:
        return False
    return not topics or topic in {resolve(t) for t in topics}


def plan_topic(topic: str, types: Sequence[str], reliabilities: Iterable[bool],
               latches: Iterable[bool]) -> TopicPlan | None:
    """The plan for a topic with these types and publishers, or ``None`` if it cannot be
    served (several types, or no publisher yet)."""
    reliable, latched = list(reliabilities), list(latches)
    if len(types) != 1 or not reliable:
        return None
    return TopicPlan(_absolute(topic), types[0], all(reliable), all(latched))

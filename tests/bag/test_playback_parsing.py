"""Pure pieces: remap/topic parsing, the playback clock, and schemas of every graph type."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
import pytest
from rclpy.serialization import serialize_message

from myrmex_bag.decode import decoder
from myrmex_bag.errors import BagError
from myrmex_bag.playback import PlaybackClock, parse_remaps, parse_topics, remap
from myrmex_bag.typesupport import message_class

names = st.from_regex(r'/?[a-z][a-z0-9_]{0,8}(/[a-z][a-z0-9_]{0,8}){0,2}', fullmatch=True)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(names, names), max_size=5, unique_by=lambda p: p[0]),
       st.sampled_from([' ', ',', ', ']))
def test_remaps_round_trip(pairs: list[tuple[str, str]], sep: str) -> None:
    text = sep.join(f'{a}:={b}' for a, b in pairs)
    assert parse_remaps(text) == dict(pairs)
    for a, b in pairs:
        assert remap(a, parse_remaps(text)) == b
    assert remap('/Unmapped', parse_remaps(text)) == '/Unmapped'  # names here are lower case


@settings(max_examples=40, deadline=None)
@given(st.lists(names, max_size=6))
def test_topic_lists(topics: list[str]) -> None:
    assert parse_topics(' , '.join(topics)) == topics


def test_remap_errors() -> None:
    with pytest.raises(BagError, match="remap '/a=/b': expected from:=to"):
        parse_remaps('/a=/b')
    with pytest.raises(BagError, match="remap ':=/b': expected from:=to"):
        parse_remaps([':=/b'])


@given(st.integers(0, 2**62), st.integers(0, 2**62), st.floats(0.01, 100.0),
       st.integers(0, 10**12))
def test_playback_clock_is_a_consistent_affine_map(bag0: int, wall0: int, rate: float,
                                                    delta: int) -> None:
    clock = PlaybackClock(bag0, wall0, rate)
    assert clock.due(bag0) == wall0
    due = clock.due(bag0 + delta)
    assert abs((due - wall0) - delta / rate) <= 1
    assert abs(clock.bag_time(due) - (bag0 + delta)) <= max(2.0, rate + 1)


def test_playback_clock_refuses_a_non_positive_rate() -> None:
    with pytest.raises(BagError, match='rate: must be > 0, got 0.0'):
        PlaybackClock(0, 0, 0.0)


GRAPH_TYPES = [
    'sensor_msgs/msg/JointState', 'sensor_msgs/msg/Imu', 'sensor_msgs/msg/MagneticField',
    'geometry_msgs/msg/Twist', 'geometry_msgs/msg/TwistStamped', 'geometry_msgs/msg/PoseStamped',
    'nav_msgs/msg/Odometry', 'std_msgs/msg/Float64', 'std_msgs/msg/String',
    'diagnostic_msgs/msg/DiagnosticArray', 'diagnostic_msgs/msg/DiagnosticStatus',
    'rosgraph_msgs/msg/Clock', 'rcl_interfaces/msg/ParameterEvent', 'rcl_interfaces/msg/Log',
]


@pytest.mark.parametrize('type_name', GRAPH_TYPES)
def test_every_graph_type_decodes_from_our_schema(type_name: str) -> None:
    cls = message_class(type_name)
    msg = cls()
    decoded = decoder(type_name)(bytes(serialize_message(msg)))
    assert sorted(getattr(decoded, '__slots__', [])) == sorted(cls.get_fields_and_field_types())

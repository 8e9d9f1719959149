"""Bags written by BagWriter, read back by an independent reader (mcap + mcap_ros2)."""

from __future__ import annotations

from pathlib import Path

from bagdata import TOPICS, make_message, same_values, serialized
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import pytest
import yaml

from myrmex_bag.errors import BagError, TypeNotFoundError
from myrmex_bag.info import format_info
from myrmex_bag.metadata import BagMetadata
from myrmex_bag.qos import dump_profiles, load_profiles, make_profile, reliable_profile
from myrmex_bag.reader import BagReader
from myrmex_bag.typesupport import full_definition, type_hash
from myrmex_bag.writer import BagWriter, StorageOptions


def write_bag(path: Path, options: StorageOptions, count: int = 60) -> list[tuple[str, int, int]]:
    """Write ``count`` rounds of every test topic; returns (topic, index, log_time) sent."""
    sent = []
    with BagWriter(path, options) as writer:
        for topic, type_name in TOPICS.items():
            writer.add_topic(topic, type_name, [reliable_profile()])
        for i in range(count):
            for k, topic in enumerate(TOPICS):
                t = 1_700_000_000_000_000_000 + i * 10_000_000 + k * 1000
                writer.write(topic, serialized(topic, i), t, t - 500, sequence=i)
                sent.append((topic, i, t))
    return sent


def independent_read(bag: Path) -> list[tuple[str, object, int, int]]:
    """Every message of every .mcap file of ``bag`` via mcap's seeking reader and ROS 2 decoder."""
    out = []
    files = yaml.safe_load((bag / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']['relative_file_paths']
    for name in files:
        with open(bag / name, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            assert reader.get_header().profile == 'ros2'
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                    log_time_order=True):
                assert schema is not None and schema.encoding == 'ros2msg'
                assert channel.message_encoding == 'cdr'
                out.append((channel.topic, decoded, message.log_time, message.publish_time))
    return out


OPTIONS = {
    'zstd': StorageOptions(),
    'lz4': StorageOptions(compression='lz4', chunk_size=4096),
    'none-small-chunks': StorageOptions(compression='none', chunk_size=1024),
    'split-size': StorageOptions(max_bagfile_size=20_000, chunk_size=2048),
    'split-duration': StorageOptions(max_bagfile_duration_ns=150_000_000, chunk_size=2048),
}


@pytest.mark.parametrize('kind', sorted(OPTIONS))
def test_independent_reader_finds_exactly_the_messages_sent(tmp_path: Path, kind: str) -> None:
    bag = tmp_path / 'bag'
    sent = write_bag(bag, OPTIONS[kind])
    got = independent_read(bag)
    assert len(got) == len(sent)
    by_time = {t: (topic, i) for topic, i, t in sent}
    for topic, decoded, log_time, publish_time in got:
        assert by_time[log_time][0] == topic
        assert publish_time == log_time - 500
        assert same_values(decoded, make_message(topic, by_time[log_time][1]))
        assert not same_values(decoded, make_message(topic, by_time[log_time][1] + 1))
    files = sorted(p.name for p in bag.glob('*.mcap'))
    if kind.startswith('split'):
        assert len(files) > 1
    assert files[0] == 'bag_0.mcap'


@pytest.mark.parametrize('kind', ['zstd', 'split-size'])
def test_metadata_agrees_with_the_files(tmp_path: Path, kind: str) -> None:
    bag = tmp_path / 'bag'
    sent = write_bag(bag, OPTIONS[kind])
    doc = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert doc['version'] == 9 and doc['storage_identifier'] == 'mcap'
    assert doc['ros_distro'] == 'jazzy'
    assert isinstance(doc['custom_data'], dict)  # rosbag2 (yaml-cpp) reads it as a map
    assert doc['message_count'] == len(sent)
    assert doc['relative_file_paths'] == [f['path'] for f in doc['files']]
    assert sum(f['message_count'] for f in doc['files']) == len(sent)
    assert doc['starting_time']['nanoseconds_since_epoch'] == min(t for _, _, t in sent)
    assert doc['duration']['nanoseconds'] == max(t for *_, t in sent) - min(t for *_, t in sent)
    topics = {t['topic_metadata']['name']: t for t in doc['topics_with_message_count']}
    assert set(topics) == set(TOPICS)
    for name in doc['relative_file_paths']:
        with open(bag / name, 'rb') as stream:
            summary = make_reader(stream).get_summary()
        assert summary is not None
        for channel in summary.channels.values():
            meta = topics[channel.topic]['topic_metadata']
            # readers such as rosbags match connections on these: they must agree
            assert summary.schemas[channel.schema_id].name == meta['type']
            assert channel.metadata['topic_type_hash'] == meta['type_description_hash']
            assert load_profiles(channel.metadata['offered_qos_profiles']) == \
                meta['offered_qos_profiles']
            assert isinstance(meta['offered_qos_profiles'], list)  # v9: a list, not a string


def test_our_reader_and_info(tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    sent = write_bag(bag, OPTIONS['split-size'])
    reader = BagReader(bag)
    assert set(reader.topics) == set(TOPICS)
    messages = list(reader.messages(['/cmd_vel']))
    assert len(messages) == sum(1 for t, *_ in sent if t == '/cmd_vel')
    assert messages[3].data == serialized('/cmd_vel', 3)
    text = format_info(bag)
    assert 'Files:             bag_0.mcap\n                   bag_1.mcap' in text
    assert f'Messages:          {len(sent)}\n' in text
    assert 'Topic: /imu/data | Type: sensor_msgs/msg/Imu | Count: 60 | ' \
           'Serialization Format: cdr' in text
    assert 'Storage id:        mcap\nROS Distro:        jazzy\nDuration:          0.590s' in text


def test_schema_is_the_full_definition_with_dependencies() -> None:
    text = full_definition('sensor_msgs/msg/Imu')
    assert text.startswith('# This is a message to hold data from an IMU')
    assert '\n' + '=' * 80 + '\nMSG: std_msgs/Header\n' in text
    assert '\n' + '=' * 80 + '\nMSG: builtin_interfaces/Time\n' in text
    assert '\nMSG: geometry_msgs/Quaternion\n' in text
    assert text.count('MSG: std_msgs/Header') == 1


def test_type_hash_is_the_installed_rihs01() -> None:
    # The value rosidl computed for Jazzy's sensor_msgs/JointState (share/.../JointState.json).
    assert type_hash('sensor_msgs/msg/JointState') == (
        'RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e')
    with pytest.raises(TypeNotFoundError, match='no Nope.json for nope_msgs/msg/Nope'):
        type_hash('nope_msgs/msg/Nope')


def test_writer_errors(tmp_path: Path) -> None:
    writer = BagWriter(tmp_path / 'bag')
    with pytest.raises(BagError, match="topic '/x' was not added"):
        writer.write('/x', b'', 0)
    with pytest.raises(BagError, match='bag topics are absolute names'):
        writer.add_topic('x', 'std_msgs/msg/String', [])
    writer.close()
    with pytest.raises(BagError, match='already exists'):
        BagWriter(tmp_path / 'bag')
    with pytest.raises(BagError, match="compression: 'gzip' is not one of"):
        StorageOptions(compression='gzip')


qos_strategy = st.builds(
    make_profile, history=st.sampled_from(['keep_last', 'keep_all', 'unknown']),
    depth=st.integers(0, 1000), reliability=st.sampled_from(['reliable', 'best_effort']),
    durability=st.sampled_from(['volatile', 'transient_local']),
    deadline_ns=st.integers(0, 2**63 - 1), lifespan_ns=st.integers(0, 2**63 - 1),
    lease_ns=st.integers(0, 2**63 - 1))


@settings(max_examples=60, deadline=None)
@given(st.lists(qos_strategy, max_size=3))
def test_qos_yaml_round_trip(profiles: list[dict[str, object]]) -> None:
    assert load_profiles(dump_profiles(profiles)) == profiles


@settings(max_examples=30, deadline=None)
@given(st.lists(qos_strategy, max_size=2), st.integers(0, 2**62), st.integers(0, 2**40))
def test_metadata_round_trip(profiles: list[dict[str, object]], start: int, span: int) -> None:
    from myrmex_bag.metadata import FileInfo, TopicInfo

    meta = BagMetadata(topics=[TopicInfo('/a', 'std_msgs/msg/String', profiles, 'RIHS01_x', 'cdr',
                                         3)],
                       files=[FileInfo('b_0.mcap', start, span, 3)],
                       starting_time_ns=start, duration_ns=span, message_count=3)
    again = BagMetadata.from_dict(yaml.safe_load(meta.to_yaml()))
    assert again == meta


def test_parameter_snapshots_are_in_every_file_and_survive_a_cut(tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    writer = BagWriter(bag, StorageOptions(max_bagfile_size=5000, chunk_size=1024))
    writer.add_topic('/cmd_vel', 'geometry_msgs/msg/Twist', [])
    writer.add_parameters('/robot1/posture_controller', {'k_pitch': 0.25, 'wbk_form': 'exact',
                                                         'period': 0.075}, 42)
    for i in range(300):
        writer.write('/cmd_vel', serialized('/cmd_vel', i), 10**9 + i)
    writer.add_parameters('/robot1/posture_controller', {'k_pitch': 0.5}, 43)
    writer.close()
    assert len(list(bag.glob('*.mcap'))) > 2
    snapshots = BagReader(bag).parameter_snapshots()
    assert snapshots == [(42, '/robot1/posture_controller',
                          {'k_pitch': 0.25, 'wbk_form': 'exact', 'period': 0.075}),
                         (43, '/robot1/posture_controller', {'k_pitch': 0.5})]
    last = sorted(bag.glob('*.mcap'))[-1]
    with open(last, 'rb') as stream:  # each file carries them (an independent reader sees them)
        names = [m.name for m in make_reader(stream).iter_metadata()]
    assert names.count('myrmex/parameters') == 2

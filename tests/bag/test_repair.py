"""A bag cut short (a killed writer) stays readable up to its last complete chunk; repair."""

from __future__ import annotations

from pathlib import Path
import shutil
import struct

from bagdata import make_message, same_values, serialized
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
import pytest
import yaml
import zstandard

from myrmex_bag.errors import BagFormatError
from myrmex_bag.info import format_info
from myrmex_bag.qos import sensor_data_profile
from myrmex_bag.reader import BagReader
from myrmex_bag.repair import repair_bag
from myrmex_bag.writer import BagWriter, StorageOptions

COUNT = 400


@pytest.fixture(scope='module')
def full_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    bag = tmp_path_factory.mktemp('src') / 'bag'
    with BagWriter(bag, StorageOptions(chunk_size=3000)) as writer:
        writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState', [sensor_data_profile()])
        for i in range(COUNT):
            writer.write('/joint_states', serialized('/joint_states', i), 10**9 + i * 10**6)
    return bag


def cut_copy(full_bag: Path, dest: Path, fraction: float) -> Path:
    shutil.copytree(full_bag, dest)
    path = dest / 'bag_0.mcap'
    data = path.read_bytes()
    path.write_bytes(data[:int(len(data) * fraction)])
    return dest


def stream_read(path: Path) -> list[int]:
    """Log times the mcap library's streaming reader gets before the cut."""
    times = []
    with open(path, 'rb') as stream:
        try:
            for record in StreamReader(stream).records:
                if type(record).__name__ == 'Message':
                    times.append(record.log_time)
        except (McapError, EOFError, struct.error, zstandard.ZstdError):
            pass  # the cut record ends the stream
    return times


@settings(max_examples=15, deadline=None)
@given(st.floats(0.05, 0.97))
def test_a_cut_bag_reads_a_prefix_and_repairs(full_bag: Path, tmp_path_factory, fraction):
    bag = cut_copy(full_bag, tmp_path_factory.mktemp('cut') / 'bag', fraction)
    independent = stream_read(bag / 'bag_0.mcap')
    ours = [m.log_time_ns for m in BagReader(bag).messages()]
    expected = [10**9 + i * 10**6 for i in range(len(ours))]
    assert ours == expected and independent == expected  # a prefix, nothing invented
    assert len(ours) <= COUNT  # a cut inside the summary section loses no message

    report = repair_bag(bag)
    assert report.repaired == ['bag_0.mcap'] and report.recovered['bag_0.mcap'] == len(ours)
    assert (bag / 'bag_0.mcap.damaged').is_file()
    with open(bag / 'bag_0.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        got = list(reader.iter_decoded_messages())
    assert [m.log_time for _, _, m, _ in got] == expected
    for i, (_, _, _, decoded) in enumerate(got):
        assert same_values(decoded, make_message('/joint_states', i))
    doc = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert doc['message_count'] == len(ours)
    assert doc['topics_with_message_count'][0]['topic_metadata']['offered_qos_profiles'][0][
        'reliability'] == 'best_effort'
    assert f'Messages:          {len(ours)}\n' in format_info(bag)


def test_repair_of_a_complete_bag_changes_nothing(full_bag: Path, tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    shutil.copytree(full_bag, bag)
    before = (bag / 'bag_0.mcap').read_bytes()
    report = repair_bag(bag)
    assert report.repaired == []
    assert (bag / 'bag_0.mcap').read_bytes() == before
    assert report.metadata is not None and report.metadata.message_count == COUNT


def test_repair_without_metadata_file(full_bag: Path, tmp_path: Path) -> None:
    bag = cut_copy(full_bag, tmp_path / 'bag', 0.5)
    (bag / 'metadata.yaml').unlink()
    report = repair_bag(bag)
    assert report.metadata is not None and report.metadata.message_count > 0
    assert (bag / 'metadata.yaml').is_file()


def test_repair_refuses_a_directory_without_mcap(tmp_path: Path) -> None:
    with pytest.raises(BagFormatError, match='no .mcap files to repair'):
        repair_bag(tmp_path)


def test_flush_makes_messages_durable_before_close(tmp_path: Path) -> None:
    writer = BagWriter(tmp_path / 'bag', StorageOptions(chunk_size=10**7))
    writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState', [])
    for i in range(10):
        writer.write('/joint_states', serialized('/joint_states', i), 10**9 + i)
    assert stream_read(tmp_path / 'bag' / 'bag_0.mcap') == []  # still in the open chunk
    writer.flush()
    assert len(stream_read(tmp_path / 'bag' / 'bag_0.mcap')) == 10
    doc = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    assert doc['rosbag2_bagfile_information']['message_count'] == 10
    writer.close()

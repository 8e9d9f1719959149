"""Export: CSV per topic and the pitch/roll plot, decoded without rclpy."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from bagdata import TOPICS, serialized
import matplotlib.image
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu

from myrmex_bag.decode import quaternion_to_roll_pitch_yaw
from myrmex_bag.errors import BagError
from myrmex_bag.export import attitude_series, export_csv, plot_attitude
from myrmex_bag.qos import reliable_profile
from myrmex_bag.writer import BagWriter


def tilted_imu_bag(path: Path, stamp0: int = 5 * 10**9, log0: int | None = None) -> Path:
    """Roll 0.1 rad and pitch -0.05 rad after 1 s (ZYX), level before.

    Stamps from ``stamp0`` ns every 10 ms; log times the same, or from ``log0`` (a recorder
    on the wall clock recording sim-time stamps).
    """
    with BagWriter(path) as writer:
        writer.add_topic('/imu/data', 'sensor_msgs/msg/Imu', [reliable_profile()])
        for i in range(200):
            t = stamp0 + i * 10**7
            roll, pitch = (0.1, -0.05) if i >= 100 else (0.0, 0.0)
            cr, sr, cp, sp = (math.cos(roll / 2), math.sin(roll / 2), math.cos(pitch / 2),
                              math.sin(pitch / 2))
            msg = Imu()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t, 10**9)
            msg.orientation.w, msg.orientation.x = cr * cp, sr * cp
            msg.orientation.y, msg.orientation.z = cr * sp, -sr * sp
            log = t if log0 is None else log0 + i * 10**7 + 3 * 10**6
            writer.write('/imu/data', bytes(serialize_message(msg)), log)
    return path


def test_attitude_series_and_plot(tmp_path: Path) -> None:
    bag = tilted_imu_bag(tmp_path / 'imu')
    t, roll, pitch = attitude_series(bag, '/imu/data')
    assert t[0] == 0.0 and t[-1] == pytest.approx(1.99)
    assert roll[0] == pytest.approx(0.0) and pitch[0] == pytest.approx(0.0)
    assert roll[-1] == pytest.approx(math.degrees(0.1)) and pitch[-1] == pytest.approx(
        math.degrees(-0.05))
    png = plot_attitude(bag, tmp_path / 'plots' / 'attitude.png')
    image = matplotlib.image.imread(png)
    assert image.shape[0] > 300 and image.shape[1] > 600


def test_sim_time_stamps_from_zero_are_the_time_axis(tmp_path: Path) -> None:
    # Sim time starts at 0; the recorder logged on the wall clock (1.8e9 s).
    bag = tilted_imu_bag(tmp_path / 'sim', stamp0=0, log0=1_800_000_000 * 10**9)
    t, roll, _ = attitude_series(bag, '/imu/data')
    assert t[0] == 0.0 and t[-1] == pytest.approx(1.99)
    assert roll[99] == pytest.approx(0.0) and roll[100] == pytest.approx(math.degrees(0.1))
    png = plot_attitude(bag, tmp_path / 'sim.png')
    assert png.is_file()


def test_roll_pitch_yaw_of_a_quaternion() -> None:
    half = 0.3 / 2
    assert quaternion_to_roll_pitch_yaw(0.0, math.sin(half), 0.0, math.cos(half))[1] == \
        pytest.approx(0.3)


def test_csv_has_one_row_per_message(tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    with BagWriter(bag) as writer:
        for topic, type_name in TOPICS.items():
            writer.add_topic(topic, type_name, [])
        for i in range(5):
            for topic in TOPICS:
                writer.write(topic, serialized(topic, i), 10**9 + i)
    files = export_csv(bag, tmp_path / 'csv')
    assert set(files) == set(TOPICS)
    with open(files['/cmd_vel'], newline='') as stream:
        rows = list(csv.DictReader(stream))
    assert [float(r['angular.z']) for r in rows] == [-0.01 * i for i in range(5)]
    assert rows[0]['linear.x'] == '0.06' and rows[0]['stamp_s'] == ''
    with open(files['/joint_states'], newline='') as stream:
        rows = list(csv.DictReader(stream))
    assert rows[2]['name[4]'] == 'leg2_femur' and float(rows[2]['position[4]']) == 4.02
    assert rows[2]['stamp_s'] == '100.020000000'


def test_export_errors(tmp_path: Path) -> None:
    bag = tilted_imu_bag(tmp_path / 'imu')
    with pytest.raises(BagError, match='no topic /nope'):
        export_csv(bag, tmp_path / 'csv', ['/nope'])
    with pytest.raises(BagError, match='no orientation topic to plot'):
        plot_attitude(bag, tmp_path / 'x.png', ['/joint_states'])

"""IMU-board frame codec and calibration."""

from hypothesis import given
from hypothesis import strategies as st
import numpy as np
import pytest

from myrmex_hw import imu_protocol as proto
from myrmex_hw.errors import CalibrationError, ImuProtocolError
from myrmex_hw.imu_calibration import load_imu_calibration

i16 = st.integers(-32768, 32767)
triple = st.tuples(i16, i16, i16)
samples = st.builds(proto.ImuSample, st.integers(0, 255), st.integers(0, 0xFFFF), triple,
                    triple, triple, st.integers(0, 255))


def test_crc_check_value():
    assert proto.crc16_xmodem(b'123456789') == 0x31C3


@given(samples)
def test_round_trip(sample):
    frame = proto.encode_frame(sample)
    assert len(frame) == proto.FRAME_LEN
    assert proto.decode_frame(frame) == sample


def test_errors_are_pinned():
    frame = bytearray(proto.encode_frame(proto.ImuSample(1, 2, (0, 0, 256), (0, 0, 0),
                                                         (1, 2, 3))))
    frame[10] ^= 0x10
    with pytest.raises(ImuProtocolError, match='CRC mismatch'):
        proto.decode_frame(bytes(frame))
    with pytest.raises(ImuProtocolError, match='must be 27 bytes, got 3'):
        proto.decode_frame(b'\xa5\x5a\x01')
    with pytest.raises(ImuProtocolError, match='does not fit int16'):
        proto.encode_frame(proto.ImuSample(0, 0, (40000, 0, 0), (0, 0, 0), (0, 0, 0)))


@given(st.binary(max_size=60))
def test_fuzz_decode(data):
    try:
        proto.decode_frame(data)
    except ImuProtocolError:
        return
    assert proto.crc16_xmodem(data[2:25]) == data[25] | data[26] << 8


@given(st.lists(st.one_of(samples.map(proto.encode_frame), st.binary(max_size=30)),
                max_size=8), st.integers(1, 30))
def test_fuzz_stream(parts, chunk):
    data = b''.join(parts)
    reader = proto.FrameReader()
    got = []
    for k in range(0, len(data), chunk):
        got += reader.feed(data[k:k + chunk])
    for sample in got:
        assert proto.encode_frame(sample) in data


def test_calibration_to_si():
    cal = load_imu_calibration()
    level = proto.ImuSample(0, 0, (0, 0, 256), (0, 0, 14), (0, 240, -130), proto.FLAG_MAG_NEW)
    r = cal.convert(level)
    assert r.accel == pytest.approx([0, 0, 9.79], abs=0.01)
    assert r.gyro[2] == pytest.approx(np.radians(14 / 14.375), rel=1e-5)
    assert r.mag is not None and r.mag[1] == pytest.approx(240 / 1090 * 1e-4, rel=1e-4)
    assert cal.convert(proto.ImuSample(1, 0, (0, 0, 0), (0, 0, 0), (0, 0, 0), 0)).mag is None


def test_calibration_errors(tmp_path):
    bad = tmp_path / 'imu.yaml'
    bad.write_text('accel: {lsb: 0.03, bias: [0, 0]}\ngyro: {lsb: 0.001}\nmag: {lsb: 1e-7}\n')
    with pytest.raises(CalibrationError, match=r'accel.bias: expected finite numbers of shape'):
        load_imu_calibration(bad)

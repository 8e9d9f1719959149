"""Servo calibration: conversions, limits, and errors that name the entry."""

from hypothesis import given
from hypothesis import strategies as st
import pytest

from myrmex_hw.calibration import JOINT_NAMES, load_calibration
from myrmex_hw.errors import CalibrationError


def test_joint_names_match_kinematics():
    from myrmex_kinematics import model

    assert model.JOINT_NAMES == JOINT_NAMES


@pytest.mark.parametrize('protocol', ['hmi', 'dynamixel'])
def test_zero_is_neutral(protocol):
    cal = load_calibration(None, protocol)
    joint = cal.by_name['leg1_thigh']
    assert joint.to_tick(0.0) == (1500 if protocol == 'hmi' else 2048)
    assert cal.ids == tuple(range(1, 19))


@given(st.floats(-1.5, 1.5), st.sampled_from(JOINT_NAMES))
def test_round_trip_within_a_tick(q, name):
    joint = load_calibration(None, 'hmi').by_name[name]
    assert abs(joint.to_rad(joint.to_tick(q)) - q) <= 0.5 / joint.ticks_per_rad + 1e-12


def test_offset_and_direction(tmp_path):
    f = tmp_path / 'cal.yaml'
    lines = ['hmi: {ticks_per_rad: 572.9578, center: 1500, tick_min: 600, tick_max: 2400}',
             'joints:']
    for k, name in enumerate(JOINT_NAMES):
        extra = ', offset: 0.1, direction: -1' if name == 'leg4_femur' else ''
        lines.append(f'  {name}: {{servo_id: {k}{extra}}}')
    f.write_text('\n'.join(lines))
    joint = load_calibration(f, 'hmi').by_name['leg4_femur']
    assert joint.to_tick(0.0) == round(1500 + 57.29578)
    assert joint.to_tick(0.1) == 1500
    with pytest.raises(CalibrationError, match=r'leg4_femur \(servo 10\): 3.0000 rad is tick'):
        joint.to_tick(3.0)


def test_errors_name_the_entry(tmp_path):
    f = tmp_path / 'cal.yaml'
    f.write_text('hmi: {ticks_per_rad: 1, center: 0, tick_min: 0, tick_max: 9}\n'
                 'joints: {leg1_thigh: {servo_id: 1, direction: 2}}\n')
    with pytest.raises(CalibrationError, match=r'leg1_thigh.direction: must be 1 or -1'):
        load_calibration(f, 'hmi')
    f.write_text('hmi: {ticks_per_rad: 1, center: 0, tick_min: 0, tick_max: 9}\n'
                 'joints: {leg1_thigh: {servo_id: 1}}\n')
    with pytest.raises(CalibrationError, match='missing .*leg1_femur'):
        load_calibration(f, 'hmi')
    with pytest.raises(CalibrationError, match="unknown protocol 'pwm'"):
        load_calibration(f, 'pwm')


def test_model_servo_zero_is_applied():
    from myrmex_kinematics import load_model

    model = load_model()
    zero = dict(zip(model.joint_names, model.servo_zero.reshape(-1).tolist(), strict=True))
    cal = load_calibration(None, 'hmi', zero)
    tibia = cal.by_name['leg2_tibia']
    assert tibia.zero == pytest.approx(zero['leg2_tibia'])
    assert tibia.to_tick(tibia.zero) == 1500
    # The nominal stance is inside every servo's range.
    for name, q in zip(model.joint_names, model.q_stand.reshape(-1), strict=True):
        low, high = cal.by_name[name].servo_limits()
        assert low < q < high, name


yaml_values = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 300) | st.floats(allow_nan=True)
    | st.text(max_size=5),
    lambda children: st.lists(children, max_size=4)
    | st.dictionaries(st.sampled_from(['hmi', 'joints', 'servo_id', 'offset', 'direction',
                                       'ticks_per_rad', 'center', 'tick_min', 'tick_max',
                                       *JOINT_NAMES[:3]]), children, max_size=5),
    max_leaves=20)


@given(yaml_values)
def test_fuzz_calibration_file(tmp_path_factory, doc):
    import yaml

    from myrmex_hw.imu_calibration import load_imu_calibration

    f = tmp_path_factory.mktemp('cal') / 'cal.yaml'
    f.write_text(yaml.safe_dump(doc))
    for load in (lambda: load_calibration(f, 'hmi'), lambda: load_imu_calibration(f)):
        try:
            load()
        except CalibrationError:
            pass

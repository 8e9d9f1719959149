"""Attitude filter against synthetic IMU streams with known truth, and against ``ahrs``.

The streams (:mod:`myrmex_control.imu_synthetic`) carry the sensors' data-sheet noise at
100 Hz and an uncalibrated gyro bias.
"""

from __future__ import annotations

import math

import ahrs.filters
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
from numpy.typing import NDArray
import pytest

from myrmex_control.errors import FusionInputError
from myrmex_control.fusion import FusionConfig, MahonyFilter, orientation_from_accel_mag
from myrmex_control.imu_synthetic import (
    GYRO_BIAS,
    MAG_WORLD,
    G,
    impacts,
    make_stream,
    rocking,
    run_filter,
    static,
    tilt_errors_deg,
    vibration,
)
from myrmex_kinematics.quaternion import (
    angle_between,
    quat_from_euler,
    quat_to_matrix,
    tilt_between,
)


@pytest.mark.parametrize(('roll', 'pitch', 'yaw'), [
    (0.0, 0.0, 0.0), (20.0, 0.0, 45.0), (0.0, -20.0, -120.0), (-15.0, 25.0, 170.0),
    (30.0, -30.0, 10.0),
])
def test_static_tilt_converges_with_bias_from_a_wrong_start(roll, pitch, yaw):
    s = make_stream(static(roll, pitch, yaw), 40.0, bias=GYRO_BIAS, seed=1)
    flt = MahonyFilter(q0=quat_from_euler(0.3, -0.3, 1.0))  # 17-57 deg off
    est = run_filter(flt, s)
    err = tilt_errors_deg(est, s.q)
    last = s.t >= 30.0
    assert err[last].max() < 0.5, f'static tilt error {err[last].max():.3f} deg'
    # the bias about the horizontal axes is learnt from gravity within seconds; about the
    # vertical only from the field, with the deliberately slow ki_mag
    up = quat_to_matrix(s.q[-1])[2]
    def horizontal(b):
        b = np.asarray(b)
        return b - np.dot(b, up) * up
    np.testing.assert_allclose(horizontal(flt.bias), horizontal(GYRO_BIAS), atol=2e-3)
    assert abs(np.dot(flt.bias - np.asarray(GYRO_BIAS), up)) < 0.02  # time constant ~1/ki_mag
    heading = np.degrees(angle_between(est[-1], s.q[-1]))
    assert heading < 1.0


def test_initialisation_from_accel_and_mag_is_immediately_right():
    s = make_stream(static(12.0, -7.0, 60.0), 1.0, seed=2)
    flt = MahonyFilter()
    q = flt.update(s.gyro[0], s.accel[0], s.mag[0], 0.01)
    assert flt.status.reinitialized
    assert math.degrees(angle_between(q, s.q[0])) < 1.5


@settings(max_examples=60, deadline=None)
@given(st.floats(-80, 80), st.floats(-80, 80), st.floats(-179, 179))
def test_orientation_from_accel_mag_inverts_the_measurement_model(roll, pitch, yaw):
    q = quat_from_euler(math.radians(roll), math.radians(pitch), math.radians(yaw))
    R = quat_to_matrix(q)
    est = orientation_from_accel_mag(R.T @ [0.0, 0.0, G], R.T @ MAG_WORLD)
    assert math.degrees(angle_between(est, q)) < 1e-6
    tilt_only = orientation_from_accel_mag(R.T @ [0.0, 0.0, G])
    assert math.degrees(tilt_between(tilt_only, q)) < 1e-6


def test_declination_makes_world_y_true_north():
    """With the field 21.5 deg west of north (the sim's Sao Paulo field), the heading is true."""
    decl = math.atan2(-6.5, 16.5)
    field = np.array([22e-6 * math.sin(decl), 22e-6 * math.cos(decl), -40e-6])
    q_true = quat_from_euler(0.1, -0.2, 0.7)
    R = quat_to_matrix(q_true)
    init = orientation_from_accel_mag(R.T @ [0.0, 0.0, G], R.T @ field, declination=decl)
    assert math.degrees(angle_between(init, q_true)) < 1e-6
    flt = MahonyFilter(FusionConfig(declination=decl), q0=quat_from_euler(0.1, -0.2, 0.2))
    for _ in range(3000):
        q = flt.update([0.0, 0.0, 0.0], R.T @ [0.0, 0.0, G], R.T @ field, 0.01)
    assert math.degrees(angle_between(q, q_true)) < 0.1
    uncorrected = orientation_from_accel_mag(R.T @ [0.0, 0.0, G], R.T @ field)
    assert math.degrees(angle_between(uncorrected, q_true)) == pytest.approx(
        abs(math.degrees(decl)), abs=0.01)


def test_rocking_body_rms_tilt_error_below_one_degree():
    s = make_stream(rocking, 40.0, bias=GYRO_BIAS, seed=3)
    flt = MahonyFilter()
    est = run_filter(flt, s)
    err = tilt_errors_deg(est, s.q)
    rms = float(np.sqrt(np.mean(err[s.t >= 20.0] ** 2)))
    assert rms < 1.0, f'RMS tilt error while rocking {rms:.3f} deg'


PLAIN = FusionConfig(accel_tau=0.0, accel_gate_low=10.0, accel_gate_high=11.0)


@pytest.mark.parametrize('shaking', [impacts, vibration])
def test_impacts_and_vibration_do_not_tilt_the_estimate(shaking):
    """Zero-mean accelerations, as on a robot that stays where it is, must not tilt it.

    The world-frame low-pass and the gate remove them; the plain Mahony filter does not.
    """
    s = make_stream(static(5.0, -3.0, 30.0), 30.0, bias=GYRO_BIAS, seed=4, accel_world=shaking)
    ours = tilt_errors_deg(run_filter(MahonyFilter(), s), s.q)
    plain = tilt_errors_deg(run_filter(MahonyFilter(PLAIN), s), s.q)
    last = s.t >= 20.0
    assert ours[last].max() < 0.5, ours[last].max()
    assert plain[last].max() > 2.0 * ours[last].max()


def test_gating_the_raw_accelerometer_is_biased_by_vibration():
    """Why the gate acts on the low-passed force: on raw samples it keeps only the vibration
    phases with |a| close to g, which are the ones with the largest horizontal part."""
    s = make_stream(static(5.0, -3.0, 30.0), 30.0, bias=GYRO_BIAS, seed=4, accel_world=vibration)
    raw_gate = tilt_errors_deg(run_filter(MahonyFilter(FusionConfig(accel_tau=0.0)), s), s.q)
    assert raw_gate[s.t >= 20.0].max() > 5.0


def test_disturbed_magnetometer_does_not_tilt_the_estimate():
    """A field rotated 40 deg (steel nearby) moves the heading only."""
    s = make_stream(static(10.0, 10.0, 0.0), 30.0, bias=GYRO_BIAS, seed=5)
    R = quat_to_matrix(s.q[0])
    bad = quat_to_matrix(quat_from_euler(0.7, 0.0, 0.0))
    s.mag = np.array([R.T @ (bad @ MAG_WORLD) for _ in s.t])
    err = tilt_errors_deg(run_filter(MahonyFilter(), s), s.q)
    assert err[s.t >= 20.0].max() < 0.5


def test_non_finite_gyro_and_bad_dt_are_refused_and_leave_state_unchanged():
    flt = MahonyFilter()
    flt.update([0.0, 0.0, 0.0], [0.0, 0.0, G], None, 0.01)
    q, b = flt.q.copy(), flt.bias.copy()
    with pytest.raises(FusionInputError, match=r'gyro: non-finite sample'):
        flt.update([math.nan, 0.0, 0.0], [0.0, 0.0, G], None, 0.01)
    with pytest.raises(FusionInputError, match=r'dt: expected a positive finite step'):
        flt.update([0.0, 0.0, 0.0], [0.0, 0.0, G], None, 0.0)
    with pytest.raises(FusionInputError, match=r'dt: expected a positive finite step'):
        flt.update([0.0, 0.0, 0.0], [0.0, 0.0, G], None, math.inf)
    with pytest.raises(FusionInputError, match=r'gyro: expected a \(3,\) vector'):
        flt.update([0.0, 0.0], [0.0, 0.0, G], None, 0.01)
    np.testing.assert_array_equal(flt.q, q)
    np.testing.assert_array_equal(flt.bias, b)


def test_nan_accel_and_mag_are_skipped_not_used():
    flt = MahonyFilter()
    flt.update([0.0, 0.0, 0.0], [0.0, 0.0, G], [0.0, 1.0, -1.0], 0.01)
    flt.update([0.0, 0.0, 0.1], [math.nan, 0.0, G], [math.nan, 1.0, -1.0], 0.01)
    assert flt.status.accel_rejected and flt.status.mag_rejected
    assert flt.status.accel_weight == 0.0 and not flt.status.mag_used
    assert np.all(np.isfinite(flt.q))
    # pure gyro propagation: 0.1 rad/s for 10 ms about z
    assert math.isclose(angle_between(flt.q, [0.0, 0.0, 0.0, 1.0]), 1e-3, rel_tol=1e-6)


def test_no_attitude_without_a_usable_accelerometer_sample():
    with pytest.raises(FusionInputError, match=r'accel: no usable sample to initialise'):
        MahonyFilter().update([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], None, 0.01)
    with pytest.raises(FusionInputError, match=r'accel: cannot initialise the attitude'):
        orientation_from_accel_mag([math.nan, 0.0, 1.0])


def test_attitude_waits_for_an_accelerometer_sample_at_rest():
    """A falling or shaken body (|a| away from g) gives no attitude; the first sample at
    rest does."""
    flt = MahonyFilter()
    with pytest.raises(FusionInputError, match=r'accel: \|a\| = 2.94 m/s\^2 is not gravity'):
        flt.update([0.0, 0.0, 0.0], [0.0, 0.0, 0.3 * G], None, 0.01)
    assert flt.q is None
    R = quat_to_matrix(quat_from_euler(0.2, -0.1, 0.0))
    q = flt.update([0.0, 0.0, 0.0], R.T @ [0.0, 0.0, G], None, 0.01)
    assert math.degrees(tilt_between(q, quat_from_euler(0.2, -0.1, 0.0))) < 1e-6


def test_large_tilt_errors_teach_no_bias():
    """Started 30 deg off, the filter learns no bias until its tilt error is below 10 deg,
    so the start does not wind the bias up (which would tilt it for seconds afterwards)."""
    s = make_stream(static(0.0, 0.0, 0.0), 12.0, gyro_noise=0.0, accel_noise=0.0,
                    mag_noise=0.0)
    flt = MahonyFilter(q0=quat_from_euler(math.radians(30.0), 0.0, 0.0))
    est = run_filter(flt, s)
    err = tilt_errors_deg(est, s.q)
    big = np.flatnonzero(err > 10.0)
    assert 50 < len(big) and big[-1] == len(big) - 1  # the error falls through 10 deg once
    flt2 = MahonyFilter(q0=quat_from_euler(math.radians(30.0), 0.0, 0.0))
    for k in range(len(big)):
        flt2.update(s.gyro[k], s.accel[k], s.mag[k], 0.01)
        assert np.all(flt2.bias == 0.0)
    # with no bias to learn, what it learns after is only the end of the transient
    assert np.linalg.norm(flt.bias) < math.radians(0.5)
    assert err[-1] < 0.1


def test_gap_reinitialises_attitude_and_keeps_bias():
    flt = MahonyFilter(bias0=[0.01, 0.0, 0.0], q0=quat_from_euler(0.5, 0.0, 0.0))
    R = quat_to_matrix(quat_from_euler(0.1, 0.0, 0.0))
    q = flt.update([0.0, 0.0, 0.0], R.T @ [0.0, 0.0, G], None, 2.0)
    assert flt.status.reinitialized
    assert math.degrees(tilt_between(q, quat_from_euler(0.1, 0.0, 0.0))) < 1e-6
    np.testing.assert_array_equal(flt.bias, [0.01, 0.0, 0.0])


def test_config_rejects_inverted_gate():
    with pytest.raises(ValueError, match=r'FusionConfig.accel_gate_high: invalid value'):
        FusionConfig(accel_gate_low=0.3, accel_gate_high=0.2)


# --- comparison against the independent implementation in ``ahrs`` ------------------------
# ahrs quaternions are (w, x, y, z); its Mahony filter works in ENU with the same
# q_world_body meaning (gravity reference +z, field reference north +y), so only the
# component order differs. Its gyro integration is first order; ours is exact.

def _to_xyzw(q_wxyz: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.column_stack([q_wxyz[:, 1:], q_wxyz[:, :1]])


def _to_wxyz(q_xyzw: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.concatenate([q_xyzw[3:], q_xyzw[:3]])


def test_matches_ahrs_mahony_imu_on_the_same_stream():
    s = make_stream(rocking, 20.0, bias=GYRO_BIAS, seed=6)
    q0 = s.q[0]
    ref = ahrs.filters.Mahony(gyr=s.gyro, acc=s.accel, frequency=100.0, k_P=1.0, k_I=0.3,
                              q0=_to_wxyz(q0))
    theirs = _to_xyzw(ref.Q)
    # ahrs starts at q0 and updates from sample 1 on; ours updated from sample 0 as well
    flt = MahonyFilter(FusionConfig(kp=1.0, ki=0.3, accel_tau=0.0, accel_gate_low=10.0,
                                    accel_gate_high=11.0), q0=q0)
    ours = np.array([flt.update(s.gyro[k], s.accel[k], None, 0.01) for k in range(1, len(s.t))])
    diff = np.degrees([angle_between(a, b) for a, b in zip(ours, theirs[1:], strict=True)])
    assert diff.max() < 0.1, f'max difference to ahrs.Mahony {diff.max():.4f} deg'


def test_tilt_agrees_with_ahrs_madgwick_marg_and_beats_it_on_bias():
    """Madgwick has no bias state: with a biased gyro its tilt error is larger than ours."""
    s = make_stream(rocking, 30.0, bias=GYRO_BIAS, seed=7)
    ours = run_filter(MahonyFilter(q0=s.q[0]), s)
    ref = ahrs.filters.Madgwick(gyr=s.gyro, acc=s.accel, mag=s.mag * 1e6, frequency=100.0,
                                gain=0.1, q0=_to_wxyz(s.q[0]))
    theirs = _to_xyzw(ref.Q)
    last = s.t >= 15.0
    ours_err = tilt_errors_deg(ours, s.q)[last]
    theirs_err = tilt_errors_deg(theirs, s.q)[last]
    between = np.degrees([tilt_between(a, b) for a, b in zip(ours[last], theirs[last],
                                                             strict=True)])
    assert between.max() < 3.0
    assert np.sqrt(np.mean(ours_err ** 2)) < np.sqrt(np.mean(theirs_err ** 2))


def test_orientation_covariance_widens_yaw_without_a_heading_reference() -> None:
    from myrmex_control.fusion import FusionStatus, orientation_covariance

    with_mag = orientation_covariance(FusionStatus(initialized=True, mag_used=True), True,
                                      0.01, 0.05, 0.5)
    gyro_only = orientation_covariance(FusionStatus(initialized=True), False, 0.01, 0.05, 0.5)
    reinit = orientation_covariance(FusionStatus(initialized=True, reinitialized=True), True,
                                    0.01, 0.05, 0.5)
    assert with_mag == pytest.approx([1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 2.5e-3])
    assert gyro_only[8] == pytest.approx(0.25) and gyro_only[0] == pytest.approx(1e-4)
    assert reinit[8] == pytest.approx(2.5e-3)


def test_corrected_rate_removes_the_bias_estimate() -> None:
    flt = MahonyFilter(bias0=np.array([0.01, -0.02, 0.03]))
    assert flt.corrected_rate([0.1, 0.1, 0.1]) == pytest.approx([0.09, 0.12, 0.07])

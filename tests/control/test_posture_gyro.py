"""Gyro-rate damping of the attitude loop (``gyro_damping``, ``control_mode: adaptive``).

The plant: the robot on six feet on a platform that tilts under it (feet fixed on the
platform), servos that reach each command one period late, the body's attitude from where
the commanded feet put it on the platform; the gyro reads the body's rotation over the last
period. The disturbance: the platform pitches at 0.1 rad/s for 0.3 s (1.7 deg), a body
tipping onto a foot over lower ground.
"""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
from sensor_msgs.msg import Imu

from myrmex_control import _kin
from myrmex_control.posture import PostureCore
from myrmex_control.posture_attitude import body_to_euler_rates, euler_rates_to_body
from myrmex_control.posture_io import imu_attitude
from myrmex_control.posture_types import (
    BodyTwist,
    ImuAttitude,
    JointSample,
    PostureConfig,
    PostureInputs,
    PostureState,
    SwingTargets,
)
from myrmex_kinematics.model import load_model

MODEL = load_model()
DIST_RATE = 0.1
DIST_TICKS = range(2, 6)


def _rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _pitch_of_feet(p_body: np.ndarray, p_world: np.ndarray) -> float:
    """Pitch (rad) of the body whose feet at ``p_body`` (base_link) stand at ``p_world``."""
    cb, cw = p_body.mean(0), p_world.mean(0)
    U, _, Vt = np.linalg.svd((p_body - cb).T @ (p_world - cw))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return math.asin(-max(-1.0, min(1.0, R[2, 0])))


def run_disturbance(config: PostureConfig, gyro: bool = True, seconds: float = 2.0
                    ) -> list[float]:
    """Body pitch (rad) per tick through the platform's tilt pulse."""
    core = PostureCore(MODEL, config)
    state = PostureState()
    dt = config.period
    feet_world = np.asarray(_kin.fk(MODEL, MODEL.q_stand), dtype=float).reshape(6, 3)
    executed = np.asarray(MODEL.q_stand, dtype=float).copy()  # what the servos hold now
    pending = executed.copy()  # the last command, reached one period later
    pitch, rate = 0.0, 0.0
    pitches = []
    for k in range(round(seconds / dt)):
        t = k * dt
        imu = ImuAttitude(t, 0.0, pitch, np.array([0.0, rate, 0.0]) if gyro else None)
        cmd, state = core.tick(t, state, PostureInputs(
            imu=imu, joint_states=JointSample(t, executed.copy()),
            swing_targets=SwingTargets(t, {}),
            body_twist=BodyTwist(t, np.zeros(3), np.zeros(3))))
        assert cmd.q is not None
        executed, pending = pending, cmd.q.copy()
        if k in DIST_TICKS:
            feet_world = feet_world @ _rot_y(DIST_RATE * dt).T
        new = _pitch_of_feet(np.asarray(_kin.fk(MODEL, executed), dtype=float).reshape(6, 3),
                             feet_world)
        rate, pitch = (new - pitch) / dt, new
        pitches.append(pitch)
    return pitches


ADAPTIVE = PostureConfig(control_mode='adaptive')


def test_gyro_damping_lowers_the_peak_of_a_tilt_disturbance() -> None:
    """The peak of the pulse's tilt is about a tenth lower with the D term (0.86 deg against
    0.97 deg), and the loop still settles (it rings a little longer: the gyro also reads the
    loop's own correction, one period late)."""
    plain = run_disturbance(ADAPTIVE, seconds=3.0)
    damped = run_disturbance(PostureConfig(control_mode='adaptive', gyro_damping=0.3),
                             seconds=3.0)
    peak_plain, peak_damped = max(map(abs, plain)), max(map(abs, damped))
    assert peak_plain > 0.8 * DIST_RATE * len(DIST_TICKS) * ADAPTIVE.period * 0.5
    assert peak_damped < 0.92 * peak_plain, (peak_plain, peak_damped)
    assert abs(plain[-1]) < 0.01 * peak_plain
    assert abs(damped[-1]) < 0.05 * peak_plain


def test_gyro_damping_needs_the_rate_and_the_adaptive_mode() -> None:
    """Without a gyro rate, or in the paper's mode, the command is the P law's."""
    base = run_disturbance(ADAPTIVE)
    np.testing.assert_allclose(
        run_disturbance(PostureConfig(control_mode='adaptive', gyro_damping=0.3), gyro=False),
        base, atol=1e-12)
    np.testing.assert_allclose(run_disturbance(PostureConfig(gyro_damping=0.3)),
                               run_disturbance(PostureConfig()), atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(-1.2, 1.2), st.floats(-2.0, 2.0), st.floats(-2.0, 2.0),
       st.floats(-2.0, 2.0))
def test_body_to_euler_rates_inverts_euler_rates_to_body(roll: float, pitch: float,
                                                         droll: float, dpitch: float,
                                                         dyaw: float) -> None:
    w = euler_rates_to_body(roll, pitch, droll, dpitch, dyaw)
    back = body_to_euler_rates(roll, pitch, w)
    np.testing.assert_allclose(back, (droll, dpitch), atol=1e-9)


def test_imu_attitude_carries_the_angular_velocity() -> None:
    msg = Imu()
    msg.orientation.w = 1.0
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = 0.1, -0.2, 0.3
    sample = imu_attitude(msg)
    assert sample is not None and sample.rate is not None
    np.testing.assert_allclose(sample.rate, [0.1, -0.2, 0.3])
    msg.angular_velocity.x = math.nan
    sample = imu_attitude(msg)
    assert sample is not None and sample.rate is None

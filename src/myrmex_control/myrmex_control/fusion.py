"""9-DoF attitude estimation: Mahony's explicit complementary filter with gyro-bias estimation.

Frames and units (REP-103/REP-145): the world is ENU (x east, y north, z up); the body is
``imu_link`` (aligned with ``base_link``). Angular velocity in rad/s, specific force in
m/s^2 (at rest the accelerometer reads ``+g`` along the body's up direction), magnetic field
in any unit (only its direction is used; ``sensor_msgs/MagneticField`` carries tesla). The
estimate is ``q_world_body`` in ROS order ``(x, y, z, w)``: ``v_world = R(q) v_body``.

Why Mahony (Mahony, Hamel, Pflimlin, IEEE TAC 2008, "explicit complementary filter"):

* gyro bias is a state of the observer (the integral term), so a constant bias gives zero
  steady-state tilt error, which a plain complementary filter or Madgwick's IMU filter
  without its bias term does not. The ITG-3200 has a bias of up to a few deg/s;
* it is two gains with a clear meaning: ``kp`` (rad/s per rad of error, the crossover of the
  gyro/accelerometer blend, ~``1/kp`` s) and ``ki`` (bias time constant);
* its error is a rotation vector, so three changes are exact and cheap: heading-only use of the
  magnetometer (the error of the horizontal field's direction, about the estimated vertical,
  so a disturbed field never tilts the estimate and the inclination does not scale the gain)
  a low-pass of the specific force in the world frame (``accel_tau``, 50 ms: leg vibration
  and foot impacts average out, and since gravity does not turn in the world frame the
  low-pass adds no lag when the body rotates), and a gate that fades the accelerometer
  correction out when the low-passed ``|a|`` departs from ``g``, as Valenti et al. 2015 do;
* the ``ahrs`` package has an independent implementation of the same observer, so the tests
  can compare like with like (``tests/control/test_fusion_ahrs.py``).

The gyro is integrated with the exact quaternion exponential over ``dt``.

Inputs are checked, never trusted: a non-finite or mis-shaped gyro sample, a rate beyond the
gyro's range (``max_rate``), or a ``dt`` that is
not positive and finite, raises :class:`~myrmex_control.errors.FusionInputError` and leaves the
state unchanged; a non-finite or zero accelerometer or magnetometer sample is skipped (the
update runs without it, ``FusionStatus`` says so); a ``dt`` longer than ``max_dt`` (a gap in
the stream) re-initialises the attitude from the accelerometer and magnetometer and keeps the
bias estimate. The attitude starts only from an accelerometer sample close to gravity
(``accel_gate_low``), and tilt errors above 10 degrees (a fall, a push, the start) teach the
bias nothing, so that a transient cannot wind it up.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myrmex_kinematics.quaternion import (
    quat_from_euler,
    quat_from_matrix,
    quat_from_rotvec,
    quat_multiply,
    quat_to_matrix,
)

from .errors import FusionInputError

__all__ = [
    'STANDARD_GRAVITY',
    'FusionConfig',
    'FusionStatus',
    'MahonyFilter',
    'orientation_covariance',
    'orientation_from_accel_mag',
]

FloatArray = NDArray[np.float64]
STANDARD_GRAVITY = 9.80665
HEADING_LEARN_LIMIT = math.sin(math.radians(5.0))  # larger heading errors teach no bias
TILT_LEARN_LIMIT = math.sin(math.radians(10.0))  # larger tilt errors teach no bias


@dataclass(frozen=True)
class FusionConfig:
    """Gains and limits of :class:`MahonyFilter`.

    Attributes:
        kp: proportional gain, rad/s per rad of attitude error.
        ki: integral gain (gyro bias) of the tilt error, rad/s^2 per rad; 0 disables it.
        ki_mag: integral gain of the heading error (the bias about the vertical).
        mag_gain: weight of the magnetometer (heading) error relative to the accelerometer's.
        accel_gate_low: relative deviation ``| |a| - g | / g`` below which the accelerometer
            correction has full weight.
        accel_gate_high: deviation above which the accelerometer correction is ignored;
            the weight falls linearly in between.
        accel_tau: time constant of the low-pass applied to the specific force, seen in the
            world frame, before it is compared with gravity, s (0: none).
        bias_limit: bound on each component of the bias estimate, rad/s.
        max_dt: longest step integrated, s; a longer gap re-initialises the attitude.
        max_rate: largest angular rate accepted on any axis, rad/s (the gyro's range: a
            larger reading is a fault, not motion).
        declination: magnetic declination, rad (east positive), so that world y is true
            north as REP-103 ENU wants.
        gravity: magnitude of gravity, m/s^2.
    """

    kp: float = 1.0
    ki: float = 0.3
    ki_mag: float = 0.02
    mag_gain: float = 1.0
    accel_gate_low: float = 0.1
    accel_gate_high: float = 0.3
    accel_tau: float = 0.05
    bias_limit: float = 0.2
    max_dt: float = 0.1
    max_rate: float = math.radians(2000.0)  # ITG-3200 full scale
    declination: float = 0.0
    gravity: float = STANDARD_GRAVITY

    def __post_init__(self) -> None:
        checks = {
            'kp': self.kp >= 0.0, 'ki': self.ki >= 0.0, 'ki_mag': self.ki_mag >= 0.0,
            'mag_gain': self.mag_gain >= 0.0,
            'accel_gate_low': self.accel_gate_low >= 0.0,
            'accel_gate_high': self.accel_gate_high > self.accel_gate_low,
            'bias_limit': self.bias_limit > 0.0, 'max_dt': self.max_dt > 0.0,
            'max_rate': self.max_rate > 0.0,
            'declination': abs(self.declination) <= math.pi,
            'gravity': self.gravity > 0.0,
        }
        for name, ok in checks.items():
            value = getattr(self, name)
            if not ok or not math.isfinite(value):
                msg = f'FusionConfig.{name}: invalid value {value!r}'
                raise ValueError(msg)


@dataclass(frozen=True)
class FusionStatus:
    """What the last :meth:`MahonyFilter.update` did.

    Attributes:
        initialized: an attitude estimate exists.
        reinitialized: this update (re)initialised the attitude from accel (+ mag).
        accel_weight: weight given to the accelerometer correction, 0..1 (0 if skipped).
        accel_rejected: the accelerometer sample was non-finite or zero.
        mag_used: the magnetometer corrected the heading in this update.
        mag_rejected: a magnetometer sample was given but was non-finite, zero or parallel
            to gravity.
    """

    initialized: bool = False
    reinitialized: bool = False
    accel_weight: float = 0.0
    accel_rejected: bool = False
    mag_used: bool = False
    mag_rejected: bool = False


def orientation_covariance(status: FusionStatus, heading_referenced: bool,
                           tilt_stddev: float, yaw_stddev: float,
                           yaw_stddev_without_mag: float) -> list[float]:
    """Row-major 3x3 covariance (rad²) of an orientation estimate, as sensor_msgs/Imu carries it.

    Roll and pitch get ``tilt_stddev``; yaw gets ``yaw_stddev`` when the magnetometer
    referenced the heading in this update (or re-initialised it), otherwise the larger
    ``yaw_stddev_without_mag`` of a heading that only integrates the gyro.

    Args:
        status: the status of the update that produced the estimate.
        heading_referenced: a magnetometer sample was given to that update.
        tilt_stddev, yaw_stddev, yaw_stddev_without_mag: standard deviations, rad.
    """
    tilt = tilt_stddev ** 2
    with_mag = status.mag_used or (status.reinitialized and heading_referenced)
    yaw = (yaw_stddev if with_mag else yaw_stddev_without_mag) ** 2
    return [tilt, 0.0, 0.0, 0.0, tilt, 0.0, 0.0, 0.0, yaw]


def _vector(name: str, value: ArrayLike) -> FloatArray:
    v = np.asarray(value, dtype=float)
    if v.shape != (3,):
        msg = f'{name}: expected a (3,) vector, got shape {v.shape}'
        raise FusionInputError(msg)
    return v


def _norm(v: FloatArray) -> float:
    # math on three floats: np.linalg.norm costs ten times more for a (3,) vector
    return math.sqrt(float(v[0]) ** 2 + float(v[1]) ** 2 + float(v[2]) ** 2)


def _usable(v: FloatArray | None) -> bool:
    return v is not None and math.isfinite(float(v[0]) + float(v[1]) + float(v[2])) and (
        _norm(v) > 1e-12)


def orientation_from_accel_mag(accel: ArrayLike, mag: ArrayLike | None = None,
                               declination: float = 0.0) -> FloatArray:
    """Stateless attitude ``q_world_body`` ``(x, y, z, w)`` from one accel (+ mag) sample.

    Args:
        accel: ``(3,)`` specific force in the body frame, m/s^2 (only its direction is used).
        mag: ``(3,)`` magnetic field in the body frame, or ``None``; with it, world x points
            east and y true north (the horizontal field points ``declination`` east of
            north); without it, the heading is zero (the body x axis projects on world x).
        declination: magnetic declination, rad, positive when magnetic north is east of
            true north.

    Raises:
        FusionInputError: the accelerometer sample is non-finite or zero.
    """
    a = _vector('accel', accel)
    if not _usable(a):
        msg = f'accel: cannot initialise the attitude from {a.tolist()}'
        raise FusionInputError(msg)
    up = a / np.linalg.norm(a)
    m = None if mag is None else _vector('mag', mag)
    if _usable(m):
        assert m is not None
        east = np.cross(m, up)
        if np.linalg.norm(east) > 1e-6 * np.linalg.norm(m):
            east /= np.linalg.norm(east)
            north = np.cross(up, east)
            # Rows of R_world_body are the (magnetic) world axes seen in the body frame;
            # true ENU is the magnetic one turned by -declination about the vertical.
            q_mag = quat_from_matrix(np.vstack([east, north, up]))
            return quat_multiply(quat_from_euler(0.0, 0.0, -declination), q_mag)
    roll = math.atan2(up[1], up[2])
    pitch = math.atan2(-up[0], math.hypot(up[1], up[2]))
    return quat_from_euler(roll, pitch, 0.0)


class MahonyFilter:
    """Attitude and gyro-bias observer; one :meth:`update` per IMU sample.

    Attributes:
        config: the gains and limits.
        q: current estimate ``q_world_body`` ``(x, y, z, w)``, or ``None`` before the first
            sample.
        bias: ``(3,)`` gyro bias estimate in the body frame, rad/s.
        status: what the last update did.
    """

    def __init__(self, config: FusionConfig | None = None,
                 q0: ArrayLike | None = None, bias0: ArrayLike | None = None) -> None:
        """Create the filter, optionally with an initial attitude and bias.

        Args:
            config: gains and limits (defaults if ``None``).
            q0: ``(4,)`` initial ``q_world_body`` ``(x, y, z, w)``; ``None`` initialises from
                the first sample.
            bias0: ``(3,)`` initial gyro bias, rad/s.
        """
        self.config = config or FusionConfig()
        self.q: FloatArray | None = None
        if q0 is not None:
            q = np.asarray(q0, dtype=float)
            if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-9:
                msg = f'q0: expected a finite non-zero (4,) quaternion, got {q.tolist()}'
                raise FusionInputError(msg)
            self.q = q / np.linalg.norm(q)
        self.bias: FloatArray = (np.zeros(3) if bias0 is None
                                 else _vector('bias0', bias0).copy())
        self.status = FusionStatus(initialized=self.q is not None)
        self._accel_lp: FloatArray | None = None

    @property
    def config(self) -> FusionConfig:
        """The gains and limits (assign a new :class:`FusionConfig` to change them)."""
        return self._config

    @config.setter
    def config(self, config: FusionConfig) -> None:
        self._config = config
        self._cos_decl = math.cos(config.declination)
        self._sin_decl = math.sin(config.declination)

    def reset(self) -> None:
        """Forget the attitude (the next sample initialises it); keep the bias estimate."""
        self.q = None
        self.status = FusionStatus()

    def corrected_rate(self, gyro: ArrayLike) -> FloatArray:
        """``gyro`` (rad/s, imu_link, shape (3,)) with the estimated bias removed."""
        return _vector('gyro', gyro) - self.bias

    def accel_weight(self, accel_norm: float) -> float:
        """Weight 0..1 of an accelerometer sample of magnitude ``accel_norm`` (m/s^2)."""
        cfg = self.config
        deviation = abs(accel_norm - cfg.gravity) / cfg.gravity
        if deviation <= cfg.accel_gate_low:
            return 1.0
        if deviation >= cfg.accel_gate_high:
            return 0.0
        return (cfg.accel_gate_high - deviation) / (cfg.accel_gate_high - cfg.accel_gate_low)

    def update(self, gyro: ArrayLike, accel: ArrayLike | None, mag: ArrayLike | None,
               dt: float) -> FloatArray:
        """Advance the estimate by one sample; returns ``q_world_body`` ``(x, y, z, w)``.

        Args:
            gyro: ``(3,)`` angular velocity of the body in the body frame, rad/s.
            accel: ``(3,)`` specific force in the body frame, m/s^2, or ``None``.
            mag: ``(3,)`` magnetic field in the body frame (any unit), or ``None``.
            dt: time since the previous sample, s (from the sensor's stamps).

        Raises:
            FusionInputError: ``gyro`` is mis-shaped or non-finite, ``dt`` is not positive
                and finite, or there is no attitude yet and ``accel`` cannot provide one. The
                state is unchanged.
        """
        w = _vector('gyro', gyro)
        if not np.all(np.isfinite(w)):
            msg = f'gyro: non-finite sample {w.tolist()}'
            raise FusionInputError(msg)
        if float(np.max(np.abs(w))) > self.config.max_rate:
            msg = (f'gyro: {w.tolist()} rad/s is beyond the gyro range '
                   f'({self.config.max_rate:.2f} rad/s)')
            raise FusionInputError(msg)
        if not (math.isfinite(dt) and dt > 0.0):
            msg = f'dt: expected a positive finite step, got {dt!r} s'
            raise FusionInputError(msg)
        a = None if accel is None else _vector('accel', accel)
        m = None if mag is None else _vector('mag', mag)
        accel_ok = _usable(a)
        mag_ok = _usable(m)
        cfg = self.config

        if self.q is None or dt > cfg.max_dt:
            if not accel_ok:
                msg = 'accel: no usable sample to initialise the attitude from'
                raise FusionInputError(msg)
            assert a is not None
            norm_a0 = _norm(a)
            if abs(norm_a0 - cfg.gravity) > cfg.accel_gate_low * cfg.gravity:
                msg = (f'accel: |a| = {norm_a0:.2f} m/s^2 is not gravity (the body is '
                       'accelerating): no attitude yet')
                raise FusionInputError(msg)
            self.q = orientation_from_accel_mag(a, m if mag_ok else None,  # type: ignore[arg-type]
                                                cfg.declination)
            self.status = FusionStatus(initialized=True, reinitialized=True,
                                       accel_rejected=False, mag_used=mag_ok,
                                       mag_rejected=m is not None and not mag_ok)
            return self.q.copy()

        R = quat_to_matrix(self.q)
        up_est = R[2]  # the world vertical seen in the body frame
        error = np.zeros(3)
        heading_error = np.zeros(3)
        learn_tilt = True
        learn_heading = False
        weight = 0.0
        if accel_ok:
            assert a is not None
            # Low-pass the specific force in the world frame: vibration and foot impacts
            # average out, and rotating the body adds no lag (seen from the world, gravity
            # does not turn), which a low-pass in the body frame would.
            f_world = R @ a
            if self._accel_lp is None or cfg.accel_tau <= 0.0:
                self._accel_lp = f_world
            else:
                self._accel_lp = self._accel_lp + (dt / (cfg.accel_tau + dt)) * (
                    f_world - self._accel_lp)
            norm_a = _norm(self._accel_lp)
            if norm_a > 1e-9:
                weight = self.accel_weight(norm_a)
                # f_n x e_z = (f_y, -f_x, 0) / |f|, back into the body frame
                f = self._accel_lp
                e_world = np.array([float(f[1]), -float(f[0]), 0.0]) / norm_a
                error += weight * (R.T @ e_world)
                # A large tilt error is a transient (start, fall, push), not bias: learning
                # from it winds the bias up, which then tilts the estimate for seconds.
                learn_tilt = _norm(e_world) < TILT_LEARN_LIMIT
        mag_used = False
        mag_rejected = m is not None and not mag_ok
        if mag_ok:
            assert m is not None
            m_n = m / _norm(m)
            h = R @ m_n
            horizontal = math.hypot(h[0], h[1])
            if horizontal > 1e-3:
                # Heading only: the horizontal field seen in the world should point north
                # (+y). Its error (h_xy x north) is about the vertical, sin(heading error)
                # whatever the field's inclination, and never tilts the estimate.
                # sin of the angle from the field's expected direction, north turned by the
                # declination towards east, to the measured one: (h_xy x ref)_z.
                sin_heading = (h[0] * self._cos_decl - h[1] * self._sin_decl) / horizontal
                heading_error = cfg.mag_gain * sin_heading * up_est
                # A large heading error is a transient (start, disturbed field), not bias.
                learn_heading = abs(sin_heading) < HEADING_LEARN_LIMIT
                mag_used = True
            else:
                mag_rejected = True

        # The heading error feeds the bias with its own, smaller gain: about an axis that
        # is vertical now but tilts with the body later, a bias learnt from a lagging or
        # disturbed field would otherwise turn into a tilt error.
        if cfg.ki > 0.0 or cfg.ki_mag > 0.0:
            db = ((cfg.ki * error if learn_tilt else 0.0)
                  + (cfg.ki_mag * heading_error if learn_heading else 0.0))
            self.bias = np.clip(self.bias - db * dt, -cfg.bias_limit, cfg.bias_limit)
        omega = w - self.bias + cfg.kp * (error + heading_error)
        q = quat_multiply(self.q, quat_from_rotvec(omega * dt))
        self.q = q / math.sqrt(float(np.dot(q, q)))
        self.status = FusionStatus(initialized=True, reinitialized=False, accel_weight=weight,
                                   accel_rejected=not accel_ok, mag_used=mag_used,
                                   mag_rejected=mag_rejected)
        return self.q.copy()

"""Position-servo model of the Hitec HSR-5990TG: slew-rate limited set-point, stall torque.

The HSR-5990TG has no torque control: its controller drives the output towards the
commanded position as fast as the motor allows. The model keeps a set-point that moves
towards the command at no more than the no-load speed; the motor is asked for the
set-point's rate plus a gain times the position error, never more than the no-load
speed, and the physics engine's joint motor (an implicit, constraint-based velocity
loop) delivers that speed with at most the stall torque. The engine evaluates that speed
demand itself, from the joint position at the start of each step (see
:meth:`myrmex_sim.world.RobotBody.configure_servos`), so the set-points only have to be
sent while they move. An explicit PD torque loop was
tried and rejected: the light tibia (46 g) and the stall torque make it chatter in
contact at 400 Hz.

Datasheet figures (Hitec, "HSR Serial Communication / Hitec Robot Servos", 2007-09-23;
``myrmex_hw``'s ``docs/protocols.md``):

=========  ===============  =====================
supply     stall torque     no-load speed
=========  ===============  =====================
6.0 V      24 kg·cm         0.17 s / 60°
7.4 V      30 kg·cm         0.14 s / 60°
=========  ===============  =====================

Position read-back is in the HMI position units (600–2400 "µs" for ±90°, i.e. 0.1° per
unit, same section), which sets the encoder resolution of the simulated servo.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray

__all__ = [
    'HSR5990TG_6V0',
    'HSR5990TG_7V4',
    'HMI_POSITION_RESOLUTION',
    'ServoBank',
    'ServoSpec',
    'servo_spec',
]

_KGCM = 9.80665e-2  # N·m per kg·cm

#: Read-back resolution of the HMI position register: 1 unit = 0.1 degree, in radians.
HMI_POSITION_RESOLUTION = math.radians(0.1)


@dataclass(frozen=True)
class ServoSpec:
    """Datasheet limits of one servo model.

    Attributes:
        name: model and supply voltage.
        stall_torque: maximum output torque, N·m.
        no_load_speed: maximum output speed, rad/s.
        resolution: position read-back resolution, rad.
    """

    name: str
    stall_torque: float
    no_load_speed: float
    resolution: float = HMI_POSITION_RESOLUTION


#: HSR-5990TG at 6.0 V: 24 kg·cm, 0.17 s/60°.
HSR5990TG_6V0 = ServoSpec('HSR-5990TG @ 6.0 V', 24.0 * _KGCM, math.radians(60.0) / 0.17)
#: HSR-5990TG at 7.4 V: 30 kg·cm, 0.14 s/60°.
HSR5990TG_7V4 = ServoSpec('HSR-5990TG @ 7.4 V', 30.0 * _KGCM, math.radians(60.0) / 0.14)

_SPECS = {'6.0': HSR5990TG_6V0, '7.4': HSR5990TG_7V4}


def servo_spec(voltage: str) -> ServoSpec:
    """Datasheet spec of the HSR-5990TG at ``voltage`` (``'6.0'`` or ``'7.4'`` volts)."""
    try:
        return _SPECS[voltage]
    except KeyError:
        msg = f'servo_voltage: {voltage!r} is not one of {", ".join(_SPECS)}'
        raise ValueError(msg) from None


class ServoBank:
    """Set-points of ``n`` position servos, slew-limited to the no-load speed.

    Args:
        spec: servo limits.
        q_initial: initial positions (and targets), rad, shape ``(n,)``.
        q_lower: lower joint limits, rad, shape ``(n,)``; targets are clamped to them.
        q_upper: upper joint limits, rad, shape ``(n,)``.
    """

    def __init__(
        self,
        spec: ServoSpec,
        q_initial: NDArray[np.float64],
        q_lower: NDArray[np.float64],
        q_upper: NDArray[np.float64],
    ) -> None:
        self.spec = spec
        self.q_lower = np.asarray(q_lower, dtype=np.float64).copy()
        self.q_upper = np.asarray(q_upper, dtype=np.float64).copy()
        self.setpoint = np.clip(np.asarray(q_initial, dtype=np.float64), self.q_lower,
                                self.q_upper)
        self.target = self.setpoint.copy()
        self.rate = np.zeros_like(self.setpoint)
        self.speed = np.full_like(self.setpoint, spec.no_load_speed)
        self._holding = False

    @property
    def holding(self) -> bool:
        """Whether every set-point sits on its target with zero rate, as the last update left it.

        While this holds, :meth:`update` would change nothing. A new command clears it.
        """
        return self._holding

    @property
    def size(self) -> int:
        """Number of servos."""
        return int(self.setpoint.shape[0])

    def command(self, indices: NDArray[np.intp], q_target: NDArray[np.float64],
                speed: NDArray[np.float64] | None = None) -> int:
        """Set new targets for the servos ``indices`` (rad); returns how many were clamped.

        Targets outside the joint limits are clamped to them, as the servo's end-point
        settings would.

        Args:
            indices: servo indices, ``(k,)``.
            q_target: targets, rad, ``(k,)``.
            speed: speed to move at, rad/s, ``(k,)`` (the HMI "set speed" command); 0 or
                ``None`` means the no-load speed, and faster values are capped at it.
        """
        q = np.asarray(q_target, dtype=np.float64)
        clipped = np.clip(q, self.q_lower[indices], self.q_upper[indices])
        self.target[indices] = clipped
        self._holding = False
        limit = self.spec.no_load_speed
        if speed is None:
            self.speed[indices] = limit
        else:
            s = np.abs(np.asarray(speed, dtype=np.float64))
            self.speed[indices] = np.where(s > 0.0, np.minimum(s, limit), limit)
        return int(np.count_nonzero(clipped != q))

    def update(self, dt: float) -> NDArray[np.float64]:
        """Move every set-point towards its target by at most its speed × ``dt``.

        Args:
            dt: time step, s.

        Returns:
            the new set-points, rad, shape ``(n,)`` (a view; do not modify).
        """
        step = self.speed * dt
        delta = np.minimum(np.maximum(self.target - self.setpoint, -step), step)
        self.setpoint += delta
        self.rate = delta / dt
        self._holding = not delta.any()
        return self.setpoint

    def quantise(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Positions ``q`` (rad) rounded to the read-back resolution."""
        res = self.spec.resolution
        return np.rint(np.asarray(q, dtype=np.float64) / res) * res

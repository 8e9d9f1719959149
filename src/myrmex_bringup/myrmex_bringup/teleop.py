"""Keyboard teleoperation as ``teleop_twist_keyboard`` does it: keys to a body twist.

Pure (no ROS, no terminal): :class:`KeyTeleop` turns one key at a time into the command the
``teleop_keyboard`` node publishes on ``cmd_vel``. The keys are teleop_twist_keyboard's::

    u i o     forward-left, forward, forward-right (turning)
    j k l     turn left, stop, turn right
    m , .     back-right, back, back-left (turning)
    U I O / J K L / M < >   the same with Shift: strafe instead of turning

``q``/``z`` scale both speeds by 1.1/0.9, ``w``/``x`` the linear speed only, ``e``/``c`` the
turn rate only, each capped at its maximum; space and every other key stop.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ['HELP', 'MOVE', 'SCALE', 'KeyTeleop', 'Twist2D']

# key: (forward, left, turn) in units of the linear speed (x, y) and the turn rate.
MOVE: dict[str, tuple[int, int, int]] = {
    'i': (1, 0, 0), 'o': (1, 0, -1), 'j': (0, 0, 1), 'l': (0, 0, -1), 'u': (1, 0, 1),
    ',': (-1, 0, 0), '.': (-1, 0, 1), 'm': (-1, 0, -1),
    'I': (1, 0, 0), 'O': (1, -1, 0), 'J': (0, 1, 0), 'L': (0, -1, 0), 'U': (1, 1, 0),
    '<': (-1, 0, 0), '>': (-1, -1, 0), 'M': (-1, 1, 0),
}
# key: (factor on the linear speed, factor on the turn rate)
SCALE: dict[str, tuple[float, float]] = {
    'q': (1.1, 1.1), 'z': (0.9, 0.9), 'w': (1.1, 1.0), 'x': (0.9, 1.0),
    'e': (1.0, 1.1), 'c': (1.0, 0.9),
}

HELP = """Drive the robot from the keyboard (publishes cmd_vel)
---------------------------
   u    i    o        Shift: strafe
   j    k    l           U    I    O
   m    ,    .           J    K    L
                         M    <    >
q/z: both speeds x1.1/x0.9   w/x: linear only   e/c: turn only
k, space or any other key: stop       Ctrl-C: stop and quit"""


@dataclass(frozen=True)
class Twist2D:
    """A planar body twist: forward and left speed (m/s), turn rate (rad/s, CCW)."""

    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0


class KeyTeleop:
    """The command and the speeds, changed one key at a time.

    Args:
        speed: linear speed of a move key, m/s (> 0, at most ``max_speed``).
        turn: turn rate of a move key, rad/s (> 0, at most ``max_turn``).
        max_speed: cap of the speed keys, m/s.
        max_turn: cap of the turn keys, rad/s.
    """

    def __init__(self, speed: float, turn: float, max_speed: float, max_turn: float) -> None:
        if not (0.0 < speed <= max_speed and 0.0 < turn <= max_turn):
            msg = (f'need 0 < speed <= max_speed and 0 < turn <= max_turn, got speed {speed}, '
                   f'max_speed {max_speed}, turn {turn}, max_turn {max_turn}')
            raise ValueError(msg)
        self.speed = speed
        self.turn = turn
        self.max_speed = max_speed
        self.max_turn = max_turn
        self._move = (0, 0, 0)

    @property
    def command(self) -> Twist2D:
        """The twist the current move key asks for at the current speeds."""
        fx, fy, fw = self._move
        return Twist2D(fx * self.speed, fy * self.speed, fw * self.turn)

    def press(self, key: str) -> bool:
        """Apply one key; ``True`` if it changed the speeds (worth a status line)."""
        if key in MOVE:
            self._move = MOVE[key]
            return False
        if key in SCALE:
            fs, ft = SCALE[key]
            self.speed = min(self.speed * fs, self.max_speed)
            self.turn = min(self.turn * ft, self.max_turn)
            return True
        self._move = (0, 0, 0)
        return False

    def status(self) -> str:
        """One line with the current speeds."""
        return f'speed {self.speed:.3f} m/s, turn {self.turn:.3f} rad/s'

"""The ``teleop_keyboard`` node: drive the robot from a terminal, without the ROS command line.

Reads keys from its terminal (raw input: one key at a time, no echo) and publishes
``cmd_vel`` (geometry_msgs/Twist, reliable, depth 10) as ``teleop_twist_keyboard`` does, with
its keys (:mod:`myrmex_bringup.teleop`). The current command is repeated at ``repeat_rate``
so that the gait planner's ``cmd_timeout`` (0.5 s) never stops a held command; it stops at
once when the node ends. Ctrl-C (a key in raw mode) publishes a stop and quits; the terminal
is restored however the node ends (Ctrl-C, SIGTERM, an error).

Run as ``ros2 run myrmex_bringup teleop_keyboard`` (or ``scripts/rosenv teleop_keyboard``),
with ``--ros-args -r __ns:=/robot1`` for a namespaced robot.
"""

from __future__ import annotations

from collections.abc import Sequence
import os
import select
import sys
import termios
import tty
from typing import Any

from geometry_msgs.msg import Twist
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from myrmex_bringup.teleop import HELP, KeyTeleop, Twist2D
from myrmex_ros_util.params import ParameterConfigError, ParamSpec, ParamTable
from myrmex_ros_util.spinning import run_node

__all__ = ['PARAMS', 'TeleopKeyboard', 'main']

_CTRL_C = '\x03'

PARAMS = ParamTable([
    ParamSpec('speed', 0.06, 'linear speed of a move key at start, m/s', (1e-4, 1.0),
              read_only=True),
    ParamSpec('turn', 0.3, 'turn rate of a turn key at start, rad/s', (1e-4, 5.0),
              read_only=True),
    ParamSpec('max_speed', 0.06, 'cap of the speed keys, m/s', (1e-4, 1.0), read_only=True),
    ParamSpec('max_turn', 0.6, 'cap of the turn keys, rad/s', (1e-4, 5.0), read_only=True),
    ParamSpec('repeat_rate', 10.0, 'rate at which the current command is repeated, Hz',
              (1.0, 100.0), read_only=True),
])


def _twist(command: Twist2D) -> Twist:
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.angular.z = command.vx, command.vy, command.wz
    return msg


class TeleopKeyboard(Node):
    """Keys from ``fd`` (a terminal in raw mode) to ``cmd_vel`` (node name ``teleop_keyboard``).

    Args:
        fd: file descriptor to read keys from (default: standard input).
    """

    def __init__(self, fd: int | None = None, **kwargs: Any) -> None:
        super().__init__('teleop_keyboard', **kwargs)
        self._params = PARAMS.declare(self)
        values = self._params.values
        try:
            self._keys = KeyTeleop(values['speed'], values['turn'], values['max_speed'],
                                   values['max_turn'])
        except ValueError as exc:
            raise ParameterConfigError(str(exc)) from None
        self._fd = sys.stdin.fileno() if fd is None else fd
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._pub = self.create_publisher(Twist, 'cmd_vel', reliable)
        self.create_timer(1.0 / values['repeat_rate'], self._tick)
        self._say(HELP + '\n' + self._keys.status())

    def _say(self, text: str) -> None:
        # Raw mode: the terminal does not turn \n into \r\n itself.
        sys.stdout.write(text.replace('\n', '\r\n') + '\r\n')
        sys.stdout.flush()

    def _tick(self) -> None:
        # Every key typed since the last tick, without blocking (select with no wait).
        while select.select([self._fd], [], [], 0.0)[0]:
            data = os.read(self._fd, 64).decode(errors='replace')
            if not data:  # end of input: stop and quit
                self.stop()
                return
            for key in data:
                if key == _CTRL_C:
                    self.stop()
                    return
                if self._keys.press(key):
                    self._say(self._keys.status())
        self._pub.publish(_twist(self._keys.command))

    def stop(self) -> None:
        """Publish a stop and end the node's spin."""
        self._keys.press('k')
        self._pub.publish(_twist(self._keys.command))
        # Reliable: the stop reaches every subscriber before the node goes (1 s at most).
        self._pub.wait_for_all_acked(Duration(seconds=1.0))
        self._say('stopped')
        self.context.try_shutdown()


def main(args: Sequence[str] | None = None) -> int:
    """Run ``teleop_keyboard`` on this terminal; returns 2 without one."""
    fd = sys.stdin.fileno()
    if not os.isatty(fd):
        sys.stderr.write('teleop_keyboard reads keys from a terminal; run it in one\n')
        return 2
    saved = termios.tcgetattr(fd)
    try:
        tty.setraw(fd)
        return run_node('teleop_keyboard', TeleopKeyboard, (ParameterConfigError,), args)
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)


if __name__ == '__main__':
    sys.exit(main())

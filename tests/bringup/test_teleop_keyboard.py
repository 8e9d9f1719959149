"""``teleop_keyboard``: keys typed on a real pseudo-terminal reach ``cmd_vel`` over DDS.

The installed executable runs as a process with a pty as its terminal; the test types keys
into the pty's master side, as a person at a keyboard would, and listens on ``cmd_vel`` with
rclpy. The terminal settings after the process ends must be those before it started.
"""

from __future__ import annotations

import os
import signal
import subprocess
import termios
from typing import Any

from hypothesis import given
from hypothesis import strategies as st
import pytest

from myrmex_bringup.env import find_executable, node_env
from myrmex_bringup.graph import NodeLaunch
from myrmex_bringup.launcher import load_parameters
from myrmex_bringup.nodes.teleop_keyboard import PARAMS
from myrmex_bringup.teleop import MOVE, SCALE, KeyTeleop

SPEED, TURN, MAX_SPEED, MAX_TURN = 0.06, 0.3, 0.06, 0.6


def test_the_teleop_twist_keyboard_keys() -> None:
    keys = KeyTeleop(SPEED, TURN, MAX_SPEED, MAX_TURN)
    expected = {'i': (SPEED, 0, 0), ',': (-SPEED, 0, 0), 'j': (0, 0, TURN), 'l': (0, 0, -TURN),
                'u': (SPEED, 0, TURN), 'o': (SPEED, 0, -TURN), 'J': (0, SPEED, 0),
                'L': (0, -SPEED, 0), 'k': (0, 0, 0), ' ': (0, 0, 0), '?': (0, 0, 0)}
    for key, (vx, vy, wz) in expected.items():
        keys.press(key)
        assert (keys.command.vx, keys.command.vy, keys.command.wz) == (vx, vy, wz), key
    assert keys.press('q') and keys.speed == MAX_SPEED and keys.turn == pytest.approx(0.33)
    keys.press('x')
    assert keys.speed == pytest.approx(0.054) and keys.turn == pytest.approx(0.33)


@given(st.text(alphabet=''.join(MOVE) + ''.join(SCALE) + 'k ', max_size=60))
def test_speeds_stay_within_their_caps(typed: str) -> None:
    keys = KeyTeleop(SPEED, TURN, MAX_SPEED, MAX_TURN)
    for key in typed:
        keys.press(key)
        assert 0 < keys.speed <= MAX_SPEED and 0 < keys.turn <= MAX_TURN
        assert abs(keys.command.vx) <= MAX_SPEED and abs(keys.command.wz) <= MAX_TURN


class _Teleop:
    """teleop_keyboard on a fresh pty, in the test's domain."""

    def __init__(self, domain: int) -> None:
        self.master, self.slave = os.openpty()
        self.before = termios.tcgetattr(self.slave)
        self.process = subprocess.Popen(
            [str(find_executable('myrmex_bringup', 'teleop_keyboard'))], env=node_env(domain),
            stdin=self.slave, stdout=self.slave, stderr=self.slave, start_new_session=True)

    def type(self, keys: str) -> None:
        os.write(self.master, keys.encode())

    def output(self) -> str:
        chunks = []
        os.set_blocking(self.master, False)
        while True:
            try:
                chunk = os.read(self.master, 65536)
            except (BlockingIOError, OSError):
                break
            if not chunk:
                break
            chunks.append(chunk)
        return b''.join(chunks).decode(errors='replace')

    def close(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait()
        os.close(self.master)
        os.close(self.slave)


@pytest.fixture
def teleop(ros_domain: int) -> Any:
    started: list[_Teleop] = []

    def start() -> _Teleop:
        started.append(_Teleop(ros_domain))
        return started[-1]

    yield start
    for t in started:
        t.close()


def _listen(harness: Any) -> list[tuple[float, float, float]]:
    from geometry_msgs.msg import Twist

    seen: list[tuple[float, float, float]] = []
    probe = harness.node('cmd_vel_probe')
    probe.create_subscription(Twist, 'cmd_vel', lambda m: seen.append(
        (m.linear.x, m.linear.y, m.angular.z)), 10)
    return seen


def test_keys_on_a_terminal_drive_cmd_vel_and_ctrl_c_stops_and_restores_it(
        rclpy_context: Any, teleop: Any) -> None:
    seen = _listen(rclpy_context)
    t = teleop()
    assert rclpy_context.spin_until(lambda: len(seen) >= 3, 30.0), t.output()
    assert seen[-1] == (0.0, 0.0, 0.0)  # nothing pressed yet: stand still
    assert termios.tcgetattr(t.slave)[3] & termios.ECHO == 0  # raw: no echo

    def held(command: tuple[float, float, float], repeats: int = 5) -> bool:
        start = len(seen)
        return rclpy_context.spin_until(
            lambda: seen[start:].count(command) >= repeats, 20.0)

    t.type('i')
    assert held((SPEED, 0.0, 0.0)), seen[-5:]  # repeated while nothing else is pressed
    t.type('j')
    assert held((0.0, 0.0, TURN)), seen[-5:]
    t.type('e')  # turn x1.1
    t.type('j')
    assert held((0.0, 0.0, pytest.approx(1.1 * TURN))), seen[-5:]
    t.type(' ')
    assert held((0.0, 0.0, 0.0)), seen[-5:]
    t.type('J')
    assert held((0.0, SPEED, 0.0)), seen[-5:]
    t.type('\x03')
    assert t.process.wait(timeout=20) == 0
    rclpy_context.spin_for(0.5)
    assert seen[-1] == (0.0, 0.0, 0.0)
    assert termios.tcgetattr(t.slave) == t.before
    text = t.output()
    assert 'u    i    o' in text and 'turn 0.330 rad/s' in text and 'stopped' in text


def test_a_terminated_teleop_restores_the_terminal(rclpy_context: Any, teleop: Any) -> None:
    seen = _listen(rclpy_context)
    t = teleop()
    assert rclpy_context.spin_until(lambda: len(seen) >= 2, 30.0), t.output()
    assert termios.tcgetattr(t.slave) != t.before
    t.process.send_signal(signal.SIGTERM)
    assert t.process.wait(timeout=20) == 0
    assert termios.tcgetattr(t.slave) == t.before


def test_the_config_file_holds_the_table_defaults() -> None:
    values = load_parameters(NodeLaunch('myrmex_bringup', 'teleop_keyboard', 'teleop_keyboard',
                                        ('teleop_keyboard.yaml',)))
    assert values == PARAMS.defaults()


def test_without_a_terminal_it_says_so(ros_domain: int) -> None:
    done = subprocess.run([str(find_executable('myrmex_bringup', 'teleop_keyboard'))],
                          env=node_env(ros_domain), stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 2
    assert 'teleop_keyboard reads keys from a terminal' in done.stderr

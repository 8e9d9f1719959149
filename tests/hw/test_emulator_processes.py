"""The emulator executables stop on SIGTERM or SIGINT whenever it comes, and take their link.

This is how a graph's emulators end: the launcher's SIGINT, or the kernel's SIGTERM when the
launcher dies (``PR_SET_PDEATHSIG``). A Python handler that set a ``threading.Event`` could
deadlock on the Event's own lock and leave the emulator running for good; the signal now
travels through a wakeup pipe. The delays put the signal at other points of the serving
loop each time, and the bursts send a second signal while the first is being handled.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
import signal
import subprocess
import time

import pytest

from myrmex_bringup.env import find_executable, node_env

pytestmark = pytest.mark.integration

DELAYS = (0.0, 0.013, 0.1, 0.37, 0.52, 1.1)  # s after the emulator printed its link
EXIT_LIMIT = 15.0  # s: a stop takes well under one (the serving thread's join is 2 s at most)


def _stop_at(executable: str, link: Path, delay: float, signals: tuple[int, ...]) -> int:
    process = subprocess.Popen(
        [str(find_executable('myrmex_hw', executable)), '--link', str(link)],
        env=node_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert process.stdout is not None
        assert process.stdout.readline().strip() == str(link)
        time.sleep(delay)
        for sig in signals:
            process.send_signal(sig)
        return process.wait(EXIT_LIMIT)
    finally:
        with contextlib.suppress(ProcessLookupError):
            process.kill()
        process.wait()


@pytest.mark.parametrize('executable', ['imu_emulator', 'servo_emulator'])
def test_an_emulator_stops_on_a_signal_at_any_moment_and_removes_its_link(
        executable: str, tmp_path: Path) -> None:
    plans = [(d, (signal.SIGTERM,)) for d in DELAYS] + [
        (d, (signal.SIGINT,)) for d in DELAYS[:3]] + [
        (d, (signal.SIGTERM, signal.SIGINT, signal.SIGTERM)) for d in DELAYS[:3]]
    for k, (delay, signals) in enumerate(plans):
        link = tmp_path / f'link{k}'
        code = _stop_at(executable, link, delay, signals)
        assert code == 0, f'{executable}: exit {code} after {signals} at {delay} s'
        assert not os.path.lexists(link), f'{executable} left {link} behind'

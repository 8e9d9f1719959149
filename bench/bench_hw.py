"""Full servo-bus cycle (18 writes + 18 reads) against the emulators on ptys, with wire timing.

Each emulator runs in its own process on the master side of a pty and clocks every byte
at the configured baud rate; the bus under test is the bridge's own ``SerialHmiBus`` /
``SerialDynamixelBus`` opening the pty slave like a USB adapter. Prints measured cycle
times next to the wire-time limit and the issue's target.

Run: ``scripts/rosenv python bench/bench_hw.py``
"""

from __future__ import annotations

import os
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
import time

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'src/myrmex_hw'))

from figures import figure  # noqa: E402

from myrmex_hw import hmi  # noqa: E402
from myrmex_hw.bus import SerialDynamixelBus, SerialHmiBus  # noqa: E402
from myrmex_hw.transport import SerialTransport  # noqa: E402

IDS = list(range(1, 19))
OUT = sys.stdout
CASES = [
    # name, protocol, baud, bus factory options, cycles, target (ms)
    ('HMI 19200 8N2, 1 frame/servo', 'hmi', 19200, {}, 40, 80.0),
    ('HMI 19200 8N2, separate read', 'hmi', 19200, {'mode': hmi.ReadMode.SEPARATE}, 10, None),
    ('Dynamixel 2.0 1M, sync write + sync read', 'dynamixel', 1_000_000, {}, 400, 4.5),
    ('Dynamixel 2.0 1M, sync write + fast sync read', 'dynamixel', 1_000_000,
     {'fast': True}, 400, None),
]


def start_emulator(protocol: str, baud: int, link: Path) -> subprocess.Popen[bytes]:
    env = {**os.environ, 'PYTHONPATH': str(REPO / 'src/myrmex_hw') + os.pathsep
           + os.environ.get('PYTHONPATH', '')}
    proc = subprocess.Popen([sys.executable, '-m', 'myrmex_hw.emulator.servo_emulator',
                             '--protocol', protocol, '--baud', str(baud), '--link', str(link)],
                            env=env, stdout=subprocess.PIPE)
    assert proc.stdout is not None
    proc.stdout.readline()  # the emulator prints its path once it serves
    return proc


def run_case(name, protocol, baud, opts, cycles, target, tmp: Path) -> None:
    link = tmp / f'{protocol}_{baud}'
    emulator = start_emulator(protocol, baud, link)
    try:
        if protocol == 'hmi':
            bus = SerialHmiBus(SerialTransport(str(link), baud, 2), IDS,
                               opts.get('mode', hmi.ReadMode.SET_POSITION_REPLY))
            ticks = (1400, 1600)
        else:
            bus = SerialDynamixelBus(SerialTransport(str(link), baud), IDS,
                                     fast_read=opts.get('fast', False))
            ticks = (1900, 2200)
        bus.open()
        assert bus.ping() == IDS, 'not every emulated servo answered'
        durations = []
        clean = []  # cycles in which every servo answered
        failures = 0
        for k in range(cycles + 5):
            t0 = time.perf_counter()
            result = bus.cycle(dict.fromkeys(IDS, ticks[k % 2]))
            dt = time.perf_counter() - t0
            if k >= 5:  # warm-up
                durations.append(dt)
                bad = len(result.timeouts) + len(result.errors)
                failures += bad
                if not bad:
                    clean.append(dt)
        bus.close()
    finally:
        emulator.terminate()
        emulator.wait(5)
    limit = bus.cycle_wire_time() * 1e3
    med = statistics.median(durations) * 1e3
    p95 = sorted(durations)[int(0.95 * len(durations)) - 1] * 1e3
    verdict = '' if target is None else ('  PASS' if med <= target else '  FAIL')
    goal = f'{target:6.1f}' if target is not None else '     -'
    med_ok = statistics.median(clean) * 1e3 if clean else float('nan')
    figure('bench_hw', f'{name}, median cycle', med, 'ms', at_most=target,
           source='this benchmark' if target is not None else '')
    OUT.write(f'{name:48s} {limit:8.2f} {goal} {med:8.2f} {p95:8.2f} {max(durations) * 1e3:8.2f} '
              f'{med / limit:6.3f} {failures:5d}/{len(durations) * len(IDS):<5d} {med_ok:8.2f}'
              f'{verdict}\n')


def main() -> None:
    OUT.write('full bus cycle: 18 goal writes + 18 position reads, emulators on ptys with '
              'wire timing\n')
    OUT.write(f'load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs\n')
    OUT.write(f'{"case":48s} {"limit ms":>8s} {"target":>6s} {"median":>8s} {"p95":>8s} '
              f'{"max":>8s} {"ratio":>6s} {"failed/reads":>11s} {"med ok":>8s}\n')
    OUT.write('(median ok: median of the cycles in which every servo answered in time)\n')
    with tempfile.TemporaryDirectory() as tmp:
        for case in CASES:
            run_case(*case, Path(tmp))


if __name__ == '__main__':
    main()

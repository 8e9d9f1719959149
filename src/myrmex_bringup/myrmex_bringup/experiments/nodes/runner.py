"""Run one experiment run: the graph as processes (the lead's Launcher), the driver in-process.

Sim time advances in lockstep with the controller, so results do not depend on the speed of
the machine; progress (sim time, wall time, real-time factor) is printed while it runs.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
import contextlib
from dataclasses import dataclass, replace
from pathlib import Path
import signal
import threading
import time
from typing import IO, Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import try_shutdown

from myrmex_bringup.experiments.nodes.driver import ExperimentDriver
from myrmex_bringup.experiments.record import Recording
from myrmex_bringup.experiments.spec import Setpoint
from myrmex_bringup.graph import NodeLaunch, build_graph
from myrmex_bringup.launcher import Launcher

__all__ = ['RunResult', 'run_graph']


@dataclass
class RunResult:
    """What a run produced: the recording, wall seconds, and the launcher's exit codes."""

    recording: Recording
    wall: float
    sim_time: float
    exit_codes: Mapping[str, int]


def graph_for(scenario: str, sim: Mapping[str, Any], overrides: Mapping[str, Mapping[str, Any]],
              gait: bool, namespace: str, bag_dir: Path | None,
              truth_attitude: bool = False) -> list[NodeLaunch]:
    """The processes of one run; ``truth_attitude``: posture_controller reads the true one."""
    merged: dict[str, dict[str, Any]] = {k: dict(v) for k, v in overrides.items()}
    merged.setdefault('sim', {}).update(sim)
    # In lockstep a tick may wait for its inputs (sim time stands still meanwhile).
    merged.setdefault('posture_controller', {}).setdefault('wait_for_inputs', 0.5)
    # and the planner ticks on the sim's samples, which come in bursts after each stop.
    merged.setdefault('gait_planner', {}).setdefault('tick_source', 'joint_states')
    nodes = build_graph('sim', namespace, scenario, overrides=merged)
    if not gait:
        nodes = [n for n in nodes if n.name != 'gait_planner']
    if truth_attitude:
        nodes = [replace(n, remappings={**n.remappings, 'imu/data': 'diagnostic/truth_imu'})
                 if n.name == 'posture_controller' else n for n in nodes]
    if bag_dir is not None:
        nodes.append(NodeLaunch('myrmex_bag', 'myrmex_bag', 'bag_recorder',
                                arguments=('record', '--all', '-o', str(bag_dir)), ros=False))
    return nodes


def run_graph(
    nodes: list[NodeLaunch],
    schedule: Callable[[float], Setpoint],
    duration: float,
    namespace: str = '',
    domain_id: int | None = None,
    log: IO[str] | None = None,
    progress: Callable[[str], None] | None = None,
    wall_timeout: float = 600.0,
    truth_imu: bool = False,
) -> RunResult:
    """Start ``nodes``, drive them with ``schedule`` for ``duration`` sim seconds, stop them.

    Raises:
        RuntimeError: a process died, or sim time stopped advancing for 30 wall seconds.
    """
    start = time.monotonic()
    launcher = Launcher(nodes, namespace, domain_id, output=log)
    context = Context()
    # rclpy's own SIGINT handler would shut the context down under the running executor;
    # Python's raises KeyboardInterrupt between two spins instead.
    rclpy.init(context=context, domain_id=launcher.domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    executor = SingleThreadedExecutor(context=context)
    driver = None
    sim_time: float | None = None
    codes: Mapping[str, int] = {}
    try:
        launcher.start()
        driver = ExperimentDriver(
            schedule, truth_imu=truth_imu, context=context, namespace=namespace,
            parameter_overrides=[Parameter('use_sim_time', value=True)])
        executor.add_node(driver)
        last_report = time.monotonic()
        last_progress = (time.monotonic(), 0.0)
        reporter = _Progress(progress, duration, start)
        while driver.t0 is None or driver.elapsed() < duration:
            executor.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            if now - last_report > 1.0:
                launcher.check()
                last_report = now
                sim_t = driver.elapsed()
                if sim_t > last_progress[1]:
                    last_progress = (now, sim_t)
                elif now - last_progress[0] > 30.0:
                    waiting = _waiting(driver, schedule) or 'running'
                    msg = f'sim time stuck at {sim_t:.2f} s for 30 s ({waiting})'
                    raise RuntimeError(msg)
                reporter.report(now, sim_t, _waiting(driver, schedule))
            if now - start > wall_timeout:
                msg = f'wall-clock limit of {wall_timeout:.0f} s reached'
                raise RuntimeError(msg)
        sim_time = driver.elapsed()
    finally:
        # A second Ctrl-C must not cut the stop short and leave the graph running.
        with _sigint_ignored():
            if progress is not None and sim_time is not None:
                progress('stopping the graph')  # after Ctrl-C the caller's line says it
            codes = launcher.stop()
        if driver is not None:
            executor.remove_node(driver)
            driver.destroy_node()
        executor.shutdown()
        try_shutdown(context=context)
    assert driver is not None
    return RunResult(driver.rec, time.monotonic() - start, sim_time, codes)


def _waiting(driver: ExperimentDriver, schedule: Callable[[float], Setpoint]) -> str:
    """What the run waits for before its schedule starts ('' once it runs)."""
    if driver.t0 is not None:
        return ''
    if driver.now_s <= 0.0:
        return "the simulator's /clock"
    names = {'gt': 'sim/ground_truth', 'cmd': 'joint_commands'}
    missing = [names.get(m, f'a subscriber on {m}') for m in driver.waiting_for(schedule(0.0))]
    return ', '.join(missing) if missing else 'the first tick'


class _Progress:
    """Progress lines, only when they say something new: what the run waits for (again every
    ``repeat`` s while it waits), then sim time every ``repeat`` s while it advances."""

    def __init__(self, sink: Callable[[str], None] | None, duration: float, start: float,
                 repeat: float = 5.0) -> None:
        self._sink = sink
        self._duration = duration
        self._start = start
        self._repeat = repeat
        self._last = ('', -1.0)

    def report(self, now: float, sim_t: float, waiting: str) -> None:
        if self._sink is None:
            return
        wall = now - self._start
        if waiting:
            text = f'waiting for {waiting}'
            if text != self._last[0] or now - self._last[1] >= self._repeat:
                self._sink(f'{text}  (wall {wall:.0f} s)')
                self._last = (text, now)
            return
        text = f'sim {sim_t:6.1f}/{self._duration:.1f} s'
        if text != self._last[0] and (not self._last[0].startswith('sim')
                                      or now - self._last[1] >= self._repeat):
            self._sink(f'{text}  wall {wall:6.1f} s')
            self._last = (text, now)


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)

"""One experiment: plan its runs, execute each on the graph, analyse, plot, write its folder.

The ``experiments`` command line (:mod:`myrmex_bringup.experiments.cli`), the issue-15 matrix
(:mod:`.matrix`), its report (:mod:`.report`) and the in-process study loop
(:mod:`.closed_loop`) all plan and run experiments through this module.
"""


import contextlib
from dataclasses import replace
import json
import math
import os
from pathlib import Path
import shutil
import sys
import time
from typing import Any

from myrmex_bringup.experiments.analysis import FRONT_FOOT_X, analyse, walk_extras
from myrmex_bringup.experiments.spec import WALK_SPEED, Experiment, Run, Setpoint
from myrmex_bringup.experiments.targets import judge, metrics_table

# Lockstep makes the sim wait for every controller tick; pacing it to the wall clock as well
# gives the nodes outside the lockstep (imu_fusion, gait_planner, the driver) time to keep up
# on a loaded machine, so that a tick never sees inputs gone stale for lack of CPU.
SIM_LOCKSTEP = {'lockstep': True, 'real_time': True, 'real_time_factor': 1.0}


LATEST = 'latest'
INCOMPLETE = 'INCOMPLETE.txt'


def say(text: str) -> None:
    """Write one line of progress or results on standard output, at once."""
    sys.stdout.write(text + '\n')
    sys.stdout.flush()


def new_run_folder(output: Path, name: str) -> Path:
    """A new, empty ``output/<name>/<YYYYmmdd-HHMMSS>[-k]/`` (never one another run uses)."""
    base = output / name
    base.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime('%Y%m%d-%H%M%S')
    for k in range(1000):
        folder = base / (stamp if k == 0 else f'{stamp}-{k}')
        try:
            folder.mkdir()
        except FileExistsError:
            continue
        return folder
    msg = f'no free run folder under {base}'
    raise OSError(msg)


def point_latest(folder: Path) -> None:
    """Make ``<folder's parent>/latest`` point at ``folder`` (replaced atomically)."""
    link = folder.parent / LATEST
    tmp = folder.parent / f'.{LATEST}-{os.getpid()}'
    with contextlib.suppress(FileNotFoundError):
        tmp.unlink()
    tmp.symlink_to(folder.name)
    os.replace(tmp, link)


def feet_function() -> Any:
    """Joint angles (6, 3) -> foot positions in the base frame (the robot's forward kinematics)."""
    import myrmex_kinematics as mk

    model = mk.load_model()
    return lambda q: mk.fk(model, q)


def sim_config(run: Run) -> Any:
    """The simulator configuration of ``run``: the ``sim`` node's defaults, the run's scenario
    and its ``sim`` parameters (those the node has; the lockstep ones are added later)."""
    from myrmex_sim.params import SIM_PARAMS, config_from_params

    names = {s.name for s in SIM_PARAMS}
    values = {k: v for k, v in run.sim.items() if k in names}
    return config_from_params(SIM_PARAMS.validated({**values, 'scenario': run.scenario}))


def _scenario(run: Run) -> Any:
    from myrmex_sim.scenarios import make_scenario

    cfg = sim_config(run)
    return make_scenario(run.scenario, cfg.seed, cfg.options)


def _settled(run: Run, hold: Setpoint) -> Any:
    """The run's schedule preceded by ``run.settle`` seconds of ``hold``."""
    def schedule(t: float) -> Setpoint:
        return hold if t < run.settle else run.schedule(t - run.settle)
    return schedule


def plan_experiment(exp: Experiment) -> tuple[list[tuple[Run, float, Any]], dict[str, Any]]:
    """Per run: (run, duration after settling, schedule); plus the analysis parameters."""
    from myrmex_bringup.experiments import spec

    params: dict[str, Any] = dict(exp.params)
    plan = []
    for spec_run in exp.runs:
        run = spec_run
        duration = run.duration
        schedule = run.schedule
        hold = Setpoint(cmd_vel=(0.0, 0.0, 0.0)) if run.gait else Setpoint(
            swing_targets={}, body_twist=(0.0,) * 6)
        if exp.kind in ('platform', 'blocks'):
            scen = _scenario(run)
            rig = scen.platform if scen.platform is not None else scen.blocks
            duration = rig.duration + 3.0
            if exp.kind == 'platform':
                knots = rig.knots
                # Times at which the platform comes to rest (end of each motion segment).
                stops = [t1 for (t0, *a0), (t1, *a1) in zip(knots, knots[1:], strict=False)
                         if tuple(a0) != tuple(a1)]
                params['stops'] = stops
                params['stop'] = stops[-1]
                params['knots'] = knots
            else:
                events = rig.event_times()
                params['events'] = [(t, f'{e.label} leg{e.leg}') for t, e in events]
                params['stops'] = [t + rig.ramp for t, _ in events]
                params['stop'] = events[-1][0] + rig.ramp
            # The rig's script runs on sim time from 0: no settle shift.
            run = replace(run, duration=duration, settle=0.0)
            if exp.params.get('legs') == 3:
                schedule = spec.held_swing((2, 4, 6), _lifted_angles())
                run = replace(run, schedule=schedule, gait=False)
                hold = schedule(0.0)
        elif exp.kind == 'walk' and run.scenario != 'flat':
            terrain = _scenario(run).terrain
            params['extent'] = terrain.extent
            if not duration:
                # Until the whole robot has left the patch (its rear feet are as far behind
                # the body centre as the front ones are ahead), plus 5 cm.
                x_end = terrain.extent[1] if terrain.extent else 1.0
                duration = (x_end + FRONT_FOOT_X + 0.05) / WALK_SPEED
        plan.append((run, duration, _settled(run, hold)))
    return plan, params


def _lifted_angles(lift: float = 0.06, tuck: float = 0.0) -> dict[str, float]:
    """Joint angles of every leg with its foot ``lift`` m above and ``tuck`` m inside its stance.

    The legs held in swing on the three-leg platform hang clear of the tilting plate (the
    pedestals give 60 mm; at 20 deg the plate rises about 80 mm under the front feet).
    """
    import numpy as np

    from myrmex_control.posture_types import JOINT_NAMES
    import myrmex_kinematics as mk

    model = mk.load_model()
    feet = np.array(model.p_base_foot_stand, dtype=float)
    feet[:, 2] += lift
    feet[:, :2] -= tuck * feet[:, :2] / np.linalg.norm(feet[:, :2], axis=1, keepdims=True)
    res = mk.ik(model, feet)
    q = np.where(np.asarray(res.success)[:, None], res.q, model.q_stand).reshape(18)
    return {name: float(v) for name, v in zip(JOINT_NAMES, q, strict=True)}


def walk_start(exp: Experiment, run: Run, rec: Any) -> float:
    """Sim time (s) the run's schedule starts after its settle time (0 for the rigs).

    The driver records when its schedule started (``start``); recordings from before it
    did start at their first ground-truth sample.
    """
    if exp.kind in ('platform', 'blocks'):
        return 0.0
    for name in ('start', 'gt'):
        t, _ = rec.series(name)
        if len(t):
            return float(t[0]) + run.settle
    return 0.0


def execute_run(exp: Experiment, run: Run, duration: float, schedule: Any, out: Path,
                domain_id: int | None, namespace: str = '', bag: bool = False,
                period: float | None = None, truth_attitude: bool = False,
                ) -> tuple[Any, dict[str, float]]:
    """Run one run of ``exp`` on the graph (log and bag into ``out``); the recording and its
    timing (wall s, sim s, real-time factor)."""
    from myrmex_bringup.experiments.nodes.runner import graph_for, run_graph

    overrides = {k: dict(v) for k, v in run.overrides.items()}
    if period is not None:
        overrides.setdefault('posture_controller', {})['period'] = period
    ctl_period = float(overrides.get('posture_controller', {}).get('period', 0.075))
    sim = {**SIM_LOCKSTEP, 'lockstep_period': ctl_period, **run.sim}
    bag_dir = out / f'bag_{run.label}' if bag else None
    if bag_dir is not None and bag_dir.exists():
        shutil.rmtree(bag_dir)
    nodes = graph_for(run.scenario, sim, overrides, run.gait, namespace, bag_dir,
                      truth_attitude)
    total = run.settle + duration
    tag = f'[{exp.name}/{run.label}]'
    say(f'{tag} scenario {run.scenario}, {total:.1f} s of sim time')

    def progress(text: str) -> None:
        say(f'{tag} {text}')

    with (out / f'{run.label}.log').open('w') as log:
        result = run_graph(nodes, schedule, total, namespace, domain_id, log,
                           progress=progress, truth_imu=truth_attitude)
    say(f'{tag} done: {result.sim_time:.1f} s sim in {result.wall:.1f} s wall')
    return result.recording, {'wall_s': round(result.wall, 1),
                              'sim_s': round(result.sim_time, 2),
                              'real_time_factor': round(result.sim_time / result.wall, 2)}


def run_experiment(exp: Experiment, out: Path, domain_id: int | None, namespace: str,
                   bag: bool, period: float | None, analyse_only: bool = False,
                   truth_attitude: bool = False,
                   max_duration: float | None = None) -> dict[str, Any]:
    """Run every run of ``exp`` into the folder ``out``; return its summary.

    The summary has the metrics, the runs' timing and ``files``: the names of the files and
    folders of ``out`` this call wrote. ``analyse_only`` reads the recordings already in
    ``out``; ``max_duration`` caps each run's sim time after its settle time (s).
    """
    from myrmex_bringup.experiments.plots import plot_experiment
    from myrmex_bringup.experiments.record import Recording

    plan, params = plan_experiment(exp)
    if max_duration is not None:
        plan = [(run, min(duration, max_duration), schedule)
                for run, duration, schedule in plan]
    recordings: dict[str, Recording] = {}
    t0: dict[str, float] = {}
    runs_info: dict[str, Any] = {}
    for run, duration, schedule in plan:
        if analyse_only:
            rec = Recording.load(out / f'{run.label}.npz')
            recordings[run.label] = rec
            t0[run.label] = walk_start(exp, run, rec)
            continue
        rec, runs_info[run.label] = execute_run(
            exp, run, duration, schedule, out, domain_id, namespace, bag, period,
            truth_attitude)
        rec.save(out / f'{run.label}.npz')
        recordings[run.label] = rec
        t0[run.label] = walk_start(exp, run, rec)
    metrics = analyse(exp.kind, recordings, t0, params, feet_function())
    if exp.kind == 'walk':
        for label, rec in recordings.items():
            t, gt = rec.series('gt')
            extras = walk_extras(t, gt, t0[label], params.get('extent'))
            metrics[label].update({k: extras[k] for k in ('crossed', 'fell') if k in extras})
            metrics[label]['walked_m'] = extras['distance_30s_m']
    extra: dict[str, Any] = {}
    if exp.kind == 'platform':
        import numpy as np

        from myrmex_sim.scenarios import PlatformRig

        rig = PlatformRig(knots=params['knots'])
        td = np.arange(0.0, params['stop'] + 3.0, 0.05)
        ang = np.array([rig.angles(float(t)) for t in td])
        extra['disturbance'] = (td, ang[:, 0], ang[:, 1])
    if exp.kind == 'blocks':
        extra['events'] = params.get('events', ())
    summary = {'experiment': exp.name, 'figure': exp.figure, 'metrics': metrics,
               'runs': runs_info, 'verdicts': judge(exp.kind, metrics)}
    if analyse_only and (out / 'metrics.json').is_file():
        summary['runs'] = json.loads((out / 'metrics.json').read_text()).get('runs', {})
    (out / 'metrics.json').write_text(json.dumps(summary, indent=2, default=_json) + '\n')
    say(f"{exp.name} ({exp.figure}): each metric, the paper's value, the verdict:")
    for line in metrics_table(exp.kind, metrics):
        say('  ' + line)
    plot_experiment(out / f'{exp.name}.png', exp.kind, f'{exp.figure}: {exp.description}',
                    recordings, t0, {**extra, 'params': params})
    # The folder is this run's alone: all it holds was written now (but for --analyse-only).
    summary['files'] = (['metrics.json', f'{exp.name}.png'] if analyse_only
                        else sorted(p.name for p in out.iterdir()))
    return summary


def _json(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return str(value)

"""The walking experiments in one process, without ROS: a fast, deterministic study loop.

``closed-loop terrain_a`` runs the cores the graph runs (:class:`myrmex_sim.sim.Simulator`,
:class:`myrmex_control.gait.GaitPlanner`, :class:`myrmex_control.posture.PostureCore`) in
one loop on the simulator's clock and scores the run with the experiments' own analysis.
It differs from ``experiments`` in what it leaves out: no DDS, no ``imu_fusion`` (the
controller is fed the simulator's true attitude, as with ``experiments --truth-attitude``),
the planner ticks in step with the physics (every 20 ms) instead of on its own process.
A run takes seconds instead of a minute and gives the same result every time, so it is the
place to compare settings; a finding must then be confirmed with ``experiments``.

``--truth-touchdown`` (diagnostic) aims every swing at the terrain's true height under its
touchdown point instead of the lift-off height: what perfect knowledge of the ground ahead
would give. ``--link-contacts`` (diagnostic) adds the mean normal contact force on every
link of the robot while walking: which links other than the feet lean on the terrain (a
femur resting on a step, a shank against a riser).

    scripts/rosenv python -m myrmex_bringup.experiments.closed_loop terrain_a \\
        [--no-control] [--truth-touchdown] [--fusion] [--link-contacts] [--runs N] \\
        [-p node:param:=value ...]
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
import json
import math
import sys
from typing import Any

import numpy as np
from numpy.typing import NDArray

from myrmex_bringup.experiments.analysis import analyse, rotation_from_quats
from myrmex_bringup.experiments.record import Recording
from myrmex_bringup.experiments.spec import EXPERIMENTS, NO_CONTROL, Run, Setpoint
from myrmex_bringup.graph import parse_override
from myrmex_bringup.overrides import check_node_values
from myrmex_control import fusion_params, gait_params, posture_params
from myrmex_control.errors import FusionInputError
from myrmex_control.fusion import MahonyFilter
from myrmex_control.gait import GaitConfig, GaitPlanner, ServoCommand, VelocityCommand
from myrmex_control.posture import PostureCore
from myrmex_control.posture_attitude import quat_to_roll_pitch
from myrmex_control.posture_types import (
    BodyTwist,
    ImuAttitude,
    JointSample,
    PostureInputs,
    PostureState,
    SwingTargets,
)

__all__ = [
    'PLANNER_PERIOD',
    'START_SPACING',
    'TruthTouchdownPlanner',
    'link_contact_means',
    'main',
    'run_closed_loop',
]

#: Tick of the planner in the loop, s (the node's default 50 Hz).
PLANNER_PERIOD = 0.02
#: Extra start delay of each further run of ``--runs``, s.
START_SPACING = 0.013
#: The nodes whose cores run in the loop, and so take ``--param`` overrides.
CLOSED_LOOP_NODES = ('gait_planner', 'posture_controller', 'imu_fusion')


def _terrain_height(terrain: Any) -> Callable[[float, float], float]:
    """Top of the highest axis-aligned box of ``terrain`` at world (x, y), m (0 off them)."""
    if terrain.heightfield is not None or any(any(b.rpy) for b in terrain.boxes):
        msg = 'truth touchdown needs a terrain of axis-aligned boxes (Table 2 A-C, flat)'
        raise ValueError(msg)
    centre = np.array([b.center for b in terrain.boxes]).reshape(-1, 3)
    half = np.array([b.half_extents for b in terrain.boxes]).reshape(-1, 3)

    def height(x: float, y: float) -> float:
        on = (np.abs(centre[:, 0] - x) <= half[:, 0]) & (np.abs(centre[:, 1] - y) <= half[:, 1])
        return float((centre[on, 2] + half[on, 2]).max()) if on.any() else 0.0
    return height


class TruthTouchdownPlanner(GaitPlanner):
    """A planner whose swings aim at the true ground under their touchdown points (diagnostic).

    Args:
        model: the robot.
        config: planner settings.
        sim: the simulator, for the body's true pose at lift-off.
        height: world (x, y) -> terrain height, m.
    """

    def __init__(self, model: Any, config: GaitConfig, sim: Any,
                 height: Callable[[float, float], float]) -> None:
        super().__init__(model, config)
        self._sim = sim
        self._height = height

    def _plan(self, leg: int, pep: NDArray[np.float64], expected: NDArray[np.float64],
              plane: tuple[float, float, float] | None = None) -> Any:
        cfg = self.active_config
        gt = self._sim.ground_truth()
        R = rotation_from_quats(np.asarray(gt.orientation))[0]
        t_sw = (1.0 - cfg.duty_factor) * cfg.cycle_time
        # Where the body will be at touchdown, and the AEP in the world from there.
        p_body = np.asarray(gt.position) + R @ np.array([expected[0], expected[1], 0.0]) * t_sw
        p_world = p_body + R @ self.aep(leg, expected, float(pep[2]))
        # The foot tip frame is the centre of the foot sphere.
        ground = np.array([p_world[0], p_world[1],
                           self._height(p_world[0], p_world[1]) + self.model.foot_radius])
        z_base = float((R.T @ (ground - p_body))[2])
        return super()._plan(leg, pep, expected, (z_base, 0.0, 0.0))


def run_closed_loop(run: Run, duration: float, schedule: Callable[[float], Setpoint],
                    overrides: Mapping[str, Mapping[str, Any]] | None = None,
                    truth_touchdown: bool = False, fusion: bool = False,
                    link_contacts: bool = False) -> Recording:
    """Run a walking experiment's ``run`` in-process for ``run.settle + duration`` s of sim time.

    Args:
        run: the run (scenario, simulator options, parameter overrides).
        duration: sim seconds after the settle time.
        schedule: sim time since the start, settle time included (s) -> setpoint; only
            ``cmd_vel`` is used.
        overrides: extra ``gait_planner``, ``posture_controller`` and ``imu_fusion``
            parameters, on top of ``run.overrides``.
        truth_touchdown: aim each swing at the true terrain height under its touchdown point.
        fusion: feed the controller the attitude of ``imu_fusion``'s filter (default
            parameters) run on the simulated IMU, instead of the true attitude.
        link_contacts: also record, per link of the robot, the normal contact force (N) of
            the last physics step at every joint-state sample, as series ``link/<name>``.

    Returns:
        A recording with the series the experiment driver records (``gt``, ``js``, ``cmd``,
        ``contacts``) and the controller's ``attitude_error`` (roll, pitch, rad), for
        :func:`myrmex_bringup.experiments.analysis.analyse`.
    """
    from myrmex_bringup.experiments.execute import sim_config
    import myrmex_kinematics as mk
    from myrmex_sim.robot import JOINT_NAMES, load_robot_info
    from myrmex_sim.sim import Simulator

    params: dict[str, dict[str, Any]] = {k: dict(v) for k, v in run.overrides.items()}
    for node, values in (overrides or {}).items():
        params.setdefault(node, {}).update(values)
    unknown = set(params) - set(CLOSED_LOOP_NODES)
    if unknown:
        msg = f'closed loop: no parameters for {", ".join(sorted(unknown))}'
        raise ValueError(msg)
    gait_cfg = gait_params.config_from_params(
        gait_params.TABLE.validated(params.get('gait_planner')))
    posture_cfg = posture_params.config_from_params(
        posture_params.TABLE.validated(params.get('posture_controller')))
    fusion_values = fusion_params.TABLE.validated(params.get('imu_fusion'))
    mahony = MahonyFilter(fusion_params.config_from_params(fusion_values)) if fusion else None
    mag_timeout = float(fusion_values['mag_timeout'])
    model = mk.load_model()
    sim_cfg = sim_config(run)
    rec = Recording()
    core = PostureCore(model, posture_cfg)
    state = PostureState()
    with Simulator(sim_cfg, load_robot_info()) as sim:
        planner = (TruthTouchdownPlanner(model, gait_cfg, sim,
                                         _terrain_height(sim.scenario.terrain))
                   if truth_touchdown else GaitPlanner(model, gait_cfg))
        rate = sim_cfg.physics_rate
        tick_every = round(posture_cfg.period * rate)
        plan_every = round(PLANNER_PERIOD * rate)
        if abs(tick_every / rate - posture_cfg.period) > 1e-9:
            msg = f'closed loop: period {posture_cfg.period} s is not a whole number of steps'
            raise ValueError(msg)
        js: JointSample | None = None
        effort = np.full((6, 3), math.nan)
        attitude: ImuAttitude | None = None
        swing: SwingTargets | None = None
        twist: BodyTwist | None = None
        mag: NDArray[np.float64] | None = None
        mag_t = -math.inf
        servo: ServoCommand | None = None  # the last joint command, for contact tracking
        for k in range(round((run.settle + duration) * rate)):
            t = sim.t
            if sim.due('joint_state_rate'):
                sample = sim.joint_state()
                effort = sample.effort.reshape(6, 3).copy()
                js = JointSample(t, sample.position.reshape(6, 3).copy(), effort)
                gt = sim.ground_truth()
                if mahony is None:
                    attitude = _attitude(t, gt.orientation, gt.angular)
                rec.add('gt', t, [*gt.position, *gt.orientation])
                rec.add('js', t, sample.position)
                rec.add('contacts', t, sim.contacts().force)
                if link_contacts:
                    forces = sim.robot.link_normal_forces()
                    for name in sim.robot.link_names:
                        rec.add(f'link/{name}', t, [forces.get(name, 0.0)])
            if mahony is not None and sim.due('imu_rate'):
                imu = sim.imu()
                if imu.mag_fresh:
                    mag, mag_t = imu.mag, t
                try:
                    q_imu = mahony.update(imu.gyro, imu.accel,
                                          mag if t - mag_t <= mag_timeout else None,
                                          1.0 / sim_cfg.imu_rate)
                except FusionInputError:
                    pass  # no attitude yet (the node skips the sample the same way)
                else:
                    attitude = _attitude(t, q_imu, mahony.corrected_rate(imu.gyro))
            if k % plan_every == 0:
                sp = schedule(t)
                vx, vy, wz = sp.cmd_vel if sp.cmd_vel is not None else (0.0, 0.0, 0.0)
                targets, tw = planner.step(t, VelocityCommand(t, vx, vy, wz),
                                           None if js is None else js.q,
                                           effort, servo)
                swing = SwingTargets(t, dict(zip(targets.joint_names(), targets.positions(),
                                                 strict=True)))
                twist = BodyTwist(t, tw.linear.copy(), tw.angular.copy())
            if k % tick_every == 0 and js is not None:
                cmd, state = core.tick(t, state, PostureInputs(
                    imu=attitude, joint_states=js, swing_targets=swing, body_twist=twist))
                if cmd.q is not None:
                    sim.command(JOINT_NAMES, cmd.q.reshape(-1).tolist(),
                                np.abs(cmd.qdot).reshape(-1).tolist())
                    servo = ServoCommand(t, cmd.q.copy(), np.abs(cmd.qdot))
                    rec.add('cmd', t, cmd.q.reshape(-1))
                    rec.add('attitude_error', t, [cmd.roll_error, cmd.pitch_error])
            sim.step()
    return rec


def _attitude(t: float, q: Any, rate: Any) -> ImuAttitude:
    """The controller's attitude input at ``t`` (s) from a quaternion (x, y, z, w) and the
    body's angular velocity (3,) rad/s in base_link."""
    return ImuAttitude(t, *quat_to_roll_pitch(*(float(v) for v in q)),
                       np.asarray(rate, dtype=float).copy())


def link_contact_means(rec: Recording, t0: float, floor: float = 0.05) -> dict[str, float]:
    """Mean normal contact force (N) per link over the samples from ``t0`` (s) on.

    Only links whose mean exceeds ``floor`` (N), largest first; from the ``link/<name>``
    series of :func:`run_closed_loop` with ``link_contacts``.
    """
    means: dict[str, float] = {}
    for key in rec.names():
        if not key.startswith('link/'):
            continue
        t, force = rec.series(key)
        sel = t >= t0
        if np.any(sel):
            mean = float(np.mean(force[sel, 0]))
            if mean > floor:
                means[key.removeprefix('link/')] = round(mean, 2)
    return dict(sorted(means.items(), key=lambda kv: -kv[1]))


def _delayed(schedule: Callable[[float], Setpoint],
             delay: float) -> Callable[[float], Setpoint]:
    return lambda t: schedule(max(0.0, t - delay))


def main(argv: Sequence[str] | None = None) -> int:
    """Run one walking experiment in-process and print its metrics as one JSON line."""
    from myrmex_bringup.experiments.execute import feet_function, plan_experiment

    walking = sorted(n for n, e in EXPERIMENTS.items() if e.kind == 'walk')
    parser = argparse.ArgumentParser(prog='closed_loop', description=__doc__.split('\n')[0])
    parser.add_argument('name', choices=walking, help='walking experiment')
    parser.add_argument('--no-control', action='store_true',
                        help='run without attitude control (the "without control" run)')
    parser.add_argument('--truth-touchdown', action='store_true',
                        help='aim swings at the true terrain height (diagnostic)')
    parser.add_argument('--fusion', action='store_true',
                        help="the controller gets imu_fusion's estimate, not the true attitude")
    parser.add_argument('--link-contacts', action='store_true',
                        help='also print the mean normal contact force on every link that '
                        'touches the terrain while walking (diagnostic)')
    parser.add_argument('--runs', type=int, default=1, metavar='N',
                        help='N runs, the k-th starting to walk k * 13 ms later (the gait meets '
                        'the terrain at another phase), and a summary line: single runs over '
                        'rough terrain are chaotic, compare medians')
    parser.add_argument('-p', '--param', action='append', default=[],
                        metavar='NODE:PARAM:=VALUE', help='gait_planner, posture_controller or '
                        'imu_fusion parameter (repeatable)')
    args = parser.parse_args(argv)
    exp = EXPERIMENTS[args.name]
    plan, params = plan_experiment(exp)
    run, duration, schedule = plan[0]
    overrides: dict[str, dict[str, Any]] = {}
    if args.no_control:
        overrides = {k: dict(v) for k, v in NO_CONTROL.items()}
    head = {'experiment': args.name, 'control': not args.no_control, 'fusion': args.fusion,
            'truth_touchdown': args.truth_touchdown, 'params': args.param}
    feet = feet_function()
    runs: list[dict[str, float]] = []
    try:
        for text in args.param:
            node, name, value = parse_override(text)
            if node in CLOSED_LOOP_NODES:
                check_node_values(node, {name: value})
            overrides.setdefault(node, {})[name] = value
        for k in range(max(1, args.runs)):
            delay = START_SPACING * k
            rec = run_closed_loop(replace(run, settle=run.settle + delay), duration,
                                  _delayed(schedule, delay), overrides, args.truth_touchdown,
                                  args.fusion, args.link_contacts)
            metrics = analyse('walk', {'run': rec}, {'run': run.settle + delay}, params,
                              feet)['run']
            runs.append({k: round(float(v), 4) for k, v in metrics.items()})
            extra = ({'link_contact_mean_n': link_contact_means(rec, run.settle + delay)}
                     if args.link_contacts else {})
            sys.stdout.write(json.dumps({**head, 'start_delay_s': delay, **runs[-1],
                                         **extra}) + '\n')
    except ValueError as exc:
        sys.stderr.write(f'closed_loop: {exc}\n')
        return 2
    if len(runs) > 1:
        summary = {k: [round(float(f(np.array([r[k] for r in runs]))), 4)
                       for f in (np.median, np.min, np.max)] for k in runs[0]}
        sys.stdout.write(json.dumps({**head, 'runs': len(runs),
                                     'median_min_max': summary}) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())

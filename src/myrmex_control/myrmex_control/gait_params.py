"""Parameter table of the ``gait_planner`` node and its mapping to :class:`GaitConfig`."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from myrmex_control.contact import CONTACT_SOURCES, ContactConfig
from myrmex_control.gait import (
    GAITS,
    MIN_DUTY_FACTOR,
    SWING_MODES,
    TOUCHDOWN_REFERENCES,
    GaitConfig,
)
from myrmex_control.swing import SwingSettings
from myrmex_ros_util.params import ParamSpec, ParamTable

#: What starts a tick of the gait_planner node.
TICK_SOURCES = ('timer', 'joint_states')

__all__ = ['TABLE', 'config_from_params']


def _duty(gait: str, default: float) -> ParamSpec:
    low = MIN_DUTY_FACTOR[gait]
    return ParamSpec(f'{gait}_duty_factor', default,
                     f'duty factor of the {gait} gait: support time / cycle time; at least '
                     f'{low:.4g} so that no two adjacent legs swing together', (low, 0.95))


TABLE = ParamTable([
    ParamSpec('gait', 'tripod', 'gait pattern; a change takes effect once every leg has '
              'landed', choices=GAITS),
    _duty('tripod', 0.5),
    _duty('ripple', MIN_DUTY_FACTOR['ripple']),
    _duty('wave', MIN_DUTY_FACTOR['wave']),
    ParamSpec('cycle_time', 1.5, 'gait cycle time T_c = T_sp + T_ip (s); a change takes '
              'effect once every leg has landed', (0.5, 10.0)),
    ParamSpec('stride_length', 0.1, 'longest foot travel during one stance (m); commands are '
              'scaled down to keep within it', (0.005, 0.1)),
    ParamSpec('step_height', 0.03, 'foot lift above the PEP-AEP chord at mid-swing (m)',
              (0.0, 0.08)),
    ParamSpec('max_speed', 0.06, 'top walking speed |(vx, vy)| (m/s); faster commands are '
              'scaled down', (0.0, 0.15)),
    ParamSpec('max_yaw_rate', 0.3, 'top turning rate |wz| (rad/s)', (0.0, 1.0)),
    ParamSpec('max_accel', 0.3, 'acceleration limit of the body twist (m/s^2)', (0.01, 5.0)),
    ParamSpec('max_yaw_accel', 1.5, 'yaw acceleration limit of the body twist (rad/s^2)',
              (0.01, 20.0)),
    ParamSpec('cmd_timeout', 0.5, 'cmd_vel older than this is dropped and the robot stops on '
              'six legs (s)', (0.05, 10.0)),
    ParamSpec('joint_states_timeout', 0.2, 'joint_states older than this are not used for '
              "lift-off points (the planner's own estimate is used) (s)", (0.01, 10.0)),
    ParamSpec('settle_tolerance', 0.006, 'when stopping, a foot this close to its neutral '
              'point (horizontally) is not re-placed (m)', (0.001, 0.05)),
    ParamSpec('touchdown_depth', 0.0, 'the swing ends this far below its reference height '
              '(touchdown_reference); a foot aimed below the ground lifts the body as it '
              'lands (m)',
              (0.0, 0.02)),
    ParamSpec('touchdown_reference', 'lift_off', "height the swing aims at: lift_off (the "
              "foot's own lift-off height) or stance_plane (the plane of the measured feet on "
              'the ground at lift-off)', choices=TOUCHDOWN_REFERENCES),
    ParamSpec('liftoff_wait', 0.1, 'longest time a lift-off in the tick of a touchdown '
              '(tripod at duty factor 0.5) waits for the landing feet to be down (s); then the '
              'legs lift anyway and a warning is logged; 0: no waiting', (0.0, 1.0)),
    ParamSpec('touchdown_window', 0.005, 'a landing foot measured further than this from its '
              'touchdown point, above or below (a hole under it, or moved by the posture '
              'corrections), is not waited for (m)', (0.0, 0.1)),
    ParamSpec('touchdown_tolerance', 0.0005, 'where the contact estimator knows nothing (no '
              'efforts, no joint_commands heard), a landing foot measured this close above its '
              'touchdown point, or lower, is down (m)', (0.0, 0.01)),
    ParamSpec('swing_mode', 'paper', "how a swing ends: paper (the paper's predefined "
              'curve, landing when the swing time is over) or reactive (where the foot meets '
              'the ground: stops early, searches down late, lifts higher when blocked)',
              choices=SWING_MODES),
    ParamSpec('search_depth', 0.06, 'reactive: a swing foot that has not touched at its '
              'touchdown point searches down this far, then reports no ground (m)',
              (0.0, 0.1)),
    ParamSpec('search_speed', 0.1, 'reactive: descent speed of the search (m/s)', (0.005, 1.0)),
    ParamSpec('search_lead', 0.008, 'reactive: the search target is at most this below the '
              'measured foot (m); at the touchdown point 2 mm, growing with the depth searched',
              (0.002, 0.03)),
    ParamSpec('retry_lift', 0.025, 'reactive: a foot blocked on its way forward lifts this far '
              'above where it was blocked and retries (m)', (0.0, 0.08)),
    ParamSpec('swing_lift', 0.25, 'reactive: fraction of the swing in which the foot lifts '
              'vertically before it moves forward, and comes down vertically onto its '
              "touchdown point; 0: the paper's curve", (0.0, 0.5)),
    ParamSpec('max_retries', 2, 'reactive: retries of a blocked swing before the foot stays '
              'where it was blocked', (0, 10)),
    ParamSpec('max_step_height', 0.06, 'reactive: the step height grows by the largest height '
              'difference of the recent footholds up to this (m)', (0.0, 0.1)),
    ParamSpec('foothold_memory', 6, 'reactive: footholds remembered for the step height',
              (1, 60)),
    ParamSpec('reactive_wait', 0.8, 'reactive: longest a lift-off waits for a leg still '
              'searching for the ground (s); then the legs whose neighbours stand lift',
              (0.0, 5.0)),
    ParamSpec('liftoff_margin', 0.01, 'reactive: legs lift only while the loaded feet that '
              'stay down hold the centre of mass this far inside their polygon, or after '
              'reactive_wait (m)', (0.0, 0.1)),
    ParamSpec('swing_on_tracking', False, 'reactive: let a contact estimate from the tracking '
              'error end swings; off: swings are reactive only while every foot has efforts, '
              "and the paper's swing otherwise"),
    ParamSpec('contact_source', 'auto', 'contact estimate from: effort (joint_states '
              'efforts), tracking (the servos lagging their joint_commands) or auto (efforts '
              'where a leg has them)', choices=CONTACT_SOURCES),
    ParamSpec('contact_touchdown_force', 1.0, 'a foot in the air carrying this vertical load '
              '(estimated) is touching down (N)', (0.0, 50.0)),
    ParamSpec('contact_liftoff_force', 0.5, 'a foot on the ground carrying less than this is '
              'lifting off (N); at most contact_touchdown_force', (0.0, 50.0)),
    ParamSpec('contact_ticks', 2, 'estimates in a row past a threshold for a touchdown or a '
              'lift-off', (1, 20)),
    ParamSpec('servo_stiffness', 100.0, 'tracking source: joint stiffness of the position '
              'servos, the torque per radian of lag (N m/rad)', (1.0, 10000.0)),
    ParamSpec('servo_no_load_speed', 7.48, 'tracking source: the speed a servo moves at for a '
              'command with speed 0 (rad/s; HSR-5990TG at 7.4 V)', (0.1, 50.0)),
    ParamSpec('slip_distance', 0.002, 'a foot on the ground whose distance to the other feet '
              'on the ground changes by more than this in one tick slips (m)',
              (0.0001, 0.05)),
    ParamSpec('joint_commands_timeout', 0.5, 'joint_commands older than this are no reference '
              'for the tracking source (s)', (0.01, 10.0)),
    ParamSpec('lead_time', 0.0, 'swing targets are the plan this far ahead of their stamp '
              "(s); the posture controller's period makes the feet follow the plan without the "
              "servos' one-period lag; 0: the plan at the stamp", (0.0, 0.5), read_only=True),
    ParamSpec('knots', 9, "points of each swing curve solved by the IK (the paper's n_s)",
              (3, 50)),
    ParamSpec('rate', 50.0, 'planner tick rate on the node clock (Hz); each target carries its '
              'velocity, so a faster controller can interpolate', (5.0, 1000.0),
              read_only=True),
    ParamSpec('tick_source', 'timer', 'what starts a tick: timer (rate Hz on the node clock) '
              'or joint_states (the first sample at least 1 / rate after the last tick, at its '
              'stamp: for the simulator in lockstep, whose sim time can advance in bursts)',
              choices=TICK_SOURCES, read_only=True),
    ParamSpec('diagnostics_period', 1.0, 'period of the /diagnostics status (s)', (0.05, 60.0),
              read_only=True),
])


def config_from_params(values: Mapping[str, Any]) -> GaitConfig:
    """The planner settings for a validated set of parameter values."""
    return GaitConfig(
        gait=str(values['gait']),
        duty_factors={g: float(values[f'{g}_duty_factor']) for g in GAITS},
        cycle_time=float(values['cycle_time']),
        stride_length=float(values['stride_length']),
        step_height=float(values['step_height']),
        max_speed=float(values['max_speed']),
        max_yaw_rate=float(values['max_yaw_rate']),
        max_accel=float(values['max_accel']),
        max_yaw_accel=float(values['max_yaw_accel']),
        cmd_timeout=float(values['cmd_timeout']),
        settle_tolerance=float(values['settle_tolerance']),
        knots=int(values['knots']),
        touchdown_depth=float(values['touchdown_depth']),
        touchdown_reference=str(values['touchdown_reference']),
        touchdown_tolerance=float(values['touchdown_tolerance']),
        touchdown_window=float(values['touchdown_window']),
        liftoff_wait=float(values['liftoff_wait']),
        lead_time=float(values['lead_time']),
        swing_mode=str(values['swing_mode']),
        swing=SwingSettings(
            search_depth=float(values['search_depth']),
            search_speed=float(values['search_speed']),
            search_lead=float(values['search_lead']),
            retry_lift=float(values['retry_lift']),
            max_retries=int(values['max_retries']),
            lift=float(values['swing_lift'])),
        contact=ContactConfig(
            source=str(values['contact_source']),
            touchdown_force=float(values['contact_touchdown_force']),
            liftoff_force=float(values['contact_liftoff_force']),
            touchdown_ticks=int(values['contact_ticks']),
            liftoff_ticks=int(values['contact_ticks']),
            servo_stiffness=float(values['servo_stiffness']),
            tracking_deadband=0.0,
            no_load_speed=float(values['servo_no_load_speed']),
            slip_distance=float(values['slip_distance'])),
        max_step_height=float(values['max_step_height']),
        foothold_memory=int(values['foothold_memory']),
        reactive_wait=float(values['reactive_wait']),
        liftoff_margin=float(values['liftoff_margin']),
        swing_on_tracking=bool(values['swing_on_tracking']),
    )

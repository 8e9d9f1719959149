"""The graph description: which processes, in which order, with which parameters."""

from __future__ import annotations

import pytest

from myrmex_bringup.env import node_env
from myrmex_bringup.graph import HARDWARE_CHOICES, build_graph, parse_override, scenario_names
from myrmex_sim.scenarios import SCENARIOS


def test_simulated_graph_is_the_sim_then_the_control_nodes() -> None:
    names = [n.name for n in build_graph('sim')]
    assert names == ['sim', 'imu_fusion', 'gait_planner', 'posture_controller',
                     'description_publisher', 'state_publisher', 'leg_odometry']


def test_foxglove_and_robot_state_publisher_by_argument() -> None:
    names = [n.name for n in build_graph('sim', foxglove=True)]
    assert names[-1] == 'foxglove_server'
    nodes = {n.name: n for n in build_graph('sim', state_publisher='robot_state_publisher')}
    assert 'description_publisher' not in nodes and 'state_publisher' not in nodes
    rsp = nodes['robot_state_publisher']
    assert rsp.package == 'robot_state_publisher'
    assert rsp.parameters['robot_description'].lstrip().startswith('<?xml')
    with pytest.raises(ValueError, match='state_publisher must be one of'):
        build_graph('sim', state_publisher='tf_from_nowhere')


def test_sim_time_follows_the_hardware_choice() -> None:
    assert all(n.parameters['use_sim_time'] for n in build_graph('sim'))
    assert not any(n.parameters['use_sim_time'] for n in build_graph('real'))
    assert all(n.parameters['use_sim_time'] for n in build_graph('none', use_sim_time=True))


def test_emulated_graph_starts_the_emulators_before_the_drivers_on_their_ports() -> None:
    nodes = {n.name: n for n in build_graph('emulated', namespace='r2')}
    order = list(nodes)
    assert order.index('servo_emulator') < order.index('servo_bridge')
    assert order.index('imu_emulator') < order.index('imu_driver')
    assert not nodes['servo_emulator'].ros
    assert nodes['servo_bridge'].parameters['port'] == nodes['servo_emulator'].ready_path
    assert nodes['imu_driver'].parameters['port'] == nodes['imu_emulator'].ready_path
    assert 'r2' in str(nodes['servo_emulator'].ready_path)


def test_overrides_win_and_unknown_nodes_are_refused() -> None:
    nodes = {n.name: n for n in build_graph('sim', scenario='table2_A',
                                            overrides={'sim': {'seed': 3}})}
    assert nodes['sim'].parameters == {'scenario': 'table2_A', 'seed': 3, 'use_sim_time': True,
                                       'lockstep': True, 'lockstep_period': 0.075}
    with pytest.raises(ValueError, match=r"overrides for nodes not in the 'real' graph: sim"):
        build_graph('real', overrides={'sim': {'seed': 3}})


@pytest.mark.parametrize(('overrides', 'message'), [
    ({'sim': {'step_height': 5.0}},
     'sim:step_height:=5.0 refused: step_height takes a float in [0.001, 0.2], not 5.0'),
    ({'sim': {'step_height': 'high'}},
     "sim:step_height:=high refused: step_height takes a float in [0.001, 0.2], not 'high'"),
    ({'sim': {'seed': 1.5}},
     'sim:seed:=1.5 refused: seed takes an int in [0, 2147483647], not 1.5'),
    ({'sim': {'step_heigth': 0.05}},
     "sim:step_heigth:=0.05 refused: sim has no parameter 'step_heigth' (did you mean "
     'step_height?)'),
    ({'gait_planner': {'swing_mode': 'fast'}},
     "gait_planner:swing_mode:=fast refused: swing_mode takes a str, one of paper, reactive, "
     "not 'fast'"),
    ({'posture_controller': {'use_sim_time': 1}},
     'posture_controller:use_sim_time:=1 refused: use_sim_time takes a bool, not 1'),
    ({'imu_fusion': {'accel_gate_high': 0.05}},
     'imu_fusion:accel_gate_high:=0.05 refused: accel_gate_high: 0.05 must be greater than '
     'accel_gate_low (0.1)'),
    ({'sim': {'lockstep_period': 0.0013}},
     'sim:lockstep_period:=0.0013 refused: lockstep_period: 0.0013 s must be a whole number of '
     'physics steps (1/400 s)'),
])
def test_override_values_are_checked_against_the_node_table_before_anything_starts(
        overrides: dict[str, dict[str, object]], message: str) -> None:
    with pytest.raises(ValueError) as refused:
        build_graph('sim', scenario='step', overrides=overrides)
    assert str(refused.value) == message


def test_read_only_parameters_take_a_start_up_override_and_emulators_take_none() -> None:
    nodes = {n.name: n for n in build_graph('sim', overrides={
        'sim': {'scenario': 'step', 'step_height': 0.1},
        'posture_controller': {'period': 0.05}})}
    assert nodes['sim'].parameters['step_height'] == 0.1
    assert nodes['posture_controller'].parameters['period'] == 0.05
    with pytest.raises(ValueError, match=r'^servo_emulator:rate:=3 refused: servo_emulator is '
                                         r'not a ROS node and takes no parameters$'):
        build_graph('emulated', overrides={'servo_emulator': {'rate': 3}})


def test_the_scenario_is_checked_before_anything_starts_and_an_experiment_named() -> None:
    assert scenario_names() == SCENARIOS
    with pytest.raises(ValueError, match=r"'terrain_a' is an experiment \(run it with "
                                         r"'experiments terrain_a'\), on scenario table2_A"):
        build_graph('sim', scenario='terrain_a')
    with pytest.raises(ValueError, match=r"unknown scenario 'platform': the scenarios are flat, "):
        build_graph('sim', overrides={'sim': {'scenario': 'platform'}})


def test_two_emulated_graphs_on_two_domains_never_share_a_link() -> None:
    ports = [{n.name: n.ready_path for n in build_graph('emulated', 'r2', domain_id=d)}
             for d in (7, 8)]
    assert ports[0]['servo_emulator'] != ports[1]['servo_emulator']
    assert ports[0]['imu_emulator'] != ports[1]['imu_emulator']
    assert '-d7-r2' in str(ports[0]['servo_emulator'])
    env_default = build_graph('emulated', 'r2')
    assert f"-d{node_env()['ROS_DOMAIN_ID']}-" in str(env_default[0].ready_path)


def test_the_simulated_robot_runs_in_lockstep_with_its_controller() -> None:
    nodes = {n.name: n for n in build_graph('sim')}
    assert nodes['sim'].parameters['lockstep'] is True
    assert nodes['sim'].parameters['lockstep_period'] == 0.075
    assert nodes['posture_controller'].parameters['wait_for_inputs'] == 0.5
    assert nodes['gait_planner'].parameters['tick_source'] == 'joint_states'
    fast = {n.name: n for n in build_graph('sim', overrides={
        'posture_controller': {'period': 0.005}})}
    assert fast['sim'].parameters['lockstep_period'] == 0.005
    assert 'lockstep' not in build_graph('sim', control=False)[0].parameters
    paced = {n.name: n for n in build_graph('sim', overrides={'sim': {'lockstep': False}})}
    assert paced['sim'].parameters['lockstep'] is False
    assert 'wait_for_inputs' not in paced['posture_controller'].parameters


def test_unknown_hardware_is_refused() -> None:
    with pytest.raises(ValueError, match=r'hardware must be one of sim, emulated, real, none'):
        build_graph('gazebo')
    assert HARDWARE_CHOICES == ('sim', 'emulated', 'real', 'none')


@pytest.mark.parametrize(('text', 'expected'), [
    ('sim:seed:=7', ('sim', 'seed', 7)),
    ('posture_controller:k_pitch:=0.25', ('posture_controller', 'k_pitch', 0.25)),
    ('gait_planner:gait:=ripple', ('gait_planner', 'gait', 'ripple')),
    ('sim:gui:=true', ('sim', 'gui', True)),
])
def test_overrides_parse_values_as_yaml(text: str, expected: tuple[str, str, object]) -> None:
    assert parse_override(text) == expected


@pytest.mark.parametrize('text', ['seed:=7', 'sim:seed=7', ':seed:=1', 'sim::=1'])
def test_malformed_overrides_are_refused(text: str) -> None:
    with pytest.raises(ValueError, match='is not of the form node:parameter:=value'):
        parse_override(text)


def test_child_environment_keeps_discovery_local_unless_the_user_chose() -> None:
    env = node_env(17, base={'PATH': '/bin'})
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert env['ROS_DOMAIN_ID'] == '17'
    assert env['_ROS_WHEELS_BOOTSTRAP_COMPLETE'] == '1'
    chosen = node_env(None, base={'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET',
                                  'ROS_DOMAIN_ID': '5'})
    assert chosen['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'
    assert chosen['ROS_DOMAIN_ID'] == '5'
    assert node_env(None, base={})['ROS_DOMAIN_ID'] == '42'


def test_controller_tolerates_the_servo_bus_rate_on_hardware() -> None:
    for hardware in ('emulated', 'real'):
        nodes = {n.name: n for n in build_graph(hardware)}
        assert nodes['posture_controller'].parameters['joint_states_timeout'] == 0.25
    assert 'joint_states_timeout' not in {n.name: n for n in build_graph('sim')}[
        'posture_controller'].parameters

"""Start the Myrmex simulator alone: ``ros2 launch myrmex_sim sim.launch.py scenario:=blocks``."""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription

ARGS = {
    'scenario': 'flat',
    'seed': '0',
    'gui': 'false',
    'real_time': 'false',
    'lockstep': 'false',
    'lockstep_period': '0.075',
    'bus_emulation': 'false',
    'noise': 'true',
    'namespace': '',
}


def generate_launch_description() -> LaunchDescription:
    """The ``sim`` node with ``config/sim.yaml`` and the launch arguments on top."""
    config = Path(get_package_share_directory('myrmex_sim')) / 'config' / 'sim.yaml'
    overrides = {k: LaunchConfiguration(k) for k in ARGS if k != 'namespace'}
    return LaunchDescription([
        *(DeclareLaunchArgument(k, default_value=v) for k, v in ARGS.items()),
        Node(package='myrmex_sim', executable='sim', name='sim',
             namespace=LaunchConfiguration('namespace'), output='screen',
             parameters=[str(config), overrides]),
    ])

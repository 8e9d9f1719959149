"""The simulator alone: ``ros2 launch myrmex_bringup sim.launch.py scenario:=table2_A``.

Same arguments as ``myrmex.launch.py``, with ``control:=false`` by
default; pass ``control:=true`` for the whole simulated robot.
"""

from myrmex_bringup.launch_actions import generate_launch_description as _describe


def generate_launch_description():
    return _describe(hardware='sim', control='false')

"""The whole Myrmex graph: ``ros2 launch myrmex_bringup myrmex.launch.py hardware:=sim``.

Arguments: hardware (sim | emulated | real | none), scenario, namespace, control, overrides.
The processes come from ``myrmex_bringup.graph``, as for ``myrmex_launch``.
"""

from myrmex_bringup.launch_actions import generate_launch_description as _describe


def generate_launch_description():
    return _describe()

"""The robot's drivers: ``ros2 launch myrmex_bringup hardware.launch.py hardware:=real``.

``hardware:=emulated`` starts the protocol emulators on pseudo-terminals in place of the
robot. Same arguments as ``myrmex.launch.py``, with ``control:=false``.
"""

from myrmex_bringup.launch_actions import generate_launch_description as _describe


def generate_launch_description():
    return _describe(hardware='real', control='false')

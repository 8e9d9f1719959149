"""The robot description of Myrmex on ROS topics: ``robot_description`` and the TF tree.

``description_publisher`` latches the URDF; ``state_publisher`` (the role of
robot_state_publisher) puts every URDF link on ``tf`` / ``tf_static`` from ``joint_states``,
with its math in the ROS-free :mod:`myrmex_description.tf_tree`.
"""

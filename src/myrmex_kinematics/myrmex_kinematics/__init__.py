"""Whole-body kinematic model of the Myrmex hexapod (Bachega et al., IEEE Access 2023).

Pure Python and numpy (plus optional numba kernels); no ROS import anywhere.

Conventions
    * SI units and radians; REP-103 ``base_link`` (x forward, y left, z up, origin at the
      body centre) for everything that crosses the API. The paper's frame {B} appears only in
      :mod:`myrmex_kinematics.frames` (the one conversion) and :mod:`myrmex_kinematics.paper`.
    * Leg arrays (..., 6, 3): legs 1..6 (paper numbering, :class:`LegId` 0..5; 1-3 right
      front/middle/rear, 4-6 left), columns [thigh, femur, tibia].
    * Joint zero = leg fully stretched and level; thigh positive counter-clockwise from above;
      femur and tibia positive = foot down, on every leg (:mod:`myrmex_kinematics.leg`).
    * Names carry frames: ``p_base_foot`` (foot position in base_link), ``R_world_base``
      (attitude of base_link in world), ``v_base`` (velocity expressed in base_link).

Public API
    Model: :class:`HexapodModel`, :func:`load_model`, :class:`LegId`, :data:`JOINT_NAMES`.
    Legs: :func:`fk`, :func:`jacobian`, :func:`ik` (:class:`IKResult`), :func:`ik_all_branches`,
    :func:`ik_nearest`, :func:`foot_rotation`, :func:`jacobian_determinant`,
    :func:`foot_forces` (statics);
    :func:`warm_up` loads the compiled kernels (call it in a node constructor).
    Attitude: :func:`rotation_from_rpy`, :func:`rpy_from_rotation`,
    :func:`rotation_from_paper_angles`, :func:`paper_angles_from_rotation`,
    :func:`paper_euler_rates`, :func:`omega_from_paper_euler_rates`, :func:`base_from_paper`,
    :func:`paper_from_base`.
    Whole body: :func:`stance_joint_rates` (form 'exact' or 'paper'), :func:`stance_step`,
    :func:`paper_joint_rates` (eq. (58) as printed), :func:`body_pose_ik`.
    Stability: :func:`support_polygon`, :func:`stability_margin` (S_M, S_L, NESM),
    :func:`limiting_angles`.
    URDF: :mod:`myrmex_kinematics.urdf` (``generate_urdf``, ``default_urdf_path``).
"""

from .errors import KinematicsError, ModelError, ShapeError
from .frames import (
    C_BASE_PAPER,
    EulerRates,
    base_from_paper,
    omega_from_paper_euler_rates,
    paper_angles_from_rotation,
    paper_euler_rates,
    paper_from_base,
    rotation_from_paper_angles,
    rotation_from_rotvec,
    rotation_from_rpy,
    rotvec_from_rotation,
    rpy_from_rotation,
    skew,
    twist_flow,
)
from .leg import (
    BRANCHES,
    IKResult,
    fast_path_available,
    fk,
    foot_forces,
    foot_rotation,
    ik,
    ik_all_branches,
    ik_nearest,
    jacobian,
    jacobian_determinant,
)
from .model import (
    JOINT_NAMES,
    JOINT_TYPES,
    LEG_NAMES,
    HexapodModel,
    LegId,
    default_model_path,
    load_model,
)
from .stability import (
    StabilityMargins,
    SupportPolygon,
    limiting_angles,
    stability_margin,
    support_polygon,
)
from .wholebody import (
    body_pose_ik,
    paper_joint_rates,
    stance_joint_rates,
    stance_joint_rates_reference,
    stance_step,
    warm_up,
)

__all__ = [
    'BRANCHES',
    'C_BASE_PAPER',
    'JOINT_NAMES',
    'JOINT_TYPES',
    'LEG_NAMES',
    'EulerRates',
    'HexapodModel',
    'IKResult',
    'KinematicsError',
    'LegId',
    'ModelError',
    'ShapeError',
    'StabilityMargins',
    'SupportPolygon',
    'base_from_paper',
    'body_pose_ik',
    'default_model_path',
    'fast_path_available',
    'fk',
    'foot_forces',
    'foot_rotation',
    'ik',
    'ik_all_branches',
    'ik_nearest',
    'jacobian',
    'jacobian_determinant',
    'limiting_angles',
    'load_model',
    'omega_from_paper_euler_rates',
    'paper_angles_from_rotation',
    'paper_euler_rates',
    'paper_from_base',
    'paper_joint_rates',
    'rotation_from_paper_angles',
    'rotation_from_rotvec',
    'rotation_from_rpy',
    'rotvec_from_rotation',
    'rpy_from_rotation',
    'skew',
    'stability_margin',
    'stance_joint_rates',
    'stance_joint_rates_reference',
    'stance_step',
    'support_polygon',
    'twist_flow',
    'warm_up',
]

"""The pybullet world: one physics client owned by :class:`World`, passed to every call.

Bodies: the ground plane and terrain (static), the robot loaded from its URDF, and the
test rigs (the tilting platform and the per-leg pads), which are driven kinematically:
each step their joints are reset to the scripted position and velocity, so the contacts
see the rig's true motion, and a stiff motor holds them during the step.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import tempfile
import xml.etree.ElementTree as ET

import numpy as np
from numpy.typing import NDArray
import pybullet as pb

from myrmex_sim.errors import ModelError
from myrmex_sim.robot import JOINT_NAMES, N_LEGS
from myrmex_sim.scenarios import BlockRig, PlatformRig
from myrmex_sim.terrain import Box, Terrain

__all__ = ['BaseState', 'BlockBody', 'FoldedLink', 'PlatformBody', 'RobotBody', 'World',
           'fold_massless_leaves', 'quat_to_matrix']

FOOT_FRICTION = 0.9
GROUND_FRICTION = 1.0
_RIG_FORCE = 1e5


def _links_without_inertial(root: ET.Element) -> set[str]:
    return {link.get('name', '') for link in root.iter('link')
            if link.find('inertial') is None}


@dataclass(frozen=True)
class FoldedLink:
    """A massless leaf link that :func:`fold_massless_leaves` merged into its parent.

    Attributes:
        parent: name of the parent link.
        position: the folded link's frame origin in the parent's frame, m.
        orientation: parent <- folded link quaternion ``(x, y, z, w)``.
    """

    parent: str
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]


def _origin(element: ET.Element | None) -> tuple[list[float], list[float]]:
    """``(xyz, quaternion)`` of a URDF ``<origin>`` (identity when absent)."""
    if element is None:
        return [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]
    xyz = [float(v) for v in element.get('xyz', '0 0 0').split()]
    rpy = [float(v) for v in element.get('rpy', '0 0 0').split()]
    return xyz, list(pb.getQuaternionFromEuler(rpy))


def fold_massless_leaves(root: ET.Element) -> dict[str, FoldedLink]:
    """Merge the massless leaf links on fixed joints of a URDF into their parents, in place.

    Their ``<collision>`` and ``<visual>`` elements move to the parent, re-expressed in its
    frame, so the geometry and the masses are unchanged. pybullet carries every link through
    every constraint row of its solver, so the six foot links cost about a tenth of each
    step. (pybullet's own ``URDF_MERGE_FIXED_LINKS`` is not usable: it moves the merged
    tibia's centre of mass onto its joint, and gives links without ``<inertial>`` 1 kg.)

    Args:
        root: the ``<robot>`` element.

    Returns:
        the folded links by name.
    """
    links = {link.get('name', ''): link for link in root.findall('link')}
    joints = root.findall('joint')
    parents = {element.get('link', '') for j in joints
               if (element := j.find('parent')) is not None}
    folded: dict[str, FoldedLink] = {}
    for joint in joints:
        parent_el, child_el = joint.find('parent'), joint.find('child')
        if joint.get('type') != 'fixed' or parent_el is None or child_el is None:
            continue
        name = child_el.get('link', '')
        child, parent = links.get(name), links.get(parent_el.get('link', ''))
        if child is None or parent is None or child.find('inertial') is not None \
                or name in parents:
            continue
        pos, orn = _origin(joint.find('origin'))
        for element in child.findall('collision') + child.findall('visual'):
            local = element.find('origin')
            xyz, quat = pb.multiplyTransforms(pos, orn, *_origin(local))
            if local is None:
                local = ET.SubElement(element, 'origin')
            local.set('xyz', ' '.join(repr(v) for v in xyz))
            local.set('rpy', ' '.join(repr(v) for v in pb.getEulerFromQuaternion(quat)))
            parent.append(element)
        root.remove(joint)
        root.remove(child)
        folded[name] = FoldedLink(parent.get('name', ''), (pos[0], pos[1], pos[2]),
                                  (orn[0], orn[1], orn[2], orn[3]))
    return folded


def _sphere_radius(link: ET.Element | None) -> float:
    """Radius of the first collision sphere of a URDF link, m (0 without one)."""
    sphere = None if link is None else link.find('collision/geometry/sphere')
    return 0.0 if sphere is None else float(sphere.get('radius', '0'))


def quat_to_matrix(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrix of the unit quaternion ``q = (x, y, z, w)``, shape ``(3, 3)``."""
    x, y, z, w = (float(v) for v in q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


@dataclass
class BaseState:
    """Pose and velocity of ``base_link`` (its frame origin), world frame.

    Attributes:
        position: m, ``(3,)``.
        orientation: quaternion ``(x, y, z, w)``.
        R: rotation world <- base_link, ``(3, 3)``.
        linear: velocity of the base_link origin, m/s, world frame, ``(3,)``.
        angular: angular velocity, rad/s, world frame, ``(3,)``.
    """

    position: NDArray[np.float64]
    orientation: NDArray[np.float64]
    R: NDArray[np.float64]
    linear: NDArray[np.float64]
    angular: NDArray[np.float64]


class RobotBody:
    """The robot in a :class:`World`: joint and link indices and state queries."""

    def __init__(self, client: int, body: int, folded: dict[str, FoldedLink] | None = None,
                 foot_radius: float = 0.0) -> None:
        self.client = client
        self.body = body
        self.foot_radius = foot_radius
        by_joint: dict[str, int] = {}
        by_link: dict[str, int] = {}
        parent_of: dict[int, int] = {}
        for j in range(pb.getNumJoints(body, physicsClientId=client)):
            info = pb.getJointInfo(body, j, physicsClientId=client)
            by_joint[info[1].decode()] = j
            by_link[info[12].decode()] = j
            parent_of[j] = info[16]
        missing = [n for n in JOINT_NAMES if n not in by_joint]
        if missing:
            msg = f'robot model: URDF has no joint(s) {", ".join(missing)}'
            raise ModelError(msg)
        self.joint_indices = np.array([by_joint[n] for n in JOINT_NAMES], dtype=np.intp)
        self._joint_list = self.joint_indices.tolist()
        # Every link at or below a leg's tibia joint belongs to that leg's foot contact.
        self.foot_links: list[list[int]] = []
        for i in range(1, N_LEGS + 1):
            tibia = by_joint[f'leg{i}_tibia']
            links = [tibia]
            for j in sorted(parent_of):
                if parent_of[j] in links:
                    links.append(j)
            self.foot_links.append(links)
        self._leg_of_link = {link: leg for leg, links in enumerate(self.foot_links)
                             for link in links}
        self._link_names = {j: name for name, j in by_link.items()}
        self._link_names[-1] = pb.getBodyInfo(body, physicsClientId=client)[0].decode()
        #: Names of the base and every link, in pybullet's index order (base first).
        self.link_names = tuple(self._link_names[j] for j in sorted(self._link_names))
        # Foot tip frames: the foot link's, or where a folded foot link sat on its parent.
        identity = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
        self.tip_links: list[int] = []
        self._tip_offsets: list[tuple[tuple[float, ...], tuple[float, ...]]] = []
        for i in range(1, N_LEGS + 1):
            name = f'leg{i}_foot'
            fold = (folded or {}).get(name)
            if fold is not None and fold.parent in by_link:
                self.tip_links.append(by_link[fold.parent])
                self._tip_offsets.append((fold.position, fold.orientation))
            else:
                self.tip_links.append(by_link.get(name, self.foot_links[i - 1][-1]))
                self._tip_offsets.append(identity)
        dyn = pb.getDynamicsInfo(body, -1, physicsClientId=client)
        self._inertial_pos = np.asarray(dyn[3], dtype=np.float64)
        self._inertial_orn = np.asarray(dyn[4], dtype=np.float64)
        inv = pb.invertTransform(dyn[3], dyn[4])
        self._com_to_link = (np.asarray(inv[0]), np.asarray(inv[1]))
        for links in self.foot_links:
            for link in links:
                pb.changeDynamics(body, link, lateralFriction=FOOT_FRICTION,
                                  physicsClientId=client)
        # Solve only touching contacts: the near-misses of the tibiae (within the default
        # processing margin) otherwise cost about a third of every step. Friction anchors
        # correct the drift of sticking contacts: without them a few solver iterations let
        # standing feet creep (18 mm in a 40 mm body shift at 10 iterations, 0.4 mm with).
        for link in range(-1, pb.getNumJoints(body, physicsClientId=client)):
            pb.changeDynamics(body, link, contactProcessingThreshold=0.0, frictionAnchor=1,
                              physicsClientId=client)

    def fix_massless_links(self, names: set[str]) -> None:
        """Give the links ``names`` (no ``<inertial>`` in the URDF) a negligible mass.

        pybullet's URDF importer gives such links 1 kg and unit inertia; URDF semantics
        (and the robot's Table 1 mass budget) say they carry no mass.
        """
        n = pb.getNumJoints(self.body, physicsClientId=self.client)
        for j in range(n):
            info = pb.getJointInfo(self.body, j, physicsClientId=self.client)
            if info[12].decode() in names:
                pb.changeDynamics(self.body, j, mass=1e-6,
                                  localInertiaDiagonal=[1e-12, 1e-12, 1e-12],
                                  physicsClientId=self.client)

    def total_mass(self) -> float:
        """Sum of all link masses, kg."""
        n = pb.getNumJoints(self.body, physicsClientId=self.client)
        return float(sum(pb.getDynamicsInfo(self.body, j, physicsClientId=self.client)[0]
                         for j in range(-1, n)))

    def reset(self, q: NDArray[np.float64], position: NDArray[np.float64],
              orientation: NDArray[np.float64] | None = None) -> None:
        """Teleport: joints to ``q`` (rad, ``(18,)``), base_link to ``position`` (m, world)."""
        if orientation is None:
            orientation = np.array([0.0, 0.0, 0.0, 1.0])
        for idx, value in zip(self.joint_indices, q, strict=True):
            pb.resetJointState(self.body, int(idx), float(value), 0.0,
                               physicsClientId=self.client)
        # pybullet places the inertial frame; convert from the link frame.
        com_pos, com_orn = pb.multiplyTransforms(position.tolist(), orientation.tolist(),
                                                 self._inertial_pos.tolist(),
                                                 self._inertial_orn.tolist())
        pb.resetBasePositionAndOrientation(self.body, com_pos, com_orn,
                                           physicsClientId=self.client)
        pb.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)

    def configure_servos(self, torque: float, max_speed: float, gain: float, dt: float) -> None:
        """Set up the joint motors as the servo loop of :mod:`myrmex_sim.servos`.

        Each step, pybullet's joint motor asks for the speed
        ``kp·(p* − q)/dt + kd·(v* − qd) + qd`` clamped to ±``max_speed``, with ``q``, ``qd``
        the joint state at the start of the step, and delivers it with at most ``torque``.
        With ``kp = gain·dt`` and ``kd = 1`` that is the servo law
        ``v* + gain·(p* − q)``, for the set-point ``p*`` (rad) and its rate ``v*`` (rad/s)
        given to :meth:`drive`.

        Args:
            torque: stall torque, N·m.
            max_speed: no-load speed, rad/s.
            gain: position-error gain, 1/s.
            dt: physics step, s.
        """
        n = len(self._joint_list)
        self._forces = [torque] * n
        self._kp = [gain * dt] * n
        self._kd = [1.0] * n
        # The speed clamp (pybullet's maxVelocity) is only settable joint by joint; it stays
        # on the motor for later array commands.
        for j in self._joint_list:
            pb.setJointMotorControl2(self.body, j, pb.POSITION_CONTROL, force=torque,
                                     maxVelocity=max_speed, physicsClientId=self.client)

    def drive(self, setpoint: NDArray[np.float64], rate: NDArray[np.float64]) -> None:
        """Servo set-points (rad, ``(18,)``) and their rates (rad/s, ``(18,)``) for the motors."""
        pb.setJointMotorControlArray(
            self.body, self._joint_list, pb.POSITION_CONTROL,
            targetPositions=setpoint.tolist(), targetVelocities=rate.tolist(),
            positionGains=self._kp, velocityGains=self._kd, forces=self._forces,
            physicsClientId=self.client)

    def joint_positions(self) -> NDArray[np.float64]:
        """Joint positions, rad, ``(18,)``."""
        states = pb.getJointStates(self.body, self._joint_list, physicsClientId=self.client)
        return np.fromiter((s[0] for s in states), np.float64, len(states))

    def joint_states(self) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                    NDArray[np.float64]]:
        """Positions (rad), velocities (rad/s) and motor torques (N·m), each ``(18,)``."""
        states = pb.getJointStates(self.body, self._joint_list, physicsClientId=self.client)
        q = np.fromiter((s[0] for s in states), np.float64, len(states))
        qd = np.fromiter((s[1] for s in states), np.float64, len(states))
        tau = np.fromiter((s[3] for s in states), np.float64, len(states))
        return q, qd, tau

    def base_state(self) -> BaseState:
        """Pose and velocity of the base_link frame origin, world frame."""
        com_pos, com_orn = pb.getBasePositionAndOrientation(self.body,
                                                            physicsClientId=self.client)
        lin, ang = pb.getBaseVelocity(self.body, physicsClientId=self.client)
        pos, orn = pb.multiplyTransforms(com_pos, com_orn, self._com_to_link[0].tolist(),
                                         self._com_to_link[1].tolist())
        position = np.asarray(pos)
        orientation = np.asarray(orn)
        angular = np.asarray(ang)
        wx, wy, wz = ang
        rx, ry, rz = (pos[0] - com_pos[0], pos[1] - com_pos[1], pos[2] - com_pos[2])
        linear = np.array([lin[0] + wy * rz - wz * ry, lin[1] + wz * rx - wx * rz,
                           lin[2] + wx * ry - wy * rx])
        return BaseState(position, orientation, quat_to_matrix(orientation), linear, angular)

    def foot_forces(self) -> NDArray[np.float64]:
        """Total normal contact force on each leg's tibia and foot links, N, ``(6,)``.

        The forces the solver applied in the last step.
        """
        forces = [0.0] * N_LEGS
        self.add_foot_forces(forces)
        return np.array(forces)

    def add_foot_forces(self, total: list[float]) -> None:
        """Add :meth:`foot_forces` to ``total`` (N, legs 1..6), in place; cheap every step."""
        leg_of = self._leg_of_link.get
        for c in pb.getContactPoints(bodyA=self.body, physicsClientId=self.client):
            leg = leg_of(c[3])
            if leg is not None:
                total[leg] += c[9]

    def link_normal_forces(self) -> dict[str, float]:
        """Total normal contact force on each link that touches anything, N, by link name.

        The forces the solver applied in the last step; a diagnostic (which links other than
        the feet touch the terrain), not part of the sensor streams.
        """
        out: dict[str, float] = {}
        for c in pb.getContactPoints(bodyA=self.body, physicsClientId=self.client):
            name = self._link_names.get(c[3], str(c[3]))
            out[name] = out.get(name, 0.0) + float(c[9])
        return out

    def tip_positions(self) -> NDArray[np.float64]:
        """World positions of the six foot tips (``leg<i>_foot`` frames), m, ``(6, 3)``."""
        states = pb.getLinkStates(self.body, self.tip_links, physicsClientId=self.client)
        return np.array([pb.multiplyTransforms(s[4], s[5], *offset)[0]
                         for s, offset in zip(states, self._tip_offsets, strict=True)])

    def foot_bottoms(self) -> NDArray[np.float64]:
        """Lowest z of each foot's collision sphere (centred on the tip), m, ``(6,)``."""
        return self.tip_positions()[:, 2] - self.foot_radius


class PlatformBody:
    """The tilting plate on its pitch-roll gimbal, driven kinematically by its script."""

    def __init__(self, client: int, body: int, rig: PlatformRig) -> None:
        self.client = client
        self.body = body
        self.rig = rig

    def drive(self, t: float, dt: float) -> None:
        """Put the plate at its scripted angles for time ``t`` (s), with the script's rate."""
        pitch, roll = self.rig.angles(t)
        pitch1, roll1 = self.rig.angles(t + dt)
        rates = ((pitch1 - pitch) / dt, (roll1 - roll) / dt)
        for j, (angle, rate) in enumerate(zip((pitch, roll), rates, strict=True)):
            pb.resetJointState(self.body, j, angle, rate, physicsClientId=self.client)
        pb.setJointMotorControlArray(self.body, [0, 1], pb.POSITION_CONTROL,
                                     targetPositions=[pitch1, roll1],
                                     targetVelocities=list(rates), forces=[_RIG_FORCE] * 2,
                                     physicsClientId=self.client)

    def angles(self) -> tuple[float, float]:
        """Actual ``(pitch, roll)`` of the plate, rad."""
        s = pb.getJointStates(self.body, [0, 1], physicsClientId=self.client)
        return float(s[0][0]), float(s[1][0])


class BlockBody:
    """Six pads, one under each foot, on vertical prismatic joints (Fig. 11)."""

    def __init__(self, client: int, body: int, rig: BlockRig) -> None:
        self.client = client
        self.body = body
        self.rig = rig

    def drive(self, t: float, dt: float) -> None:
        """Set the pads to their scheduled heights for time ``t`` (s)."""
        h = self.rig.heights(t)
        h1 = self.rig.heights(t + dt)
        rate = (h1 - h) / dt
        for j in range(N_LEGS):
            pb.resetJointState(self.body, j, float(h[j]), float(rate[j]),
                               physicsClientId=self.client)
        pb.setJointMotorControlArray(self.body, list(range(N_LEGS)), pb.POSITION_CONTROL,
                                     targetPositions=h1.tolist(),
                                     targetVelocities=rate.tolist(),
                                     forces=[_RIG_FORCE] * N_LEGS,
                                     physicsClientId=self.client)

    def heights(self) -> NDArray[np.float64]:
        """Actual pad heights above the ground, m, ``(6,)``."""
        s = pb.getJointStates(self.body, list(range(N_LEGS)), physicsClientId=self.client)
        return np.array([v[0] for v in s])


class World:
    """A pybullet physics client and the bodies in it.

    Args:
        physics_rate: physics steps per simulated second, Hz.
        gui: open the pybullet window instead of running headless (DIRECT).
        solver_iterations: constraint-solver iterations per step.
    """

    def __init__(self, physics_rate: int, gui: bool = False,
                 solver_iterations: int = 10) -> None:
        self.client = pb.connect(pb.GUI if gui else pb.DIRECT)
        if self.client < 0:
            msg = 'pybullet: cannot connect (is a GUI available?)'
            raise ModelError(msg)
        self.dt = 1.0 / physics_rate
        pb.resetSimulation(physicsClientId=self.client)
        pb.setGravity(0.0, 0.0, -9.80665, physicsClientId=self.client)
        pb.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSubSteps=0,
                                     numSolverIterations=solver_iterations,
                                     deterministicOverlappingPairs=1,
                                     physicsClientId=self.client)
        self.ground: int | None = None
        self.terrain_bodies: list[int] = []

    def close(self) -> None:
        """Disconnect the client (idempotent)."""
        if self.client >= 0:
            pb.disconnect(physicsClientId=self.client)
            self.client = -1

    def step(self) -> None:
        """Advance the physics by one step."""
        pb.stepSimulation(physicsClientId=self.client)

    def ground_heights(self, xy: NDArray[np.float64], below: float) -> NDArray[np.float64]:
        """Height of the first surface under each point ``xy`` (m, ``(n, 2)``), from ``below``.

        Points with nothing underneath get ``-inf``.
        """
        starts = [[float(x), float(y), below] for x, y in xy]
        ends = [[float(x), float(y), -10.0] for x, y in xy]
        hits = pb.rayTestBatch(starts, ends, physicsClientId=self.client)
        return np.array([h[3][2] if h[0] >= 0 else -np.inf for h in hits])

    def add_terrain(self, terrain: Terrain) -> None:
        """Create the ground plane (if the terrain has one), its boxes and heightfield."""
        c = self.client
        if terrain.ground:
            shape = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
            self.ground = pb.createMultiBody(0.0, shape, physicsClientId=c)
            pb.changeDynamics(self.ground, -1, lateralFriction=GROUND_FRICTION,
                              physicsClientId=c)
        if terrain.boxes:
            self.terrain_bodies.append(self._add_boxes(terrain.boxes))
        hf = terrain.heightfield
        if hf is not None:
            ny, nx = hf.heights.shape
            shape = pb.createCollisionShape(
                pb.GEOM_HEIGHTFIELD, meshScale=[hf.cell, hf.cell, 1.0],
                heightfieldData=hf.heights.reshape(-1).tolist(),
                numHeightfieldRows=nx, numHeightfieldColumns=ny,
                heightfieldTextureScaling=1.0, physicsClientId=c)
            size_x, size_y = hf.size()
            # Bullet centres a heightfield on the middle of its height range.
            z_mid = (float(hf.heights.max()) + float(hf.heights.min())) / 2
            body = pb.createMultiBody(0.0, shape, basePosition=[
                hf.origin[0] + size_x / 2, hf.origin[1] + size_y / 2, z_mid],
                physicsClientId=c)
            pb.changeDynamics(body, -1, lateralFriction=GROUND_FRICTION, physicsClientId=c)
            self.terrain_bodies.append(body)

    def _add_boxes(self, boxes: tuple[Box, ...]) -> int:
        c = self.client
        bodies = []
        # One compound body per chunk keeps the broad phase small and creation fast;
        # pybullet silently keeps only the first 16 children of a compound shape.
        chunk = 16
        for k in range(0, len(boxes), chunk):
            part = boxes[k:k + chunk]
            shape = pb.createCollisionShapeArray(
                [pb.GEOM_BOX] * len(part),
                halfExtents=[list(b.half_extents) for b in part],
                collisionFramePositions=[list(b.center) for b in part],
                collisionFrameOrientations=[list(pb.getQuaternionFromEuler(b.rpy))
                                            for b in part],
                physicsClientId=c)
            body = pb.createMultiBody(0.0, shape, physicsClientId=c)
            pb.changeDynamics(body, -1, lateralFriction=GROUND_FRICTION, physicsClientId=c)
            bodies.append(body)
        self.terrain_bodies.extend(bodies[1:])
        return bodies[0]

    def load_robot(self, urdf: Path) -> RobotBody:
        """Load the robot URDF at 1 m height.

        Inertias come from the file; massless leaf links such as the feet are folded into
        their parents (:func:`fold_massless_leaves`); cylinders are exact (pybullet's default
        convex hull of a cylinder is about 1 mm fatter, and slower to collide).
        """
        urdf = Path(urdf)
        if not urdf.is_file():
            msg = f'robot model: URDF {urdf} does not exist'
            raise ModelError(msg)
        try:
            root = ET.parse(urdf).getroot()
        except ET.ParseError as exc:
            msg = f'robot model: cannot parse {urdf} ({exc})'
            raise ModelError(msg) from None
        foot_radius = _sphere_radius(root.find("link[@name='leg1_foot']"))
        folded = fold_massless_leaves(root)
        for mesh in root.iter('mesh'):
            name = mesh.get('filename', '')
            if name and '://' not in name and not Path(name).is_absolute():
                mesh.set('filename', str(urdf.parent / name))
        with tempfile.TemporaryDirectory(prefix='myrmex_sim-') as tmp:
            path = Path(tmp) / urdf.name
            ET.ElementTree(root).write(path, encoding='unicode')
            body = pb.loadURDF(str(path), [0.0, 0.0, 1.0],
                               flags=pb.URDF_USE_INERTIA_FROM_FILE | pb.URDF_USE_IMPLICIT_CYLINDER,
                               physicsClientId=self.client)
        if body < 0:
            msg = f'robot model: pybullet cannot load {urdf}'
            raise ModelError(msg)
        robot = RobotBody(self.client, body, folded, foot_radius)
        robot.fix_massless_links(_links_without_inertial(root))
        return robot

    def add_platform(self, rig: PlatformRig,
                     pedestal_xy: NDArray[np.float64] | None = None) -> PlatformBody:
        """Create the gimbal plate (top face at z = 0) and pedestals at ``pedestal_xy`` (m)."""
        c = self.client
        sx, sy, th = rig.size
        shapes = [pb.GEOM_BOX]
        halves = [[sx / 2, sy / 2, th / 2]]
        frames = [[0.0, 0.0, -th / 2]]
        for xy in (pedestal_xy if pedestal_xy is not None else []):
            shapes.append(pb.GEOM_BOX)
            h = rig.pedestal_height
            halves.append([rig.pedestal_size / 2, rig.pedestal_size / 2, h / 2])
            frames.append([float(xy[0]), float(xy[1]), h / 2])
        plate = pb.createCollisionShapeArray(shapes, halfExtents=halves,
                                             collisionFramePositions=frames,
                                             physicsClientId=c)
        body = pb.createMultiBody(
            baseMass=0.0, baseCollisionShapeIndex=-1, basePosition=[0.0, 0.0, 0.0],
            linkMasses=[1.0, 20.0], linkCollisionShapeIndices=[-1, plate],
            linkVisualShapeIndices=[-1, -1], linkPositions=[[0, 0, 0], [0, 0, 0]],
            linkOrientations=[[0, 0, 0, 1], [0, 0, 0, 1]],
            linkInertialFramePositions=[[0, 0, 0], [0, 0, 0]],
            linkInertialFrameOrientations=[[0, 0, 0, 1], [0, 0, 0, 1]],
            linkParentIndices=[0, 1], linkJointTypes=[pb.JOINT_REVOLUTE, pb.JOINT_REVOLUTE],
            linkJointAxis=[[0, 1, 0], [1, 0, 0]], physicsClientId=c)
        pb.changeDynamics(body, 1, lateralFriction=GROUND_FRICTION, physicsClientId=c)
        return PlatformBody(c, body, rig)

    def add_blocks(self, rig: BlockRig, foot_xy: NDArray[np.float64]) -> BlockBody:
        """Create the six pads under the feet at ``foot_xy`` (m, ``(6, 2)``), top at z = 0."""
        c = self.client
        depth = max(2 * rig.height, 0.05)
        n = N_LEGS
        # The pad hangs below its link frame, so the joint position is the pad's top height.
        shape = pb.createCollisionShape(pb.GEOM_BOX,
                                        halfExtents=[rig.size / 2, rig.size / 2, depth / 2],
                                        collisionFramePosition=[0.0, 0.0, -depth / 2],
                                        physicsClientId=c)
        body = pb.createMultiBody(
            baseMass=0.0, baseCollisionShapeIndex=-1, basePosition=[0.0, 0.0, 0.0],
            linkMasses=[1.0] * n, linkCollisionShapeIndices=[shape] * n,
            linkVisualShapeIndices=[-1] * n,
            linkPositions=[[float(x), float(y), 0.0] for x, y in foot_xy],
            linkOrientations=[[0, 0, 0, 1]] * n,
            linkInertialFramePositions=[[0, 0, -depth / 2]] * n,
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * n,
            linkParentIndices=[0] * n, linkJointTypes=[pb.JOINT_PRISMATIC] * n,
            linkJointAxis=[[0, 0, 1]] * n, physicsClientId=c)
        if self.ground is not None:
            for j in range(n):
                pb.setCollisionFilterPair(self.ground, body, -1, j, 0, physicsClientId=c)
        for j in range(n):
            pb.changeDynamics(body, j, lateralFriction=GROUND_FRICTION, physicsClientId=c)
        return BlockBody(c, body, rig)

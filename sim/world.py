"""The PyBullet world of the grasp trials: one client, one floating gripper, one object at a time.

One :class:`GraspWorld` per worker process, reused across all trials (poses are
reset, nothing is reloaded between trials of one object). World frame: z up,
gravity -z. The gripper hangs with its approach axis (+z of the grasp frame)
pointing down, as when picking from a bin, so gravity pulls the object out of the
fingers along the approach axis and off-centre masses turn about the closing axis.

A trial: reset the object and the open gripper (with the trial's pose error),
close both fingers with the trial's force (no gravity yet), switch gravity on,
lift, shake, hold, and succeed if the object still touches both pads and stays
between them. Units: m, kg, N, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.spatial.transform import Rotation

from ..common.c_stdout import c_stdout_captured, pass_on
from ..common.frames import invert, make_transform, matrix_to_quat_wxyz, quat_wxyz_to_xyzw
from .bullet import BulletClient, pybullet
from .config import TrialPhysicsConfig
from .gripper import GripperSpec
from .parameters import G, TrialParams

FINGERS = (0, 1)
CONSTRAINT_ERP = 0.2
"""Share of a constraint's position error PyBullet corrects per step (its default, set explicitly)."""
T_WORLD_GRASP0 = make_transform(np.diag([1.0, -1.0, -1.0]), [0.0, 0.0, 1.0])
"""Nominal grasp pose in the world: approach (+z) pointing down, 1 m above the origin."""


@dataclass(frozen=True)
class ObjectBody:
    """What the world needs of an object: convex part files and mass properties per kg (object frame)."""

    key: str
    part_files: tuple
    T_obj_com: np.ndarray  # centre of mass and principal axes in the object frame
    inertia_per_kg: tuple  # principal moments of inertia divided by the mass (m^2)
    radius_m: float  # bounding radius about the centre of mass


@dataclass(frozen=True)
class TrialOutcome:
    success: bool
    failure: str | None


def _pose(T: np.ndarray):
    """Position and xyzw quaternion of a 4x4 (PyBullet's order)."""
    return T[:3, 3].tolist(), quat_wxyz_to_xyzw(matrix_to_quat_wxyz(T[:3, :3])).tolist()


def pose_error_transform(error) -> np.ndarray:
    """The 4x4 of a pose error (dx, dy, dz, rx, ry, rz) in the grasp frame."""
    e = np.asarray(error, dtype=float)
    return make_transform(Rotation.from_rotvec(e[3:6]).as_matrix(), e[:3])


def lift_rate(ph: TrialPhysicsConfig, close_hz: float, t: float) -> float:
    """Physics rate (Hz) of a step that starts ``t`` s into the lift: close_hz, halved every
    ``rate_transition_s`` down to ph.hz, and at least ph.shake_rate_hz while the hand shakes."""
    rate, since = close_hz, t
    while rate > ph.hz and since >= ph.rate_transition_s:
        rate, since = max(rate / 2, ph.hz), since - ph.rate_transition_s
    if ph.lift_s <= t < ph.lift_s + ph.shake_cycles / ph.shake_hz:
        rate = max(rate, ph.shake_rate_hz)
    return rate


def hand_path(ph: TrialPhysicsConfig, t: float) -> tuple[str, np.ndarray]:
    """Phase and hand offset (m, world) ``t`` s after the lift starts: a smooth lift, a shake, a hold."""
    if t <= ph.lift_s:
        s = 0.5 - 0.5 * math.cos(math.pi * t / ph.lift_s)
        return "lift", np.array([0.0, 0.0, ph.lift_m * s])
    t -= ph.lift_s
    t_shake = ph.shake_cycles / ph.shake_hz
    if t <= t_shake:
        w = 2 * math.pi * ph.shake_hz
        a = ph.shake_amplitude_m
        return "shake", np.array([a * math.sin(w * t), 0.0, ph.lift_m + 0.5 * a * math.sin(2 * w * t)])
    return "hold", np.array([0.0, 0.0, ph.lift_m])


@lru_cache(maxsize=8)
def lift_schedule(ph: TrialPhysicsConfig, close_hz: float) -> tuple:
    """Every step of the lift, shake and hold: (rate in Hz, phase, hand offset (dx, dy, dz) in m, world).

    The same for every trial of these settings, so it is worked out once.
    """
    steps, t, t_end = [], 0.0, ph.lift_s + ph.shake_cycles / ph.shake_hz + ph.hold_s
    while t < t_end - 1e-9:
        hz = lift_rate(ph, close_hz, t)
        t += 1.0 / hz
        phase, offset = hand_path(ph, t)
        steps.append((hz, phase, tuple(float(v) for v in offset)))
    return tuple(steps)


def direct_client() -> BulletClient:
    """A PyBullet DIRECT client, connected without PyBullet's ``argv[0]=`` line on stdout (other lines go to stderr)."""
    with c_stdout_captured() as printed:
        client = BulletClient(connection_mode=pybullet.DIRECT)
    pass_on(printed.text, noise=("argv[0]=",))
    return client


class GraspWorld:
    """Owns one PyBullet DIRECT client with the gripper loaded once."""

    def __init__(self, gripper: GripperSpec, physics: TrialPhysicsConfig, urdf_path: str):
        self.gripper = gripper
        self.physics = physics
        self.client = direct_client()
        c = self.client
        self._cid = c._client  # the raw client id: hot calls skip BulletClient's per-call wrapping
        c.setPhysicsEngineParameter(
            numSolverIterations=physics.solver_iterations,
            solverResidualThreshold=physics.solver_residual,
            numSubSteps=0,
            deterministicOverlappingPairs=1,
            enableSAT=int(physics.sat_contacts),
            erp=CONSTRAINT_ERP,
        )
        self._sat_flag = pybullet.URDF_INITIALIZE_SAT_FEATURES if physics.sat_contacts else 0
        self.hand = c.loadURDF(str(urdf_path), useFixedBase=False, flags=pybullet.URDF_USE_INERTIA_FROM_FILE | self._sat_flag)
        info = c.getDynamicsInfo(self.hand, -1)
        if np.linalg.norm(info[3]) > 1e-9:
            raise RuntimeError(f"{urdf_path}: the hand's inertial origin must be at the link origin")
        for j in FINGERS:
            c.setJointMotorControl2(self.hand, j, pybullet.VELOCITY_CONTROL, targetVelocity=0.0, force=0.0)
        self.hand_cid = c.createConstraint(self.hand, -1, -1, -1, pybullet.JOINT_FIXED, [0, 0, 0], [0, 0, 0], [0, 0, 1])
        self.gear_cid = c.createConstraint(
            self.hand, FINGERS[0], self.hand, FINGERS[1], pybullet.JOINT_GEAR, [0, 1, 0], [0, 0, 0], [0, 0, 0]
        )
        self._hz = None
        self._set_rate(physics.hz)
        self.T_hand_grasp = gripper.T_hand_grasp
        self.T_grasp_hand = invert(self.T_hand_grasp)
        self.body: ObjectBody | None = None
        self.obj = None

    def close(self):
        if self.client is not None:
            self.client.disconnect()
            self.client = None

    # -- objects -----------------------------------------------------------
    def load_object(self, body: ObjectBody) -> None:
        """Make ``body`` the object of the next trials (no-op if it already is)."""
        if self.body is not None and self.body.key == body.key:
            return
        c = self.client
        if self.obj is not None:
            c.removeBody(self.obj)
            self.obj = None
        files = [str(f) for f in body.part_files]
        if len(files) == 1:
            shape = c.createCollisionShape(pybullet.GEOM_MESH, fileName=files[0], flags=self._sat_flag)
        else:
            shape = c.createCollisionShapeArray(
                shapeTypes=[pybullet.GEOM_MESH] * len(files),
                fileNames=files,
                meshScales=[[1, 1, 1]] * len(files),
                flags=[self._sat_flag] * len(files),
            )
        if shape < 0:
            raise RuntimeError(f"PyBullet could not load the collision parts {files}")
        com, quat = _pose(body.T_obj_com)
        self.obj = c.createMultiBody(
            baseMass=0.1,
            baseCollisionShapeIndex=shape,
            basePosition=[0, 0, -5],
            baseInertialFramePosition=com,
            baseInertialFrameOrientation=quat,
        )
        self.body = body

    # -- helpers -----------------------------------------------------------
    def _touching(self, finger: int) -> bool:
        return len(pybullet.getContactPoints(self.hand, self.obj, finger, -1, physicsClientId=self._cid)) > 0

    def _step(self, squeeze_n: float):
        """One physics step with both fingers pressing closed with ``squeeze_n`` (N).

        An explicit joint torque, set again every step (it lasts one step). A velocity
        motor with a force limit pushes only as hard as its convergence allows at 60 Hz
        (measured: 8 of 40 N at the jaw speed), which biases the trials towards drops.
        """
        pybullet.setJointMotorControlArray(
            self.hand, FINGERS, pybullet.TORQUE_CONTROL, forces=[-squeeze_n, -squeeze_n], physicsClientId=self._cid
        )
        pybullet.stepSimulation(physicsClientId=self._cid)

    def _set_rate(self, hz: float):
        """Step at ``hz`` from now on.

        PyBullet turns every force limit into an impulse limit with the time step current
        when the limit is set, so limits are set again after each change of rate (callers
        also set the hand target and the finger motors after it).
        """
        if hz == self._hz:
            return
        self.client.setPhysicsEngineParameter(fixedTimeStep=1.0 / hz)
        self.client.changeConstraint(self.gear_cid, gearRatio=-1, erp=0.2, maxForce=2 * self.gripper.force_peak_n)
        self._hz = hz

    def _set_hand_target(self, position, orientation):
        """Bring the hand to ``position`` (world, m) and ``orientation`` (xyzw) within the next step.

        A robot arm follows its commanded path. PyBullet's constraint closes only CONSTRAINT_ERP of its
        position error per step, so a hand that chased the path itself trailed the lift by up to 29 mm
        at 60 Hz and 10 mm at 240 Hz: the shake was gentler than configured, and differently so at
        each rate. The constraint's target is therefore set that much further along the error.
        """
        here = pybullet.getBasePositionAndOrientation(self.hand, physicsClientId=self._cid)[0]
        lead = [h + (p - h) / CONSTRAINT_ERP for h, p in zip(here, position)]
        pybullet.changeConstraint(self.hand_cid, lead, orientation, maxForce=self.physics.hand_max_force_n, physicsClientId=self._cid)

    def object_in_grasp_frame(self) -> np.ndarray:
        """The object's centre of mass in the current (moving) grasp frame."""
        c = self.client
        p_obj, _ = c.getBasePositionAndOrientation(self.obj)
        p_h, q_h = c.getBasePositionAndOrientation(self.hand)
        T_wh = make_transform(Rotation.from_quat(q_h).as_matrix(), p_h)
        T_wg = T_wh @ self.T_hand_grasp
        return invert(T_wg)[:3, :3] @ np.asarray(p_obj) + invert(T_wg)[:3, 3]

    def _forget_contacts(self):
        """Drop the contact caches of the last trial (one step with the object far away), so a
        trial's outcome does not depend on the trials before it."""
        pybullet.resetBasePositionAndOrientation(self.obj, [0, 0, -5], [0, 0, 0, 1], physicsClientId=self._cid)
        pybullet.stepSimulation(physicsClientId=self._cid)

    # -- the trial ---------------------------------------------------------
    def run_trial(self, T_obj_grasp: np.ndarray, open_width_m: float, width_m: float, params: TrialParams) -> TrialOutcome:
        """One trial of the grasp ``T_obj_grasp`` (object frame) with the draws in ``params``."""
        if self.body is None:
            raise RuntimeError("load_object() first")
        c, ph, body = self.client, self.physics, self.body
        self._forget_contacts()
        T_world_obj = T_WORLD_GRASP0 @ invert(T_obj_grasp)
        pos, orn = _pose(T_world_obj @ body.T_obj_com)
        c.resetBasePositionAndOrientation(self.obj, pos, orn)
        c.resetBaseVelocity(self.obj, [0, 0, 0], [0, 0, 0])
        m = params.mass_kg
        c.changeDynamics(
            self.obj,
            -1,
            mass=m,
            localInertiaDiagonal=[m * v for v in body.inertia_per_kg],
            lateralFriction=params.lateral_friction,
            spinningFriction=params.spinning_friction,
            rollingFriction=0.0,
        )
        T_world_hand = T_WORLD_GRASP0 @ pose_error_transform(params.pose_error) @ self.T_grasp_hand
        pos, orn = _pose(T_world_hand)
        c.resetBasePositionAndOrientation(self.hand, pos, orn)
        c.resetBaseVelocity(self.hand, [0, 0, 0], [0, 0, 0])
        q_open = min(open_width_m / 2, self.gripper.stroke_m / 2)
        for j in FINGERS:
            c.resetJointState(self.hand, j, q_open, 0.0)

        # close without gravity (the object floats where the grasp found it): fingers move at the
        # gripper's speed until both touch, then press with the trial's force (see _step)
        c.setGravity(0, 0, 0)
        close_hz = max(ph.close_hz, ph.hz)
        self._set_rate(close_hz)  # contact onset decides squeeze-outs: finer steps while the jaw closes
        self._set_hand_target(pos, orn)
        c.setJointMotorControlArray(
            self.hand,
            FINGERS,
            pybullet.VELOCITY_CONTROL,
            targetVelocities=[-self.gripper.finger_speed_m_s] * 2,
            forces=[params.force_n] * 2,
        )
        travel = max(q_open - width_m / 2, 0.0)
        n_move = int(math.ceil((travel / self.gripper.finger_speed_m_s) * close_hz * 1.5)) + 2
        for _ in range(n_move):
            pybullet.stepSimulation(physicsClientId=self._cid)
            if self._touching(FINGERS[0]) and self._touching(FINGERS[1]):
                break
        for _ in range(max(1, int(round(ph.align_s * close_hz)))):  # slow push: the object turns onto the pads
            pybullet.stepSimulation(physicsClientId=self._cid)
        c.setJointMotorControlArray(self.hand, FINGERS, pybullet.VELOCITY_CONTROL, targetVelocities=[0.0, 0.0], forces=[0.0, 0.0])
        n_settle = max(1, int(round(ph.settle_s * close_hz)))
        n_ramp = max(1, n_settle // 2)
        for i in range(n_settle):  # the force ramps up over the first half, as a real gripper's does
            self._step(params.force_n * min(1.0, (i + 1) / n_ramp))
        if not (self._touching(FINGERS[0]) and self._touching(FINGERS[1])):
            return TrialOutcome(False, "no_grip")
        # lift, shake and hold against gravity; the steps coarsen from close_hz to hz over the first
        # moments (a jump straight to 60 Hz shakes objects held near the friction limit loose)
        c.setGravity(0, 0, -G)
        x, y, z = pos
        for step, (hz, phase, (dx, dy, dz)) in enumerate(lift_schedule(ph, close_hz), start=1):
            self._set_rate(hz)
            self._set_hand_target([x + dx, y + dy, z + dz], orn)
            self._step(params.force_n)
            if step % ph.check_every == 0 and not (self._touching(FINGERS[0]) or self._touching(FINGERS[1])):
                return TrialOutcome(False, f"dropped_{phase}")
        if not (self._touching(FINGERS[0]) and self._touching(FINGERS[1])):
            return TrialOutcome(False, "slipped")
        p = self.object_in_grasp_frame()
        if np.linalg.norm(p) > body.radius_m + 0.02:
            return TrialOutcome(False, "slipped")
        return TrialOutcome(True, None)

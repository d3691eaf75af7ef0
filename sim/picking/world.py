"""A PyBullet carrier filled with objects, a depth camera above it, and the Panda hand.

World frame: z up, the carrier floor's top face at z = 0, its centre at the origin; the
carrier (a Euro container by default) stands on a ground plane.
The camera looks straight down from ``camera_height_m`` with image +u along world +x
(OpenCV camera frame: x right, y down, z forward). The hand is the same generated
URDF as the grasp trials (sim/gripper.py), floating and moved by a constraint.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ...common.frames import invert, make_transform
from ...scene.hand_room import jaw_opening
from ...scene.sensor_models import apply_sensor
from ..bullet import pybullet
from ..world import direct_client
from .bodies import build_classic_carrier, create_object, packed_layout, pose_xyzw, set_mass_properties
from .objects import ObjectSpec
from .records import GraspOutcome, PickingConfig  # re-exported: the world's config and outcome

FINGERS = (0, 1)
G = 9.81


class PickingWorld:
    """One DIRECT client: carrier, hand, and the objects of the current round."""

    def __init__(self, config: PickingConfig, urdf_dir: str | Path):
        from ..gripper import write_urdf

        self.config = config
        self.client = direct_client()  # without PyBullet's argv[0]= line on stdout
        c = self.client
        c.setPhysicsEngineParameter(
            fixedTimeStep=1.0 / config.hz, numSolverIterations=config.solver_iterations, deterministicOverlappingPairs=1
        )
        c.setGravity(0, 0, -G)
        self._build_carrier()
        self.hand = c.loadURDF(
            str(write_urdf(config.gripper, urdf_dir)),
            basePosition=[0, 0, 2.0],
            useFixedBase=False,
            flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
        )
        for j in FINGERS:
            c.setJointMotorControl2(self.hand, j, pybullet.VELOCITY_CONTROL, targetVelocity=0.0, force=0.0)
        self.hand_cid = c.createConstraint(self.hand, -1, -1, -1, pybullet.JOINT_FIXED, [0, 0, 0], [0, 0, 0], [0, 0, 2.0])
        gear = c.createConstraint(self.hand, FINGERS[0], self.hand, FINGERS[1], pybullet.JOINT_GEAR, [0, 1, 0], [0, 0, 0], [0, 0, 0])
        c.changeConstraint(gear, gearRatio=-1, erp=0.2, maxForce=2 * config.gripper.force_peak_n)
        self.objects: dict = {}  # body id -> ObjectSpec: the scored objects
        self.clutter: dict = {}  # body id -> the plan's InstanceSpec: packaging and distractors, not scored (plan_view.py)

    def close(self):
        if self.client is not None:
            self.client.disconnect()
            self.client = None

    # -- scene ---------------------------------------------------------------
    def _build_carrier(self):
        self.carrier, self.ground = build_classic_carrier(self.client, self.config)

    def clear_objects(self):
        """Remove the objects and the clutter."""
        for body in [*self.objects, *self.clutter]:
            self.client.removeBody(body)
        self.objects.clear()
        self.clutter.clear()

    def moving_bodies(self) -> list:
        """The bodies that settle: the objects, then the dynamic clutter."""
        return [*self.objects, *(b for b, inst in self.clutter.items() if inst.dynamic)]

    def _create(self, spec: ObjectSpec, position, orientation) -> int:
        body, extent = create_object(self.client, spec, position, orientation, self.config.fit_width_m)
        self.set_mass_properties(body, spec.mass_kg, extent)
        self.objects[body] = spec
        return body

    def set_mass_properties(self, body: int, mass_kg: float, extent_m) -> None:
        """A solid box of the object's extents (m), the benchmark's friction (bodies.set_mass_properties)."""
        set_mass_properties(self.client, body, mass_kg, extent_m, self.config.lateral_friction)

    def settle(self, max_steps: int | None = None, speed_m_s: float = 0.01):
        """Step until every object and dynamic clutter body moves slower than ``speed_m_s`` (or the step cap)."""
        c = self.client
        for step in range(max_steps or self.config.settle_steps):
            c.stepSimulation()
            if step % 24 == 23 and all(np.linalg.norm(c.getBaseVelocity(b)[0]) < speed_m_s for b in self.moving_bodies()):
                break

    def fill(self, specs: list, mode: str, rng: np.random.Generator):
        """Place ``specs`` in the carrier: "pile" drops them in a heap, "packed" stands them side by side."""
        self.clear_objects()
        L, W, H = self.config.carrier_inner_m
        if mode == "pile":
            for k, spec in enumerate(specs):
                xy = rng.uniform([-L / 6, -W / 6], [L / 6, W / 6])
                orientation = Rotation.random(random_state=int(rng.integers(2**31))).as_quat().tolist()
                self._create(spec, [float(xy[0]), float(xy[1]), H + 0.05 + 0.04 * k], orientation)
                self.settle(max_steps=120)
        elif mode == "packed":
            self._pack(specs, rng)
        else:
            raise ValueError(f"mode {mode!r}: use 'pile' or 'packed'")
        self.settle()
        self.remove_outside()

    def _pack(self, specs: list, rng: np.random.Generator):
        """Stand the objects upright side by side in rows, ``packed_gap_m`` apart, as a person packs a carrier.

        Each object gets a random yaw; its footprint (world AABB) sets its place in the row
        (bodies.packed_layout), the rows are stacked along y, and the block sits near the carrier's centre.
        """
        bodies = []
        for k, spec in enumerate(specs):
            yaw = rng.uniform(-math.pi, math.pi)
            bodies.append(self._create(spec, [0.0, 0.0, 1.0 + 0.3 * k], Rotation.from_euler("z", yaw).as_quat().tolist()))
        boxes = [tuple(np.array(v) for v in self.client.getAABB(b)) for b in bodies]
        for body, (box_lo, _), (x_min, y_min) in zip(bodies, boxes, packed_layout(boxes, self.config, rng)):
            pos, orn = self.client.getBasePositionAndOrientation(body)
            target_lo = np.array([x_min, y_min, 0.002])
            self.client.resetBasePositionAndOrientation(body, (np.array(pos) + target_lo - box_lo).tolist(), orn)
        self.settle()

    def remove_outside(self) -> int:
        """Drop objects that ended outside the carrier (they cannot be picked); returns how many."""
        L, W, _ = self.config.carrier_inner_m
        gone = [b for b in self.objects if not self.inside_carrier(b, L, W)]
        for b in gone:
            self.client.removeBody(b)
            del self.objects[b]
        return len(gone)

    def inside_carrier(self, body, L, W) -> bool:
        p = self.client.getBasePositionAndOrientation(body)[0]
        return abs(p[0]) < L / 2 and abs(p[1]) < W / 2 and -0.02 < p[2] < self.config.carrier_inner_m[2] + 0.1

    # -- camera --------------------------------------------------------------
    def render_depth(self, rng: np.random.Generator | None = None) -> np.ndarray:
        """z-depth (m) of the OpenCV camera frame from PyBullet's tiny renderer (0: no reading), as ``config.sensor``
        reads it when set (shadows, dropout, noise of that sensor model), then with the optional Gaussian noise and
        dropout. ``rng`` draws the sensor's effects (None: the exact depth)."""
        c, cfg = self.client, self.config
        n, f = cfg.near_m, cfg.far_m
        w, h = cfg.width, cfg.height
        proj = [
            2 * cfg.fx / w,
            0,
            0,
            0,
            0,
            2 * cfg.fy / h,
            0,
            0,
            1 - 2 * cfg.cx / w,
            2 * cfg.cy / h - 1,
            -(f + n) / (f - n),
            -1,
            0,
            0,
            -2 * f * n / (f - n),
            0,
        ]
        T_cam_world_gl = np.diag([1.0, -1.0, -1.0, 1.0]) @ invert(cfg.T_world_cam)  # OpenGL camera looks down its -z
        view = T_cam_world_gl.T.reshape(-1).tolist()
        _, _, _, zbuf, _ = c.getCameraImage(w, h, viewMatrix=view, projectionMatrix=proj, renderer=pybullet.ER_TINY_RENDERER)
        zbuf = np.asarray(zbuf, dtype=np.float64).reshape(h, w)
        depth = (f * n / (f - (f - n) * zbuf)).astype(np.float32)
        depth[depth >= 0.999 * f] = 0.0  # nothing hit before the far plane
        if rng is not None and cfg.sensor:
            depth = apply_sensor(depth, cfg.sensor, rng, focal_px=cfg.fx, cx=cfg.cx, cy=cfg.cy)
        if rng is not None and cfg.depth_noise_m > 0:
            depth = np.where(depth > 0, depth + rng.normal(0, cfg.depth_noise_m, depth.shape).astype(np.float32), 0)
        if rng is not None and cfg.dropout > 0:
            depth[rng.random(depth.shape) < cfg.dropout] = 0.0
        return depth

    def workspace_mask(self, depth: np.ndarray, margin_m: float = 0.005) -> np.ndarray:
        """Pixels whose surface point lies over the carrier's inner footprint (the workspace crop)."""
        cfg = self.config
        h, w = depth.shape
        u, v = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
        p_cam = np.stack([(u - cfg.cx) * depth / cfg.fx, (v - cfg.cy) * depth / cfg.fy, depth], axis=-1)
        T = cfg.T_world_cam
        p_world = p_cam @ T[:3, :3].T + T[:3, 3]
        L, W, _ = cfg.carrier_inner_m
        return (depth > 0) & (np.abs(p_world[..., 0]) < L / 2 - margin_m) & (np.abs(p_world[..., 1]) < W / 2 - margin_m)

    # -- grasping --------------------------------------------------------------
    def _hand_target(self, T_world_hand, max_force=200.0):
        pos, orn = pose_xyzw(T_world_hand)
        self.client.changeConstraint(self.hand_cid, pos, orn, maxForce=max_force)

    def _move(self, T_from, T_to, seconds: float, watch=None, guard_n: float = 0.0) -> np.ndarray:
        """Move the hand target from ``T_from`` to ``T_to`` (cosine profile); returns the last target.

        ``watch()`` is called every 8 steps. ``guard_n`` > 0: a guarded move that stops where the
        hand's contacts push back with at least this force (N), like a robot's force-guarded descent.
        """
        steps = max(1, int(seconds * self.config.hz))
        T = T_from.copy()
        for i in range(steps):
            s = 0.5 - 0.5 * math.cos(math.pi * (i + 1) / steps)
            T = T_from.copy()
            T[:3, 3] = (1 - s) * T_from[:3, 3] + s * T_to[:3, 3]
            self._hand_target(T)
            self.client.stepSimulation()
            if watch is not None and i % 8 == 7:
                watch()
            if guard_n > 0 and i % 2 == 1 and self._contact_force() >= guard_n:
                if watch is not None:
                    watch()
                T = T.copy()
                T[:3, 3] = self._link_position()
                self._hand_target(T)
                break
        return T

    def _contact_force(self) -> float:
        """Sum of the normal forces (N) on the hand now."""
        return float(sum(p[9] for p in self.client.getContactPoints(bodyA=self.hand)))

    def _link_position(self) -> np.ndarray:
        """The hand's link origin now (its base is the centre of mass)."""
        c = self.client
        pos, orn = c.getBasePositionAndOrientation(self.hand)
        inertial = c.getDynamicsInfo(self.hand, -1)[3]
        inv_pos, inv_orn = c.invertTransform(inertial, [0, 0, 0, 1])
        return np.asarray(c.multiplyTransforms(pos, orn, inv_pos, inv_orn)[0])

    def _touching(self, finger, body) -> bool:
        return len(self.client.getContactPoints(self.hand, body, finger, -1)) > 0

    def _hand_contacts(self) -> set:
        """Bodies the hand touches now (the carrier included)."""
        return {p[2] for p in self.client.getContactPoints(bodyA=self.hand)}

    def _opening_m(self) -> float:
        return float(sum(self.client.getJointState(self.hand, j)[0] for j in FINGERS))

    def execute(self, T_world_grasp: np.ndarray, width_m: float) -> tuple:
        """Approach from above, close, lift: (success, picked body id or None). See :meth:`grasp`."""
        outcome = self.grasp(T_world_grasp, width_m)
        return outcome.success, outcome.body

    def grasp(self, T_world_grasp: np.ndarray, width_m: float) -> GraspOutcome:
        """Approach from above with the jaw opened to ``width_m`` + margin, close, lift; what happened, phase by phase.

        Success: after the lift an object is held between both fingers, above the rim. Clutter held so is carried
        out too (removed, as a robot would drop it elsewhere) but is no success (``GraspOutcome.held_clutter``).
        """
        c, cfg, gripper = self.client, self.config, self.config.gripper
        # a guarded descent: the controller stops the pads just above the carrier floor
        T_world_grasp = np.array(T_world_grasp, dtype=float)
        T_world_grasp[2, 3] = max(T_world_grasp[2, 3], gripper.pad_length_m / 2 + 0.002)
        T_grasp_hand = invert(gripper.T_hand_grasp)
        T_world_hand = T_world_grasp @ T_grasp_hand
        approach = T_world_grasp[:3, 2]
        T_pre = T_world_hand.copy()
        T_pre[:3, 3] -= approach * cfg.pregrasp_offset_m
        T_start = T_pre.copy()
        T_start[2, 3] = max(T_pre[2, 3], cfg.carrier_inner_m[2] + 0.25)
        q_open = jaw_opening(width_m, gripper.stroke_m, cfg.opening_margin_m, cfg.min_opening_m) / 2
        pos, orn = pose_xyzw(T_start)
        c.resetBasePositionAndOrientation(self.hand, pos, orn)
        c.resetBaseVelocity(self.hand, [0, 0, 0], [0, 0, 0])
        for j in FINGERS:
            c.resetJointState(self.hand, j, q_open, 0.0)
            c.setJointMotorControl2(self.hand, j, pybullet.POSITION_CONTROL, targetPosition=q_open, force=gripper.force_peak_n)
        self._hand_target(T_start)
        start_pos = {b: np.array(c.getBasePositionAndOrientation(b)[0]) for b in self.objects}
        touched: set = set()
        watch = lambda: touched.update(self._hand_contacts())  # noqa: E731
        self._move(T_start, T_pre, 0.3, watch)
        T_stop = self._move(T_pre, T_world_hand, 0.4, watch, cfg.guard_force_n)
        reached = float(np.linalg.norm(self._link_position() - T_world_hand[:3, 3]))
        for j in FINGERS:
            c.setJointMotorControl2(self.hand, j, pybullet.VELOCITY_CONTROL, targetVelocity=-gripper.finger_speed_m_s, force=cfg.force_n)
        for _ in range(int(0.5 * cfg.hz)):
            c.stepSimulation()
        between = [b for b in self.objects if self._touching(0, b) and self._touching(1, b)]
        clutter_between = [b for b in self.clutter if self._touching(0, b) and self._touching(1, b)]
        opening_closed = self._opening_m()
        T_lift = T_stop.copy()
        T_lift[2, 3] += cfg.lift_m
        self._move(T_stop, T_lift, 0.8)
        for _ in range(int(0.25 * cfg.hz)):
            c.stepSimulation()
        held = self.held_bodies()
        held_clutter = self.held_bodies(self.clutter)
        self._park()
        moved = {
            b: float(np.linalg.norm(np.array(c.getBasePositionAndOrientation(b)[0][:2]) - p[:2]))
            for b, p in start_pos.items()
            if b not in held
        }
        outcome = GraspOutcome(
            success=bool(held),
            body=held[0] if held else None,
            touched_on_approach=tuple(sorted(int(b) for b in touched)),
            hit_carrier=bool({self.carrier, self.ground} & touched),
            hand_error_m=reached,
            between_fingers=tuple(int(b) for b in between),
            opening_closed_m=opening_closed,
            pushed_m=max(moved.values(), default=0.0),
            held_clutter=tuple(int(b) for b in held_clutter),
            clutter_between=tuple(int(b) for b in clutter_between),
        )
        if held:
            c.removeBody(held[0])
            del self.objects[held[0]]
        for b in held_clutter:
            c.removeBody(b)
            del self.clutter[b]
        self.settle(max_steps=240)
        return outcome

    def held_bodies(self, bodies=None) -> list:
        """Objects (or ``bodies``) that touch both finger pads with their centre of mass above the carrier's rim.

        Held however they hang: an object pinched off its centre that swings in the jaw still
        touches both pads, and a robot would carry it out of the carrier.
        """
        rim_z = self.config.carrier_inner_m[2]  # world frame, metres
        return [
            b
            for b in (self.objects if bodies is None else bodies)
            if self._touching(0, b) and self._touching(1, b) and self.client.getBasePositionAndOrientation(b)[0][2] > rim_z
        ]

    def _park(self):
        """Open the hand and move it out of the scene."""
        c = self.client
        for j in FINGERS:
            c.setJointMotorControl2(self.hand, j, pybullet.VELOCITY_CONTROL, targetVelocity=0.0, force=0.0)
            c.resetJointState(self.hand, j, self.config.gripper.stroke_m / 2, 0.0)
        T = make_transform(translation=[0, 0, 2.0])
        pos, orn = pose_xyzw(T)
        c.resetBasePositionAndOrientation(self.hand, pos, orn)
        self._hand_target(T)

"""The PyBullet view of a scene plan: the benchmark's world built from what the scene sampler drew.

:class:`PlanWorld` is a :class:`~.world.PickingWorld` (same hand, camera model, grasp
execution) whose carrier is the plan's :class:`CarrierSpec`: it collides as the thick
box proxies the Blender view settles against (``carrier_geometry.collision_boxes``:
inner floor and drafted inner walls exact, up to the rim) and is seen by the depth
camera as the plan's own carrier mesh (walls with their draft, floor, rim lip). The
held-out objects start at the plan's drop poses and PyBullet settles them, with the
plan's packaging pieces and inside distractors beside them (clutter.py: the plan's
meshes, masses and frictions; seen by the camera, pushed and grasped by the hand, never
scored: ``PickingWorld.clutter``).
:class:`SceneBins` draws one plan per round (plan_bins.py says how modes and objects map).

Frames: the benchmark's world ("pick"): z up, the carrier floor's top face at z = 0,
the carrier centred on the origin with its length along x; the plan's world ("scene"):
the carrier's outer bottom at z = 0. ``T_pick_scene`` (plan_bins.py) converts; the ground
the carrier stands on is the plane z_scene = 0. Units: metres, kilograms, seconds.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ...common.frames import transform_points
from ...common.seeding import derive_rng
from ...scene import carrier_geometry
from ...scene.carrier_geometry import CarrierSpec
from ...scene.config import SceneConfig
from ...scene.sampling import sample_plan
from ...scene.spawn import pack_release_poses
from ..bullet import pybullet
from .bodies import pose_xyzw
from .clutter import ClutterPhysics, create_clutter, distractor_meshes, is_clutter
from .objects import sample_objects
from .plan_bins import (
    CLUTTER_MODES,
    MODE_SPAWN,
    T_pick_scene,
    bench_scene_config,
    carrier_inner_m,
    fit_to_stroke,
    heldout_index,
    plan_camera_height,
    scene_objects,
    top_down_height,
)
from .world import PickingConfig, PickingWorld

GROUND_HALF_M = 2.0  # half size of the ground slab around the carrier


class PlanWorld(PickingWorld):
    """A picking world whose carrier is ``carrier`` (scene/carrier_geometry.py), in the benchmark's frame.

    ``proxy_m``: thickness of the collision boxes of floor and walls (the scene config's
    ``[physics] carrier_proxy_m``); ``config.carrier_inner_m`` should be
    :func:`plan_bins.carrier_inner_m` of the same carrier (the workspace crop and the rim height);
    ``clutter_physics``: how the plan's packaging and distractors collide and weigh.
    """

    def __init__(
        self,
        config: PickingConfig,
        urdf_dir: str | Path,
        carrier: CarrierSpec,
        proxy_m: float = 0.03,
        clutter_physics: ClutterPhysics | None = None,
    ):
        self.carrier_spec = carrier
        self.proxy_m = float(proxy_m) if proxy_m > 0 else 0.03
        self.clutter_physics = clutter_physics or ClutterPhysics()
        self.T_pick_scene = T_pick_scene(carrier)
        self.plan = None  # the ScenePlan the objects came from (set by SceneBins.build_world)
        self.vertices: dict = {}  # body id -> (N, 3) mesh in the body frame (m)
        super().__init__(config, urdf_dir)

    def _build_carrier(self):
        """Floor and drafted walls as static boxes (collision), the plan's carrier mesh (what the camera sees), the ground."""
        c, spec = self.client, self.carrier_spec
        boxes = [(size, self.T_pick_scene @ T_scene_box) for size, T_scene_box in carrier_geometry.collision_boxes(spec, self.proxy_m)]
        poses = [pose_xyzw(T) for _, T in boxes]
        shapes = c.createCollisionShapeArray(
            shapeTypes=[pybullet.GEOM_BOX] * len(boxes),
            halfExtents=[(np.asarray(s) / 2).tolist() for s, _ in boxes],
            collisionFramePositions=[p for p, _ in poses],
            collisionFrameOrientations=[q for _, q in poses],
        )
        vertices, faces = carrier_geometry.carrier_mesh(spec)
        vertices_pick = transform_points(self.T_pick_scene, vertices)
        visual = c.createVisualShape(
            pybullet.GEOM_MESH,
            vertices=vertices_pick.tolist(),
            indices=np.asarray(faces).reshape(-1).tolist(),
            rgbaColor=[*spec.color, 1.0],
        )
        self.carrier = c.createMultiBody(baseMass=0, baseCollisionShapeIndex=shapes, baseVisualShapeIndex=visual)
        c.changeDynamics(self.carrier, -1, lateralFriction=self.config.lateral_friction)
        ground_top_z = float(self.T_pick_scene[2, 3])  # the plane z_scene = 0 in the pick frame
        half = [GROUND_HALF_M, GROUND_HALF_M, 0.05]
        self.ground = c.createMultiBody(
            baseMass=0,
            baseCollisionShapeIndex=c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half),
            baseVisualShapeIndex=c.createVisualShape(pybullet.GEOM_BOX, halfExtents=half),
            basePosition=[0.0, 0.0, ground_top_z - 0.05],
        )

    def _load_scaled(self, spec, position, orientation) -> int:
        """A held-out URDF at its fitted ``spec.scale``; mass properties as the classic world sets them (a solid box of
        its bounding box at the load orientation; random_urdfs' own inertias are not realistic)."""
        c = self.client
        body = c.loadURDF(spec.urdf, basePosition=position, baseOrientation=orientation, globalScaling=float(spec.scale))
        lo, hi = (np.array(v) for v in c.getAABB(body))
        self.set_mass_properties(body, spec.mass_kg, hi - lo)
        self.objects[body] = spec
        return body

    def load_plan(self, plan, specs: list) -> list:
        """Create the plan's bodies at its drop poses, in plan order, without stepping; returns the objects' body ids.

        Held-out object ``k`` (``specs[k]``, as :func:`plan_bins.fit_to_stroke` returned them) stands
        in for the plan instance ``heldout_<k>``; packaging and distractors become clutter
        (``self.clutter[body]`` = the instance). ``self.vertices[body]``: the object's mesh in its body
        frame (m), as the sampler laid it out.
        """
        self.clear_objects()
        self.vertices = {}
        bodies = []
        for inst in plan.instances:
            T_pick_obj = self.T_pick_scene @ inst.T_world_drop  # the drop pose in the scene frame
            if is_clutter(inst):
                self.clutter[create_clutter(self.client, inst, T_pick_obj, self.clutter_physics)] = inst
                continue
            if inst.category != "object":
                continue
            spec = specs[heldout_index(inst.object_id)]
            position, orientation = pose_xyzw(T_pick_obj)
            if spec.urdf:
                body = self._load_scaled(spec, position, orientation)
            else:
                body = self._create(spec, position, orientation)
            self.vertices[body] = inst.vertices
            bodies.append(body)
        return bodies

    def fill_plan(self, plan, specs: list) -> list:
        """:meth:`load_plan`, settle, and drop the objects that ended outside; returns the objects' body ids in plan order
        (clutter that ended outside stays where it lies)."""
        bodies = self.load_plan(plan, specs)
        self.settle()
        self.remove_outside()
        return bodies

    def poses_scene(self) -> dict:
        """``{body: T_scene_obj}`` of the objects now (4x4, metres), in the plan's frame."""
        T_scene_pick = np.linalg.inv(self.T_pick_scene)
        out = {}
        for body in self.objects:
            position, quaternion = self.client.getBasePositionAndOrientation(body)
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = Rotation.from_quat(quaternion).as_matrix(), position
            out[body] = T_scene_pick @ T
        return out


@dataclass(frozen=True)
class SceneBins:
    """Bins drawn by the scene sampler from ``scene_config`` (e.g. the training dataset's config.toml).

    ``source`` says where the config came from (recorded in results.json); ``fit_width_m``
    the stroke fit of the held-out URDFs; ``clutter`` (:data:`plan_bins.CLUTTER_MODES`): "plan"
    builds the config's packaging and inside distractors, "none" leaves them out.
    """

    scene_config: SceneConfig
    source: str = "preset shallow"
    fit_width_m: float = 0.065
    clutter: str = "plan"

    def __post_init__(self):
        if self.clutter not in CLUTTER_MODES:
            raise ValueError(f"clutter {self.clutter!r}: use one of {', '.join(CLUTTER_MODES)}")

    def plan(self, mode: str, round_index: int, seed: int, objects_per_round: int, config: PickingConfig):
        """(plan, held-out specs as loaded, the round's PickingConfig): depends only on (seed, mode, round_index) and the configs.

        The stream is the classic world's (``derive_rng(seed, "picking", mode, round)``): the
        same held-out objects are drawn first, then the plan; the packed release poses use a
        stream of their own, as the generator's do.
        """
        scene_rng = derive_rng(seed, "picking", mode, round_index)
        specs = sample_objects(objects_per_round, scene_rng)
        objects = scene_objects(specs)
        cfg = bench_scene_config(self.scene_config, mode, len(objects), config.gripper.palm_size_m[1], self.clutter)
        plan = sample_plan(cfg, objects, scene_rng, distractor_meshes=distractor_meshes(cfg.distractors))
        specs = fit_to_stroke(plan, specs, self.fit_width_m)
        if cfg.physics.spawn == "packed":
            pack_release_poses(
                plan.instances,
                plan.carrier,
                derive_rng(seed, "picking", mode, round_index, "spawn"),
                cfg.physics.spawn_gap_m,
                box_kinds=ClutterPhysics.from_scene_config(cfg).box_kinds(),
                box_padding=cfg.physics.box_padding,
            )
        height = top_down_height(plan.carrier, plan_camera_height(plan), config.K, config.width, config.height)
        round_config = dataclasses.replace(
            config, carrier_inner_m=carrier_inner_m(plan.carrier), wall_m=plan.carrier.wall, camera_height_m=height
        )
        return plan, specs, round_config

    def build_world(self, config: PickingConfig, urdf_dir, mode: str, round_index: int, seed: int, objects_per_round: int) -> PlanWorld:
        """A filled, settled world for one round (the caller closes it)."""
        plan, specs, round_config = self.plan(mode, round_index, seed, objects_per_round, config)
        physics = ClutterPhysics.from_scene_config(self.scene_config)
        world = PlanWorld(round_config, urdf_dir, plan.carrier, self.scene_config.physics.carrier_proxy_m, physics)
        try:
            world.fill_plan(plan, specs)
        except Exception:
            world.close()
            raise
        world.plan = plan
        return world

    def describe(self) -> dict:
        """What results.json records about these bins."""
        plan = self.clutter == "plan"
        return {
            "source": self.source,
            "modes": {m: {"spawn": s, "orientation": o} for m, (s, o) in MODE_SPAWN.items()},
            "clutter": self.clutter,
            "packaging": "the config's [packaging], not scored" if plan else "none",
            "distractors": "the config's inside the carrier, not scored; none around it" if plan else "none",
            "camera": "straight down over the carrier centre at the plan's height, raised until the rim is in view",
        }

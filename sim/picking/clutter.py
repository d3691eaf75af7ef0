"""The plan's clutter as PyBullet bodies: packaging pieces and the distractors inside the carrier (not scored).

Each item is built from the plan's own mesh (``InstanceSpec.vertices``, metres, instance
frame) at the pose the caller gives (the plan's drop pose in the benchmark's frame), and
collides as the Blender view settles it (addon/bl_physics.py): per kind the shape of
``[physics] flips_collision_shape`` / ``crumpled_collision_shape``, else ``[objects]
collision_shape``. "BOX" is the mesh's bounding box grown by ``[physics] box_padding``
about the instance origin; "CONVEX_HULL" and "MESH" are the mesh's convex hull (PyBullet
collides a dynamic mesh as its hull). A static item (``dynamic`` false) collides as its
exact triangle mesh. Mass is the plan's, at least ``[physics] min_mass_kg`` (as Blender
simulates it); friction and restitution are the plan's. The depth camera sees the plan's
mesh in its base colour.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..bullet import pybullet
from .bodies import pose_xyzw

CLUTTER_CATEGORIES = ("packaging", "distractor")


@dataclass(frozen=True)
class ClutterPhysics:
    """How clutter collides and weighs (the scene config's [physics] and [objects] collision_shape)."""

    kind_shapes: tuple = (("flips", "BOX"), ("crumpled", "CONVEX_HULL"))  # (instance kind, collision shape)
    shape: str = "CONVEX_HULL"  # every other kind (distractors)
    box_padding: float = 0.03  # BOX: the bounding box grown by this fraction
    min_mass_kg: float = 0.005

    @classmethod
    def from_scene_config(cls, config) -> ClutterPhysics:
        """The values of a :class:`~bingrasp.scene.config.SceneConfig`."""
        p = config.physics
        return cls(
            kind_shapes=(("flips", p.flips_collision_shape), ("crumpled", p.crumpled_collision_shape)),
            shape=config.objects.collision_shape,
            box_padding=float(p.box_padding),
            min_mass_kg=float(p.min_mass_kg),
        )

    def shape_of(self, kind: str) -> str:
        """The collision shape of an instance kind: "BOX", "CONVEX_HULL" or "MESH"."""
        return dict(self.kind_shapes).get(kind, self.shape)

    def box_kinds(self) -> tuple:
        """Kinds that collide as their box (scene/spawn.py packs their grown box, not just their vertices)."""
        return tuple(kind for kind, shape in self.kind_shapes if shape == "BOX")


def is_clutter(inst) -> bool:
    """A plan instance the benchmark builds but does not score: packaging or a distractor."""
    return inst.category in CLUTTER_CATEGORIES


def _collision_shape(c, inst, physics: ClutterPhysics) -> int:
    vertices = np.asarray(inst.vertices, dtype=float)
    if not inst.dynamic:
        indices = np.asarray(inst.faces, dtype=np.int64).reshape(-1).tolist()
        return c.createCollisionShape(
            pybullet.GEOM_MESH, vertices=vertices.tolist(), indices=indices, flags=pybullet.GEOM_FORCE_CONCAVE_TRIMESH
        )
    shape = physics.shape_of(inst.kind)
    if shape == "BOX":
        scale = 1.0 + physics.box_padding
        lo, hi = vertices.min(axis=0) * scale, vertices.max(axis=0) * scale
        return c.createCollisionShape(
            pybullet.GEOM_BOX, halfExtents=((hi - lo) / 2).tolist(), collisionFramePosition=((hi + lo) / 2).tolist()
        )
    if shape in ("CONVEX_HULL", "MESH"):
        return c.createCollisionShape(pybullet.GEOM_MESH, vertices=vertices.tolist())
    raise ValueError(f"clutter {inst.kind!r}: collision shape {shape!r}; use BOX, CONVEX_HULL or MESH")


def create_clutter(c, inst, T_pick_inst: np.ndarray, physics: ClutterPhysics) -> int:
    """The body id of plan instance ``inst`` (packaging or distractor) at ``T_pick_inst`` (4x4, benchmark frame, m)."""
    if not is_clutter(inst):
        raise ValueError(f"instance {inst.instance_id} ({inst.category}): only packaging and distractors are clutter")
    color = [*(float(x) for x in inst.material.get("base_color", (0.7, 0.7, 0.7))[:3]), 1.0]
    visual = c.createVisualShape(
        pybullet.GEOM_MESH,
        vertices=np.asarray(inst.vertices, dtype=float).tolist(),
        indices=np.asarray(inst.faces, dtype=np.int64).reshape(-1).tolist(),
        rgbaColor=color,
    )
    position, orientation = pose_xyzw(np.asarray(T_pick_inst, dtype=float))
    body = c.createMultiBody(
        baseMass=max(float(inst.mass_kg), physics.min_mass_kg) if inst.dynamic else 0.0,
        baseCollisionShapeIndex=_collision_shape(c, inst, physics),
        baseVisualShapeIndex=visual,
        basePosition=position,
        baseOrientation=orientation,
    )
    c.changeDynamics(body, -1, lateralFriction=float(inst.friction), restitution=float(inst.restitution), spinningFriction=0.001)
    return body


def distractor_meshes(distractors) -> list:
    """(name, vertices in m, faces) of ``[distractors] mesh_folder`` when the config draws from one, else [] (sampling.sample_plan)."""
    if distractors.source != "mesh_folder" or not distractors.enabled:
        return []
    import trimesh

    from ...scene import surroundings

    def read(path: Path):
        mesh = trimesh.load(str(path), force="mesh", process=False)
        return np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=np.int64)

    return surroundings.load_mesh_folder(distractors.mesh_folder, distractors.mesh_scale_to_m, read)

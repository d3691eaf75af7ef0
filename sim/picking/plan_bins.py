"""The benchmark's bins drawn by the scene sampler (numpy; sim/urdf_mesh.py reads the URDFs; the PyBullet view is plan_view.py).

The benchmark keeps its held-out objects (objects.py) and its two modes; what the
sampler draws is the rest of the bin: the carrier (footprint, height, walls, floor,
draft, rim), the layout of the objects in it and the camera height. The held-out
objects are fed to the sampler as its object set (one :class:`SceneObject` per
held-out object, exactly one instance of each), so the sampler lays out the real
sizes. The modes map onto the sampler's own spawn options:

- "pile": ``[physics] spawn = "above_rim"`` with ``[objects] orientation = "random"``:
  released at random orientations above the opening, where they fall onto each other;
- "packed": ``[physics] spawn = "packed"`` with ``[objects] orientation = "upright"``:
  standing in their own upright frame at a random yaw, each placed at the lowest free
  spot a few millimetres above the floor or what is already there (scene/spawn.py).

Clutter (:data:`CLUTTER_MODES`): "plan" keeps the config's packaging material and the
distractors inside the carrier, so the bins hold what the network learned from; they are
built in PyBullet from the plan's meshes and poses (clutter.py), are not scored (a round
ends when the held-out objects are gone) and a grasp that carries one out is a failure.
"none" sets their counts to zero (the bins before clutter came in). The distractors
around the carrier are always left out: the benchmark works inside the carrier.

Frames: the sampler's world ("scene": z up, the carrier's outer bottom at z = 0) and the
benchmark's world ("pick": z up, the carrier floor's top face at z = 0) differ only by
the floor thickness; :func:`T_pick_scene` is the one place that converts.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ...common.frames import invert, make_transform, project_points, transform_points
from ...scene import shapes
from ...scene.carrier_geometry import CarrierSpec
from ...scene.config import SceneConfig, load_config
from ...scene.library import FIRST_OBJECT_CLASS, SceneObject
from .objects import ObjectSpec

# benchmark mode -> (the sampler's [physics] spawn, its [objects] orientation)
MODE_SPAWN = {"pile": ("above_rim", "random"), "packed": ("packed", "upright")}
CLUTTER_MODES = ("plan", "none")  # the plan's packaging and inside distractors, or none (the bins before clutter came in)
DEFAULT_SCENE_PRESET = "shallow"  # what the demo renders for training: Euro containers 100-160 mm high


def T_pick_scene(carrier: CarrierSpec) -> np.ndarray:
    """Pose of the sampler's world frame in the benchmark's world frame (m): the floor top moves to z = 0."""
    return make_transform(translation=(0.0, 0.0, -carrier.floor_z))


def load_scene_config(path: str | Path | None = None, scene_preset: str | None = DEFAULT_SCENE_PRESET) -> SceneConfig:
    """The config the bins are drawn from: a resolved TOML (e.g. a dataset's config.toml) or a scene preset."""
    return load_config(path) if path else load_config(scene_preset=scene_preset)


PALM_ROOM = 1.5  # a carrier's shorter side must be this many palm lengths for a top-down hand to reach past objects at the walls


def hand_footprints(footprints_m, palm_length_m: float) -> tuple:
    """The carrier footprints (outer length x width, m) whose shorter side gives a top-down palm of ``palm_length_m`` room
    (:data:`PALM_ROOM` palm lengths); the largest footprint when none does."""
    fits = tuple(f for f in footprints_m if min(f) >= PALM_ROOM * palm_length_m)
    return fits or (max(footprints_m, key=lambda f: f[0] * f[1]),)


def bench_scene_config(base: SceneConfig, mode: str, count: int, palm_length_m: float = 0.204, clutter: str = "plan") -> SceneConfig:
    """``base`` with exactly ``count`` objects (one per held-out object), the spawn of ``mode``, the packaging and inside
    distractors of ``base`` (``clutter`` "plan") or none ("none"), never the distractors around the carrier, and only the
    carriers a top-down Panda palm (``palm_length_m``) can work in (:func:`hand_footprints`)."""
    if mode not in MODE_SPAWN:
        raise ValueError(f"mode {mode!r}: use one of {', '.join(MODE_SPAWN)}")
    if clutter not in CLUTTER_MODES:
        raise ValueError(f"clutter {clutter!r}: use one of {', '.join(CLUTTER_MODES)}")
    if base.carrier.source != "procedural":
        raise ValueError("scene bins: only the procedural carrier is built in PyBullet ([carrier] source = 'procedural')")
    spawn, orientation = MODE_SPAWN[mode]
    inside = base.distractors.inside_count if clutter == "plan" else (0, 0)
    changes = {
        "objects": dataclasses.replace(
            base.objects, object_ids=(), count_per_object=(1, 1), counts={}, total_count=(count, count), orientation=orientation
        ),
        "physics": dataclasses.replace(base.physics, spawn=spawn),
        "distractors": dataclasses.replace(base.distractors, inside_count=inside, outside_count=(0, 0)),
    }
    if clutter == "none":
        changes["packaging"] = dataclasses.replace(base.packaging, flips_count=(0, 0), crumpled_count=(0, 0))
    carrier = dataclasses.replace(base.carrier, footprints_m=hand_footprints(base.carrier.footprints_m, palm_length_m))
    if hasattr(carrier, "tray_probability"):  # the benchmark's bins are always carriers, never the training scenes' low trays
        carrier = dataclasses.replace(carrier, tray_probability=0.0)
    changes["carrier"] = carrier
    return dataclasses.replace(base, **changes)


BULLET_HULL_MARGIN_M = 0.003  # PyBullet's bounding box of a URDF mesh's convex hull: its local box grown by this, then turned


def object_mesh(spec: ObjectSpec) -> tuple[np.ndarray, np.ndarray]:
    """A held-out object's mesh in metres, in its body frame: a URDF's collision geometry at global scale 1 (its
    ``<mesh scale>`` and ``<origin>`` applied; sim/urdf_mesh.py), or the primitive."""
    if spec.urdf:
        from ..urdf_mesh import load_urdf_mesh  # the one URDF reader (trimesh); its collision geometry, as PyBullet loads it

        mesh = load_urdf_mesh(spec.urdf, geometry=("collision",))
        return np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=np.int64)
    if spec.primitive == "box":
        return shapes.box(spec.size_m)
    if spec.primitive == "cylinder":
        radius, height = spec.size_m
        return shapes.cylinder(radius, height)
    raise ValueError(f"object {spec.name}: needs a urdf or a primitive ('box' or 'cylinder')")


def scene_objects(specs: list) -> list:
    """The held-out objects as the sampler's object set: object id ``heldout_<k>`` is ``specs[k]`` (URDFs at scale 1)."""
    objects = []
    for k, spec in enumerate(specs):
        vertices, faces = object_mesh(spec)
        objects.append(
            SceneObject(
                object_id=f"heldout_{k}",
                name=spec.name,
                class_id=FIRST_OBJECT_CLASS + k,
                vertices=vertices,
                faces=faces,
                grasps=None,
                mesh_sha256="",
                gripper={},
            )
        )
    return objects


def classic_fit_scale(vertices: np.ndarray, R_pick_obj: np.ndarray, fit_width_m: float) -> float:
    """The classic world's stroke fit of a URDF (world.py ``_create``): loaded at rotation ``R_pick_obj``, an object whose
    bounding box (PyBullet's: the local box grown by the hull margin, turned) is wider than ``fit_width_m`` along both x
    and y is scaled so the smaller of the two is 90 % of ``fit_width_m``."""
    lo, hi = vertices.min(axis=0) - BULLET_HULL_MARGIN_M, vertices.max(axis=0) + BULLET_HULL_MARGIN_M
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]) @ np.asarray(R_pick_obj).T
    extent = corners.max(axis=0) - corners.min(axis=0)
    narrow = float(min(extent[0], extent[1]))
    return 0.9 * fit_width_m / narrow if narrow > fit_width_m else 1.0


def fit_to_stroke(plan, specs: list, fit_width_m: float) -> list:
    """Scale the plan's held-out URDF instances as the classic world does, at their drop orientation; returns the specs to load.

    The instance's ``vertices`` are replaced by the scaled mesh (so a packed layout drawn afterwards
    packs the real sizes) and its spec gets the ``scale`` to load the URDF with; primitives keep their
    size. The drop rotation is the same in both frames (``T_pick_scene`` only translates).
    """
    specs = list(specs)
    for inst in plan.instances:
        if inst.category != "object":
            continue
        k = heldout_index(inst.object_id)
        if specs[k].urdf:
            scale = classic_fit_scale(inst.vertices, inst.T_world_obj[:3, :3], fit_width_m)
            inst.vertices = inst.vertices * scale
            specs[k] = dataclasses.replace(specs[k], scale=scale)
    return specs


def heldout_index(object_id: str) -> int:
    """Which held-out object a plan instance is (inverse of the ids of :func:`scene_objects`)."""
    return int(object_id.rsplit("_", 1)[1])


def carrier_inner_m(carrier: CarrierSpec) -> tuple:
    """The benchmark's (length, width, height) of the inside: the floor's inner size (the draft widens it upwards) and rim above floor (m)."""
    length, width = 2 * carrier.inner_half(carrier.floor_z)
    return (float(length), float(width), float(carrier.rim_z - carrier.floor_z))


def top_down_height(
    carrier: CarrierSpec, start_height_m: float, K: np.ndarray, width: int, height: int, margin_px: int = 4, max_steps: int = 60
) -> float:
    """Height above the carrier floor (m) of a straight-down camera over the carrier centre that sees the whole outer rim.

    Starts at ``start_height_m`` (the plan's camera height) and rises by 5 % steps, as the
    sampler fits its cameras, until the rim's corners project ``margin_px`` inside the image.
    """
    corners_pick = np.array(
        [[sx * carrier.length / 2, sy * carrier.width / 2, carrier.rim_z - carrier.floor_z] for sx in (-1, 1) for sy in (-1, 1)]
    )
    h = max(float(start_height_m), carrier.rim_z - carrier.floor_z + 0.05)
    for _ in range(max_steps):
        T_pick_cam = make_transform(np.diag([1.0, -1.0, -1.0]), [0.0, 0.0, h])
        uv = project_points(K, transform_points(invert(T_pick_cam), corners_pick))
        if np.all((uv[:, 0] >= margin_px) & (uv[:, 0] <= width - margin_px) & (uv[:, 1] >= margin_px) & (uv[:, 1] <= height - margin_px)):
            break
        h *= 1.05
    return h


def plan_camera_height(plan) -> float:
    """The plan's camera height above the carrier floor (m), vertically (from its pose, which every plan has)."""
    return float(plan.camera.T_world_cam[2, 3] - plan.carrier.floor_z)

"""What stands around and among the targets (no bpy): the table, and distractors (unknown objects without grasp labels).

World frame (carrier_geometry): z up, the carrier's outer bottom at z = 0 centred on the
origin. The table top is the plane z = 0 (the carrier stands on it), the room floor lies
``table.height`` below; without a table the floor is at z = 0. Distractors are
``InstanceSpec`` of category ``"distractor"``: inside ones are dynamic and dropped with
the targets; outside ones are static, stand on the table (their lowest point at z = 0,
turned about z only) and keep clear of the carrier's outer footprint and of each other.
Every function takes an explicit ``numpy.random.Generator``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import carrier_geometry, shapes
from .carrier_geometry import CarrierSpec
from .config import DistractorsConfig, TableConfig
from .plan import InstanceSpec

GROUND_SIZE_M = 8.0
CLEARANCE_M = 0.005  # free space kept between outside distractors' footprints
PLACEMENT_TRIES = 40


@dataclass(frozen=True)
class TableSpec:
    """A sampled table: top ``length`` x ``width`` (m) centred at ``centre_xy`` (world), top at z = 0, ``height`` above the floor."""

    length: float
    width: float
    thickness: float
    height: float
    centre_xy: tuple
    color: tuple
    roughness: float

    def bounds_xy(self) -> tuple[np.ndarray, np.ndarray]:
        c = np.asarray(self.centre_xy, dtype=float)
        half = np.array([self.length, self.width]) / 2
        return c - half, c + half

    def to_dict(self) -> dict:
        return {
            "enabled": True,
            "length_m": self.length,
            "width_m": self.width,
            "thickness_m": self.thickness,
            "height_m": self.height,
            "centre_xy_m": [float(x) for x in self.centre_xy],
            "color": list(self.color),
            "roughness": self.roughness,
        }


def sample_table(cfg: TableConfig, carrier: CarrierSpec, rng: np.random.Generator) -> TableSpec | None:
    """A table under ``carrier`` (None when ``[table] enabled`` is off); the carrier stays on the top, offset within its room."""
    if not cfg.enabled:
        return None
    length, width = (float(x) for x in cfg.size_m[rng.integers(len(cfg.size_m))])
    length, width = max(length, carrier.length + 0.02), max(width, carrier.width + 0.02)
    room = np.maximum(np.array([length - carrier.length, width - carrier.width]) / 2 - 0.01, 0.0) * cfg.offset_fraction
    centre = rng.uniform(-room, room)
    base = np.asarray(cfg.colors[rng.integers(len(cfg.colors))], dtype=float) * rng.uniform(0.9, 1.1)
    color = tuple(float(c) for c in np.clip(base, 0.0, 1.0))
    return TableSpec(
        length,
        width,
        float(cfg.thickness_m),
        float(rng.uniform(*cfg.height_m)),
        (float(centre[0]), float(centre[1])),
        color,
        float(rng.uniform(*cfg.roughness)),
    )


def ground_parts(table: TableSpec | None) -> list[tuple[np.ndarray, np.ndarray]]:
    """Meshes of what the scene stands on: [floor] or [floor, table slab]; the floor is a square facing up."""
    h = GROUND_SIZE_M / 2
    z = 0.0 if table is None else -table.height
    floor = (np.array([[-h, -h, z], [h, -h, z], [h, h, z], [-h, h, z]]), np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64))
    if table is None:
        return [floor]
    v, f = shapes.box((table.length, table.width, table.thickness))
    v = v + np.array([table.centre_xy[0], table.centre_xy[1], -table.thickness / 2])
    return [floor, (v, f)]


def ground_mesh(table: TableSpec | None) -> tuple[np.ndarray, np.ndarray]:
    """The floor and table as one mesh (instance id 0 of the ray caster: background in the masks)."""
    verts, faces, n = [], [], 0
    for v, f in ground_parts(table):
        verts.append(v)
        faces.append(f + n)
        n += len(v)
    return np.vstack(verts), np.vstack(faces)


def distractor_shape(shape: str, size: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A generated distractor mesh (metres, bounding box centred on the origin, z up) whose largest extent is about ``size``."""
    a, b = rng.uniform(0.4, 1.0, size=2)
    if shape == "wedge":
        v, f = shapes.wedge(size, size * a, size * b * 0.6)
    elif shape == "hex_prism":
        v, f = (
            shapes.cylinder(size * 0.5 * a, size, segments=6) if rng.random() < 0.5 else shapes.cylinder(size * 0.5, size * a, segments=6)
        )
    elif shape == "frustum":
        v, f = shapes.frustum(size * 0.5 * a, size * 0.5 * a * rng.uniform(0.2, 0.7), size * b)
    elif shape == "l_bracket":
        v, f = shapes.l_bracket(size, size * a, size * b * 0.5, size * 0.15)
    elif shape == "carton":
        v, f = shapes.box((size, size * a, size * b))
    elif shape == "can":
        v, f = shapes.cylinder(size * 0.5 * a, size * b, segments=32)
    elif shape == "bin":
        spec = CarrierSpec("procedural", size, size * max(a, 0.6), size * b * 0.6, 0.003, 0.003, 0.02, 0.006, 0.006, (0, 0, 0), 0.5)
        v, f = carrier_geometry.carrier_mesh(spec)
    else:
        raise ValueError(f"[distractors] unknown shape {shape!r}")
    return shapes.centred(v, f)


def load_mesh_folder(folder, scale_to_m: float, reader) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(name, vertices in metres centred on their box, faces) of every mesh file in ``folder`` (sorted); ``reader(path)``."""
    from ..common.config_fields import ConfigError

    root = Path(folder).expanduser()
    files = sorted(p for p in root.glob("*") if p.suffix.lower() in (".obj", ".stl", ".ply")) if root.is_dir() else []
    if not files:
        raise ConfigError(
            f"[distractors] mesh_folder: {root} holds no OBJ, STL or PLY mesh; give a folder of meshes or use source = 'generated'"
        )
    out = []
    for path in files:
        v, f = reader(path)
        v, f = shapes.centred(np.asarray(v, dtype=float) * scale_to_m, f)
        out.append((path.stem, v, f))
    return out


def _material(cfg: DistractorsConfig, rng, name: str) -> dict:
    base = np.asarray(cfg.colors[rng.integers(len(cfg.colors))], dtype=float) * rng.uniform(*cfg.value_jitter)
    return {
        "name": name,
        "base_color": tuple(float(c) for c in np.clip(base, 0.0, 1.0)),
        "roughness": float(rng.uniform(*cfg.roughness)),
        "metallic": 0.0,
    }


def make_distractors(cfg: DistractorsConfig, class_id: int, rng: np.random.Generator, placement: str, meshes=()) -> list[InstanceSpec]:
    """Unplaced distractor instances (``placement`` "inside" or "outside"); ``meshes``: (name, verts, faces) of a mesh folder."""
    lo, hi = cfg.inside_count if placement == "inside" else cfg.outside_count
    count = int(rng.integers(lo, hi + 1))
    kinds = cfg.inside_shapes if placement == "inside" else cfg.outside_shapes
    size_range = cfg.size_m if placement == "inside" else cfg.outside_size_m
    out = []
    for _ in range(count):
        if cfg.source == "mesh_folder":
            name, v, f = meshes[rng.integers(len(meshes))]
            kind = f"distractor_{name}"
        else:
            shape = kinds[rng.integers(len(kinds))]
            v, f = distractor_shape(shape, float(rng.uniform(*size_range)), rng)
            kind = f"distractor_{shape}"
        volume = abs(shapes.signed_volume(v, f)) or float(np.prod(v.max(axis=0) - v.min(axis=0)))
        out.append(
            InstanceSpec(
                instance_id=0,
                category="distractor",
                kind=kind,
                object_id=None,
                class_id=int(class_id),
                vertices=v,
                faces=f,
                T_world_drop=np.eye(4),
                mass_kg=float(rng.uniform(*cfg.density_kg_m3) * volume),
                friction=float(rng.uniform(0.4, 0.8)),
                restitution=0.05,
                material=_material(cfg, rng, kind),
                dynamic=placement == "inside",
            )
        )
    return out


def footprint(inst: InstanceSpec) -> tuple[np.ndarray, np.ndarray]:
    """World xy bounding box (lo, hi) of an instance's posed vertices."""
    w = inst.world_vertices()
    return w[:, :2].min(axis=0), w[:, :2].max(axis=0)


def boxes_apart(a, b, clearance: float = 0.0) -> bool:
    """Are the xy boxes ``a`` and ``b`` ((lo, hi) each) at least ``clearance`` apart along x or y?"""
    return bool(np.any(a[0] >= b[1] + clearance) or np.any(b[0] >= a[1] + clearance))


def carrier_box(carrier: CarrierSpec) -> tuple[np.ndarray, np.ndarray]:
    half = np.array([carrier.length, carrier.width]) / 2
    return -half, half


def place_outside(bodies: list, carrier: CarrierSpec, table: TableSpec | None, gap_m, rng: np.random.Generator) -> list:
    """Stand ``bodies`` on the table around the carrier (turned about z, lowest point at z = 0); returns those that found room.

    Each body sits beside one side of the carrier (sides drawn by length) with a free gap drawn
    from ``gap_m``; it must lie on the table and keep ``CLEARANCE_M`` from the bodies placed before.
    """
    placed, boxes = [], []
    c_lo, c_hi = carrier_box(carrier)
    t_lo, t_hi = table.bounds_xy() if table is not None else (np.full(2, -GROUND_SIZE_M / 2), np.full(2, GROUND_SIZE_M / 2))
    side_weights = np.array([carrier.width, carrier.width, carrier.length, carrier.length])
    for body in bodies:
        for _ in range(PLACEMENT_TRIES):
            angle = rng.uniform(0, 2 * np.pi)
            c, s = np.cos(angle), np.sin(angle)
            R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            v = body.vertices @ R.T
            lo, hi = v.min(axis=0), v.max(axis=0)
            ext, mid = (hi - lo)[:2] / 2, (hi + lo)[:2] / 2
            side = int(rng.choice(4, p=side_weights / side_weights.sum()))
            gap = float(rng.uniform(*gap_m))
            axis, sign = side // 2, (1.0 if side % 2 == 0 else -1.0)
            centre = np.zeros(2)
            centre[axis] = sign * (c_hi[axis] + gap + ext[axis])
            other = 1 - axis
            centre[other] = rng.uniform(c_lo[other] - ext[other], c_hi[other] + ext[other])
            box = (centre - ext, centre + ext)
            if np.any(box[0] < t_lo) or np.any(box[1] > t_hi):
                continue
            if not boxes_apart(box, (c_lo, c_hi), min(gap, gap_m[0]) - 1e-9) or not all(boxes_apart(box, b, CLEARANCE_M) for b in boxes):
                continue
            T = np.eye(4)
            T[:3, :3] = R
            T[:3, 3] = (centre[0] - mid[0], centre[1] - mid[1], -lo[2])
            body.T_world_drop = T
            placed.append(body)
            boxes.append(box)
            break
    return placed


def outside_violations(carrier: CarrierSpec, table: TableSpec | None, instances: list, tolerance_m: float = 0.002) -> list[str]:
    """Broken placement rules of static distractors: resting on the table top, on the table, clear of the carrier and of each other."""
    broken = []
    static = [i for i in instances if i.category == "distractor" and not i.dynamic]
    boxes = {}
    for inst in static:
        w = inst.world_vertices()
        box = (w[:, :2].min(axis=0), w[:, :2].max(axis=0))
        boxes[inst.instance_id] = box
        if abs(float(w[:, 2].min())) > tolerance_m:
            broken.append(
                f"instance {inst.instance_id} ({inst.kind}) does not rest on the table top (lowest point {w[:, 2].min() * 1000:.1f} mm)"
            )
        if not boxes_apart(box, carrier_box(carrier), -tolerance_m):
            broken.append(f"instance {inst.instance_id} ({inst.kind}) overlaps the carrier's footprint")
        if table is not None:
            t_lo, t_hi = table.bounds_xy()
            if np.any(box[0] < t_lo - tolerance_m) or np.any(box[1] > t_hi + tolerance_m):
                broken.append(f"instance {inst.instance_id} ({inst.kind}) stands beyond the table's edge")
    ids = sorted(boxes)
    for k, a in enumerate(ids):
        for b in ids[k + 1 :]:
            if not boxes_apart(boxes[a], boxes[b], -tolerance_m):
                broken.append(f"instances {a} and {b} (outside distractors) overlap")
    return broken


def ground_distances(table: TableSpec | None, origin, dirs) -> np.ndarray:
    """Distance along each ray (origin (3,), unit dirs (N, 3), world) to the floor or the table slab; inf where it misses both.

    The analytic counterpart of :func:`ground_mesh` (same faces), so pixels that see only the
    ground need no ray cast.
    """
    o = np.asarray(origin, dtype=float)
    d = np.asarray(dirs, dtype=float).reshape(-1, 3)
    h = GROUND_SIZE_M / 2
    z_floor = 0.0 if table is None else -table.height
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(d[:, 2] < 0, (z_floor - o[2]) / d[:, 2], np.inf)
        p = o + d * np.where(np.isfinite(t), t, 0.0)[:, None]
        best = np.where(np.isfinite(t) & (t > 0) & np.all(np.abs(p[:, :2]) <= h, axis=1), t, np.inf)
        if table is None:
            return best
        lo_xy, hi_xy = table.bounds_xy()
        lo, hi = np.array([*lo_xy, -table.thickness]), np.array([*hi_xy, 0.0])
        safe = np.where(np.abs(d) < 1e-12, 1e-12, d)
        t1, t2 = (lo - o) / safe, (hi - o) / safe
        t_near, t_far = np.minimum(t1, t2).max(axis=1), np.maximum(t1, t2).min(axis=1)
        box = np.where((t_far >= t_near) & (t_near > 0), t_near, np.inf)
    return np.minimum(best, box)

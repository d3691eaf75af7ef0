"""Procedural objects: hundreds of distinct, watertight shapes a bin meets, sized for the Panda hand.

Families (each drawn with its own proportions): boxes of many aspect ratios, blister packs (a
flat card with a dome), bottles (a revolved profile with shoulder and neck), cans, tubes (open
cylinders with a wall), rings (tori), handles (a bent rod with feet), hooks (a J-shaped rod),
curved plates (a shell segment), flat plates (a rounded slab) and unions of two or three
primitives. Every mesh is in metres, centred on its bounding box, watertight and checked; its
sizes keep at least one way across within ``max_grasp_width_m`` (the gripper's stroke less a
margin), so every object has graspable spans.

Seeded: :func:`generate` takes an explicit ``numpy.random.Generator``; object ``k`` of a set
gets its own stream (:func:`object_set`), so a set is the same on every machine and a larger set
starts with the smaller one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from ..common.seeding import derive_rng

FAMILIES = ("box", "blister", "bottle", "can", "tube", "ring", "handle", "hook", "curved_plate", "flat_plate", "union")
MAX_GRASP_WIDTH_M = 0.07  # Panda stroke 80 mm less a 10 mm margin


@dataclass(frozen=True)
class ProceduralObject:
    """One generated object: a stable id, its family, the mesh (metres) and the parameters drawn."""

    object_id: str
    family: str
    mesh: trimesh.Trimesh
    params: dict


def _revolve(profile_rz: np.ndarray, sections: int = 40) -> trimesh.Trimesh:
    """A solid of revolution about +z from a (r, z) polyline that starts and ends on the axis."""
    return trimesh.creation.revolve(np.asarray(profile_rz, dtype=float), sections=sections)


def _rod(path: np.ndarray, radius: float, sections: int = 16) -> trimesh.Trimesh:
    """A closed tube of ``radius`` swept along the polyline ``path`` (P, 3), capped at both ends (parallel-transport frames)."""
    path = np.asarray(path, dtype=float)
    tangents = np.gradient(path, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    ref = np.array([0.0, 0.0, 1.0]) if abs(tangents[0, 2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    normal = np.cross(tangents[0], ref)
    normal /= np.linalg.norm(normal)
    angles = np.linspace(0.0, 2 * np.pi, sections, endpoint=False)
    rings = []
    for p, t in zip(path, tangents):
        normal = normal - t * np.dot(normal, t)  # transport the frame along the path
        normal /= np.linalg.norm(normal)
        binormal = np.cross(t, normal)
        rings.append(p + radius * (np.cos(angles)[:, None] * normal + np.sin(angles)[:, None] * binormal))
    vertices = np.vstack([*rings, path[0], path[-1]])
    n, s = len(path), sections
    faces = []
    for i in range(n - 1):
        for j in range(s):
            a, b = i * s + j, i * s + (j + 1) % s
            c, d = a + s, b + s
            faces += [(a, b, d), (a, d, c)]
    start, end = n * s, n * s + 1
    for j in range(s):
        faces.append((start, (j + 1) % s, j))
        faces.append((end, (n - 1) * s + j, (n - 1) * s + (j + 1) % s))
    mesh = trimesh.Trimesh(vertices, np.array(faces), process=True)
    trimesh.repair.fix_normals(mesh)
    return mesh


def _box(rng) -> tuple[trimesh.Trimesh, dict]:
    short = rng.uniform(0.02, MAX_GRASP_WIDTH_M)
    mid = short * rng.uniform(1.0, 2.5)
    long = mid * rng.uniform(1.0, 2.5)
    dims = np.minimum([long, mid, short], 0.22)
    return trimesh.creation.box(extents=rng.permutation(dims)), {"extents_m": dims.tolist()}


def _blister(rng) -> tuple[trimesh.Trimesh, dict]:
    card = np.array([rng.uniform(0.06, 0.16), rng.uniform(0.04, MAX_GRASP_WIDTH_M), rng.uniform(0.003, 0.008)])
    dome_r = rng.uniform(0.3, 0.45) * min(card[:2])
    dome = trimesh.creation.icosphere(subdivisions=2, radius=dome_r)
    dome.apply_scale([1.0, 1.0, rng.uniform(0.4, 0.9)])
    dome.apply_translation([rng.uniform(-0.2, 0.2) * card[0], 0.0, card[2] / 2])
    return _union([trimesh.creation.box(extents=card), dome]), {"card_m": card.tolist(), "dome_radius_m": dome_r}


def _bottle(rng) -> tuple[trimesh.Trimesh, dict]:
    r = rng.uniform(0.015, MAX_GRASP_WIDTH_M / 2)
    h = rng.uniform(2.5, 5.0) * r
    neck_r = r * rng.uniform(0.3, 0.55)
    shoulder = h * rng.uniform(0.65, 0.8)
    neck_top = h * rng.uniform(1.1, 1.3)
    profile = [
        (0, 0),
        (r * 0.95, 0),
        (r, r * 0.05),
        (r, shoulder),
        (neck_r, shoulder + (r - neck_r) * 1.2),
        (neck_r, neck_top),
        (0, neck_top),
    ]
    return _revolve(profile), {"radius_m": r, "height_m": neck_top, "neck_radius_m": neck_r}


def _can(rng) -> tuple[trimesh.Trimesh, dict]:
    r = rng.uniform(0.02, MAX_GRASP_WIDTH_M / 2)
    h = rng.uniform(0.6, 3.0) * 2 * r
    rim = min(0.003, 0.1 * r)
    profile = [(0, 0), (r - rim, 0), (r, rim), (r, h - rim), (r - rim, h), (0, h)]
    return _revolve(profile), {"radius_m": r, "height_m": h}


def _tube(rng) -> tuple[trimesh.Trimesh, dict]:
    r = rng.uniform(0.01, MAX_GRASP_WIDTH_M / 2)
    wall = r * rng.uniform(0.15, 0.4)
    length = rng.uniform(0.05, 0.2)
    profile = [(r - wall, 0), (r, 0), (r, length), (r - wall, length)]
    mesh = trimesh.creation.revolve(np.array(profile + [profile[0]], float)[:-1], sections=40)
    if not mesh.is_watertight:  # revolve closes an off-axis profile as a ring; fall back to a boolean
        outer = trimesh.creation.cylinder(radius=r, height=length, sections=40)
        inner = trimesh.creation.cylinder(radius=r - wall, height=length * 1.2, sections=40)
        mesh = trimesh.boolean.difference([outer, inner], engine="manifold")
    if rng.random() < 0.5:  # lying
        mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    return mesh, {"radius_m": r, "wall_m": wall, "length_m": length}


def _ring(rng) -> tuple[trimesh.Trimesh, dict]:
    major = rng.uniform(0.02, 0.06)
    minor = major * rng.uniform(0.12, 0.35)
    return trimesh.creation.torus(major_radius=major, minor_radius=minor, major_sections=40, minor_sections=16), {
        "major_m": major,
        "minor_m": minor,
    }


def _handle(rng) -> tuple[trimesh.Trimesh, dict]:
    span = rng.uniform(0.06, 0.14)
    rise = rng.uniform(0.02, 0.05)
    radius = rng.uniform(0.005, 0.012)
    t = np.linspace(-1.0, 1.0, 24)
    path = np.column_stack([t * span / 2, np.zeros_like(t), rise * (1 - t**4)])
    return _rod(path, radius), {"span_m": span, "rise_m": rise, "rod_radius_m": radius}


def _hook(rng) -> tuple[trimesh.Trimesh, dict]:
    shank = rng.uniform(0.05, 0.12)
    bend = rng.uniform(0.015, 0.03)
    radius = rng.uniform(0.004, 0.009)
    straight = np.column_stack([np.zeros(8), np.zeros(8), np.linspace(shank, bend, 8)])
    a = np.linspace(np.pi, 2.2 * np.pi, 16)
    curl = np.column_stack([bend + bend * np.cos(a), np.zeros_like(a), bend + bend * np.sin(a)])
    return _rod(np.vstack([straight, curl[1:]]), radius), {"shank_m": shank, "bend_radius_m": bend, "rod_radius_m": radius}


def _curved_plate(rng) -> tuple[trimesh.Trimesh, dict]:
    radius = rng.uniform(0.05, 0.15)
    angle = rng.uniform(0.5, 1.6)
    width = rng.uniform(0.03, MAX_GRASP_WIDTH_M)
    thick = rng.uniform(0.003, 0.01)
    a = np.linspace(-angle / 2, angle / 2, 24)
    outer = np.column_stack([np.sin(a) * radius, np.cos(a) * radius])
    inner = np.column_stack([np.sin(a) * (radius - thick), np.cos(a) * (radius - thick)])[::-1]
    mesh = _extrude(np.vstack([outer, inner]), width)
    mesh.apply_translation([0.0, -radius, 0.0])
    return mesh, {"radius_m": radius, "angle_rad": angle, "width_m": width, "thickness_m": thick}


def _flat_plate(rng) -> tuple[trimesh.Trimesh, dict]:
    length, width = rng.uniform(0.05, 0.18), rng.uniform(0.03, MAX_GRASP_WIDTH_M)
    thick = rng.uniform(0.004, 0.015)
    corner = rng.uniform(0.0, 0.45) * width
    outline = _rounded_rectangle(length, width, corner)
    return _extrude(outline, thick), {"length_m": length, "width_m": width, "thickness_m": thick, "corner_m": corner}


def _union_of_primitives(rng) -> tuple[trimesh.Trimesh, dict]:
    parts, kinds = [], []
    for k in range(int(rng.integers(2, 4))):
        if rng.random() < 0.5:
            part = trimesh.creation.box(extents=rng.uniform([0.02, 0.02, 0.02], [0.1, MAX_GRASP_WIDTH_M, 0.06]))
            kinds.append("box")
        else:
            part = trimesh.creation.cylinder(radius=rng.uniform(0.01, MAX_GRASP_WIDTH_M / 2), height=rng.uniform(0.02, 0.1), sections=32)
            kinds.append("cylinder")
        angle = rng.uniform(0, np.pi)
        part.apply_transform(trimesh.transformations.rotation_matrix(angle, rng.permutation([1.0, 0.0, 0.0])))
        if k:
            part.apply_translation(rng.uniform(-0.025, 0.025, 3))
        parts.append(part)
    return _union(parts), {"parts": kinds}


def _union(parts: list) -> trimesh.Trimesh:
    return trimesh.boolean.union(parts, engine="manifold")


def _rounded_rectangle(length: float, width: float, corner: float, per_corner: int = 6) -> np.ndarray:
    corner = min(corner, 0.49 * min(length, width))
    if corner <= 1e-4:
        return np.array([[-length / 2, -width / 2], [length / 2, -width / 2], [length / 2, width / 2], [-length / 2, width / 2]])
    pts = []
    for cx, cy, a0 in (
        (length / 2 - corner, width / 2 - corner, 0.0),
        (-length / 2 + corner, width / 2 - corner, np.pi / 2),
        (-length / 2 + corner, -width / 2 + corner, np.pi),
        (length / 2 - corner, -width / 2 + corner, 1.5 * np.pi),
    ):
        a = np.linspace(a0, a0 + np.pi / 2, per_corner)
        pts.append(np.column_stack([cx + corner * np.cos(a), cy + corner * np.sin(a)]))
    return np.vstack(pts)


def _extrude(outline_xy: np.ndarray, height: float) -> trimesh.Trimesh:
    """A prism of a simple polygon (counter-clockwise or not) along z, centred on z = 0 (ear-clipped caps)."""
    poly = np.asarray(outline_xy, dtype=float)
    x, y = poly[:, 0], poly[:, 1]
    if 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) < 0:
        poly = poly[::-1]
    n = len(poly)
    cap = _ear_clip(poly)
    vertices = np.vstack([np.column_stack([poly, np.full(n, -height / 2)]), np.column_stack([poly, np.full(n, height / 2)])])
    faces = [(c, b, a) for a, b, c in cap] + [(a + n, b + n, c + n) for a, b, c in cap]
    for i in range(n):
        j = (i + 1) % n
        faces += [(i, j, j + n), (i, j + n, i + n)]
    return trimesh.Trimesh(vertices, np.array(faces), process=True)


def _ear_clip(poly: np.ndarray) -> list:
    """Triangles (index triples) of a simple counter-clockwise polygon."""
    idx = list(range(len(poly)))
    tris = []
    while len(idx) > 3:
        for k in range(len(idx)):
            a, b, c = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            pa, pb, pc = poly[a], poly[b], poly[c]
            if (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pb[1] - pa[1]) * (pc[0] - pa[0]) <= 1e-14:
                continue  # reflex or degenerate corner
            others = [poly[i] for i in idx if i not in (a, b, c)]
            if any(_inside_triangle(p, pa, pb, pc) for p in others):
                continue
            tris.append((a, b, c))
            idx.pop(k)
            break
        else:  # numerically stuck: fan the rest
            tris += [(idx[0], idx[i], idx[i + 1]) for i in range(1, len(idx) - 1)]
            return tris
    tris.append(tuple(idx))
    return tris


def _inside_triangle(p, a, b, c) -> bool:
    def side(p1, p2, p3):
        return (p1[0] - p3[0]) * (p2[1] - p3[1]) - (p2[0] - p3[0]) * (p1[1] - p3[1])

    d1, d2, d3 = side(p, a, b), side(p, b, c), side(p, c, a)
    return not ((d1 < 0 or d2 < 0 or d3 < 0) and (d1 > 0 or d2 > 0 or d3 > 0))


_MAKERS = {
    "box": _box,
    "blister": _blister,
    "bottle": _bottle,
    "can": _can,
    "tube": _tube,
    "ring": _ring,
    "handle": _handle,
    "hook": _hook,
    "curved_plate": _curved_plate,
    "flat_plate": _flat_plate,
    "union": _union_of_primitives,
}


def generate(family: str, rng: np.random.Generator, object_id: str = "") -> ProceduralObject:
    """One object of ``family`` drawn from ``rng``: watertight, centred, metres (ValueError for an unknown family)."""
    if family not in _MAKERS:
        raise ValueError(f"procedural family {family!r}: choose one of {', '.join(FAMILIES)}")
    for _attempt in range(8):
        mesh, params = _MAKERS[family](rng)
        if mesh.is_watertight and mesh.volume > 0 and len(mesh.split(only_watertight=False)) == 1:
            break
    else:
        raise RuntimeError(f"procedural {family}: no watertight single-part mesh in 8 draws (a bug in its maker)")
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    return ProceduralObject(object_id or family, family, mesh, {k: (round(v, 5) if isinstance(v, float) else v) for k, v in params.items()})


def object_at(seed: int, k: int, families=FAMILIES) -> ProceduralObject:
    """Object ``k`` of the set of ``seed`` (what :func:`object_set` puts at position k)."""
    family = families[k % len(families)]
    return generate(family, derive_rng(seed, "procedural", k), f"proc_{family}_{k:03d}")


def object_set(count: int, seed: int, families=FAMILIES) -> list[ProceduralObject]:
    """``count`` objects cycling through ``families``; object k is drawn from its own stream of ``seed``, id ``proc_<family>_<k>``."""
    if count < 1:
        raise ValueError(f"procedural object count {count}: must be at least 1")
    unknown = set(families) - set(FAMILIES)
    if unknown:
        raise ValueError(f"procedural families {sorted(unknown)}: choose from {', '.join(FAMILIES)}")
    return [object_at(seed, k, families) for k in range(count)]


def write_object_set(out_dir, count: int, seed: int, families=FAMILIES) -> list:
    """Write :func:`object_set` as OBJ files (metres) and ``objects.json`` (id, family, parameters, seed) into ``out_dir``.

    A file that already holds the same mesh is left as it is; returns the OBJ paths in set order.
    """
    from pathlib import Path

    from ..common.atomic import write_bytes_atomic, write_json_atomic

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths, manifest = [], []
    for obj in object_set(count, seed, families):
        path = out / f"{obj.object_id}.obj"
        data = obj.mesh.export(file_type="obj").encode()
        if not path.is_file() or path.read_bytes() != data:
            write_bytes_atomic(path, data)
        paths.append(path)
        manifest.append(
            {
                "object_id": obj.object_id,
                "family": obj.family,
                "file": path.name,
                "params": obj.params,
                "extents_m": [round(float(x), 5) for x in obj.mesh.extents],
            }
        )
    write_json_atomic(
        out / "objects.json", {"generator": "bingrasp.sim.procedural", "seed": int(seed), "count": int(count), "objects": manifest}
    )
    return paths

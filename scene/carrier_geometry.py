"""The load carrier's geometry (no bpy): a procedural small-load-carrier box or a mesh's bounds.

World frame: z up, the carrier's outer bottom at z = 0, centred on the origin, its
length along x. The procedural box is one closed mesh swept from a wall profile: the
outer wall rises with a draft (the box is wider at the top), an outward lip (the rim)
runs round the top, the inner wall goes down to the floor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import CarrierConfig


@dataclass(frozen=True)
class CarrierSpec:
    """Sampled carrier dimensions in metres (``length`` x ``width`` = outer footprint at the rim)."""

    source: str
    length: float
    width: float
    height: float
    wall: float
    floor: float
    draft_rad: float
    rim_width: float
    rim_height: float
    color: tuple
    roughness: float
    mesh_path: str = ""
    color_index: int = -1  # which of [carrier] colors was drawn (-1: not drawn from the list)
    carrier_type: str = "bin"  # "bin" or "tray" (a low carrier objects may rise above: no rim rule)

    @property
    def floor_z(self) -> float:
        """Height of the inner floor."""
        return self.floor

    @property
    def rim_z(self) -> float:
        return self.height

    def outer_half(self, z: float) -> np.ndarray:
        """Outer wall half extents (x, y) at height ``z`` below the rim lip."""
        top = np.array([self.length / 2 - self.rim_width, self.width / 2 - self.rim_width])
        return top - (self.height - z) * np.tan(self.draft_rad)

    def inner_half(self, z) -> np.ndarray:
        """Inner half extents (x, y) at height(s) ``z``: shape (..., 2)."""
        z = np.asarray(z, dtype=float)
        top = np.array([self.length / 2 - self.rim_width - self.wall, self.width / 2 - self.rim_width - self.wall])
        return top - (self.height - z)[..., None] * np.tan(self.draft_rad)

    def to_dict(self) -> dict:
        return {
            "source": self.source,
            "length_m": self.length,
            "width_m": self.width,
            "height_m": self.height,
            "wall_m": self.wall,
            "floor_m": self.floor,
            "draft_rad": self.draft_rad,
            "rim_width_m": self.rim_width,
            "rim_height_m": self.rim_height,
            "color": list(self.color),
            "roughness": self.roughness,
            "mesh_path": self.mesh_path or None,
            "color_index": self.color_index,
            "carrier_type": self.carrier_type,
        }


def sample_carrier(cfg: CarrierConfig, rng: np.random.Generator, mesh_bounds=None) -> CarrierSpec:
    """Draw a carrier from the config; ``mesh_bounds`` ((min xyz), (max xyz)) for a mesh carrier."""
    color_index = int(rng.integers(len(cfg.colors)))
    color = np.asarray(cfg.colors[color_index]) * rng.uniform(*cfg.value_jitter)
    color = tuple(float(c) for c in np.clip(color, 0.0, 1.0))
    roughness = float(rng.uniform(*cfg.roughness))
    if cfg.source == "mesh":
        lo, hi = (np.asarray(b, dtype=float) for b in mesh_bounds)
        size = hi - lo
        return CarrierSpec(
            "mesh",
            float(size[0]),
            float(size[1]),
            float(size[2]),
            cfg.mesh_wall_m,
            cfg.mesh_floor_m,
            0.0,
            0.0,
            0.0,
            color,
            roughness,
            cfg.mesh_path,
            color_index,
        )
    length, width = cfg.footprints_m[rng.integers(len(cfg.footprints_m))]
    tray = bool(rng.random() < cfg.tray_probability)
    return CarrierSpec(
        source="procedural",
        length=float(length),
        width=float(width),
        height=float(rng.uniform(*(cfg.tray_height_m if tray else cfg.height_m))),
        wall=float(rng.uniform(*cfg.wall_thickness_m)),
        floor=float(rng.uniform(*cfg.floor_thickness_m)),
        draft_rad=float(np.radians(rng.uniform(*cfg.draft_deg))),
        rim_width=float(rng.uniform(*cfg.rim_width_m)),
        rim_height=float(rng.uniform(*cfg.rim_height_m)),
        color=color,
        roughness=roughness,
        color_index=color_index,
        carrier_type="tray" if tray else "bin",
    )


def carrier_mesh(spec: CarrierSpec) -> tuple[np.ndarray, np.ndarray]:
    """Closed triangle mesh of the procedural carrier (outer bottom at z = 0)."""
    H, t = spec.height, spec.wall
    rim_h = min(spec.rim_height, H - spec.floor - 1e-3)
    # (outward offset from the outer wall line at that height, z)
    profile = [(0.0, 0.0), (0.0, H - rim_h), (spec.rim_width, H - rim_h), (spec.rim_width, H), (-t, H), (-t, spec.floor)]
    rings = []
    for offset, z in profile:
        hx, hy = spec.outer_half(z) + offset
        rings.append([(-hx, -hy, z), (hx, -hy, z), (hx, hy, z), (-hx, hy, z)])
    verts = np.array([p for ring in rings for p in ring], dtype=float)
    faces = []
    for r in range(len(rings) - 1):
        a, b = 4 * r, 4 * (r + 1)
        for k in range(4):
            k2 = (k + 1) % 4
            faces += [(a + k, a + k2, b + k2), (a + k, b + k2, b + k)]
    faces += [(0, 2, 1), (0, 3, 2)]  # outer bottom, facing down
    e = 4 * (len(rings) - 1)
    faces += [(e, e + 1, e + 2), (e, e + 2, e + 3)]  # inner floor, facing up
    return verts, np.array(faces, dtype=np.int64)


def inside_violation(spec: CarrierSpec, points_world: np.ndarray) -> float:
    """How far (metres, >= 0) the worst of ``points_world`` lies outside the carrier's inner volume (ignoring the top)."""
    p = np.asarray(points_world, dtype=float)
    z = np.clip(p[:, 2], spec.floor, spec.height)
    half = spec.inner_half(z)
    out_xy = np.maximum(np.abs(p[:, :2]) - half, 0.0).max(axis=1)
    below = np.maximum(spec.floor - p[:, 2], 0.0)
    return float(max(out_xy.max(initial=0.0), below.max(initial=0.0)))


def prepare_mesh(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A user's carrier mesh moved so its footprint is centred on the origin and its bottom is at z = 0."""
    v = np.asarray(vertices, dtype=float)
    lo, hi = v.min(axis=0), v.max(axis=0)
    shift = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    return v - shift, np.asarray(faces, dtype=np.int64)


def _box_T(rotation: np.ndarray, centre) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = rotation, centre
    return T


def collision_boxes(spec: CarrierSpec, thickness: float = 0.03) -> list[tuple[np.ndarray, np.ndarray]]:
    """Thick boxes (size (3,), T_world_box) whose inner faces match the carrier's inner floor and walls.

    Bullet handles boxes far better than a thin triangle mesh: light, fast bodies
    (packaging) tunnel through a 4 mm mesh floor but not through 3 cm boxes. The boxes
    grow outwards (walls) and downwards (floor), so the inner volume is exactly the
    carrier's; they reach up to the rim.
    """
    H, f, d = spec.height, spec.floor, spec.draft_rad
    out = []
    floor_half = spec.outer_half(0.0) + spec.rim_width + thickness
    out.append((np.array([2 * floor_half[0], 2 * floor_half[1], thickness]), _box_T(np.eye(3), (0.0, 0.0, f - thickness / 2))))
    z_lo = f - thickness
    length = (H - z_lo) / np.cos(d)
    z_mid = (H + z_lo) / 2
    c, s = np.cos(d), np.sin(d)
    for angle, axis in ((0.0, 0), (np.pi, 0), (np.pi / 2, 1), (-np.pi / 2, 1)):
        a = spec.inner_half(H)[axis]
        other = 1 - axis
        span = 2 * (spec.outer_half(H)[other] + spec.rim_width + thickness)
        n, u, y = np.array([c, 0.0, -s]), np.array([s, 0.0, c]), np.array([0.0, 1.0, 0.0])
        centre = np.array([a + (z_mid - H) * np.tan(d), 0.0, z_mid]) + n * thickness / 2
        Rz = np.array([[np.cos(angle), -np.sin(angle), 0.0], [np.sin(angle), np.cos(angle), 0.0], [0.0, 0.0, 1.0]])
        R = Rz @ np.column_stack([n, y, u])
        out.append((np.array([thickness, span, length]), _box_T(R, Rz @ centre)))
    return out

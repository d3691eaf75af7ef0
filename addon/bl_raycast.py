"""Exact depth, instance masks, ray casts for reachability and interpenetration (mathutils BVH trees).

One BVH tree holds every triangle of the scene in world coordinates (from the same
arrays Blender was given), with a table from triangle to instance id (0 = ground).
A camera ray per pixel centre gives z-depth along the optical axis and the id of the
first surface: one value per pixel, no anti-aliasing.
"""

from __future__ import annotations

import numpy as np
from mathutils import Vector
from mathutils.bvhtree import BVHTree

from ..scene.reachability import NO_HIT, Hits

MAX_SKIPS = 16
SKIP_EPS = 1e-6


def _world(inst_vertices, T):
    return np.asarray(inst_vertices, dtype=float) @ np.asarray(T)[:3, :3].T + np.asarray(T)[:3, 3]


def _tree(vertices: np.ndarray, faces: np.ndarray) -> BVHTree:
    return BVHTree.FromPolygons(vertices.tolist(), np.asarray(faces, dtype=int).tolist(), all_triangles=True)


INSIDE_PROBES = (Vector((0.267, 0.535, 0.802)), Vector((-0.816, 0.408, 0.408)), Vector((0.408, -0.816, -0.408)))
"""Ray directions of the inside test (unit vectors off the axes, so they rarely graze an edge)."""


def _inside_by_rays(tree: BVHTree, point: Vector) -> bool:
    """True when at least two of three rays from ``point`` first meet a face from behind (closed, outward mesh)."""
    behind = 0
    for d in INSIDE_PROBES:
        loc, nrm, _, _ = tree.ray_cast(point, d)
        behind += loc is not None and nrm.dot(d) > 0
    return behind >= 2


class SceneRays:
    """Ray queries against the settled scene. ``bodies``: list of (instance id, vertices, faces, T_world)."""

    def __init__(self, bodies, transparent_ids=(), ground_id=None, ground_distances=None):
        """``ground_id``: a body that is a horizontal square (the floor): pixels that can see nothing
        else are intersected with its plane in numpy instead of being ray cast (same answer, faster);
        ``ground_distances(origin, dirs) -> (N,) distances, inf: miss`` intersects a ground of another
        shape (floor and table: scene/surroundings.py) instead of the plane."""
        verts, faces, owner = [], [], []
        self.bodies = {}
        offset = 0
        for inst_id, v, f, T in bodies:
            w = _world(v, T)
            f = np.asarray(f, dtype=np.int64)
            self.bodies[int(inst_id)] = (w, f)
            verts.append(w)
            faces.append(f + offset)
            owner.append(np.full(len(f), int(inst_id), dtype=np.int64))
            offset += len(w)
        self.vertices = np.vstack(verts)
        self.faces = np.vstack(faces)
        self.owner = np.concatenate(owner)
        self.tree = _tree(self.vertices, self.faces)
        self.transparent = frozenset(int(i) for i in transparent_ids)
        self._trees = {}
        self.ground_id = ground_id
        self.ground_distances = ground_distances

    def body_tree(self, inst_id: int) -> BVHTree:
        if inst_id not in self._trees:
            self._trees[inst_id] = _tree(*self.bodies[inst_id])
        return self._trees[inst_id]

    # ------------------------------------------------------------ generic rays
    def cast(self, origins, dirs, lengths, skip_ids=None) -> Hits:
        """First hit along each ray within its length, passing through ``skip_ids[r]`` and transparent bodies."""
        origins = np.asarray(origins, dtype=float)
        dirs = np.asarray(dirs, dtype=float)
        n = len(origins)
        inst = np.full(n, NO_HIT, dtype=np.int64)
        t_hit = np.full(n, np.inf)
        normal = np.zeros((n, 3))
        point = np.zeros((n, 3))
        skip = np.full(n, -2, dtype=np.int64) if skip_ids is None else np.asarray(skip_ids, dtype=np.int64)
        ray_cast, owner, transparent = self.tree.ray_cast, self.owner, self.transparent
        for r, (o, d, ln, s) in enumerate(zip(origins.tolist(), dirs.tolist(), np.asarray(lengths, dtype=float).tolist(), skip.tolist())):
            start = Vector(o)
            direction = Vector(d)
            travelled = 0.0
            for _ in range(MAX_SKIPS):
                loc, nrm, idx, dist = ray_cast(start, direction, ln - travelled)
                if idx is None:
                    break
                who = int(owner[idx])
                if who == s or who in transparent:
                    travelled += dist + SKIP_EPS
                    start = loc + direction * SKIP_EPS
                    if travelled >= ln:
                        break
                    continue
                inst[r], t_hit[r] = who, travelled + dist
                normal[r], point[r] = nrm, loc
                break
        return Hits(inst, t_hit, normal, point)

    # ------------------------------------------------------------ camera
    @staticmethod
    def pixel_rays(camera, rows=None, cols=None):
        """World origin and unit directions of the rays through pixel centres, and the z per unit length."""
        intr = camera.intrinsics
        K = intr.K
        rows = np.arange(intr.height) if rows is None else rows
        cols = np.arange(intr.width) if cols is None else cols
        u, v = np.meshgrid(cols + 0.5, rows + 0.5)
        d = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], axis=-1).reshape(-1, 3)
        norm = np.linalg.norm(d, axis=1)
        T = np.asarray(camera.T_world_cam)
        dirs = (d / norm[:, None]) @ T[:3, :3].T
        return T[:3, 3], dirs, 1.0 / norm  # z-depth = distance * (1 / |d|)

    def _cast_mask(self, camera) -> np.ndarray | None:
        """Pixels whose ray may hit a body other than the ground (inside the bodies' projected box); None: all."""
        if self.ground_id is None:
            return None
        intr = camera.intrinsics
        T_cam_world = np.linalg.inv(camera.T_world_cam)
        mask = np.zeros((intr.height, intr.width), dtype=bool)
        for i, (w, _) in self.bodies.items():  # the union of each body's projected box
            if i == self.ground_id or len(w) == 0:
                continue
            p = w @ T_cam_world[:3, :3].T + T_cam_world[:3, 3]
            if np.any(p[:, 2] <= 1e-6):
                return None
            uv = (p @ intr.K.T)[:, :2] / p[:, 2:3]
            u0, v0 = np.floor(uv.min(axis=0)) - 1
            u1, v1 = np.ceil(uv.max(axis=0)) + 1
            if u1 < 0 or v1 < 0 or u0 >= intr.width or v0 >= intr.height:
                continue
            mask[int(max(v0, 0)) : int(min(v1, intr.height - 1)) + 1, int(max(u0, 0)) : int(min(u1, intr.width - 1)) + 1] = True
        return mask.ravel()

    def render_depth(self, camera):
        """(depth float32 (H, W) metres along the optical axis, 0 = nothing; instance ids uint16 (H, W))."""
        intr = camera.intrinsics
        origin, dirs, zfac = self.pixel_rays(camera)
        far = camera.clip_end_m / zfac.min()
        o = Vector(origin.tolist())
        ray_cast = self.tree.ray_cast
        n = len(dirs)
        dist = np.zeros(n)
        index = np.full(n, -1, dtype=np.int64)
        owner_of = np.full(n, -1, dtype=np.int64)
        cast = self._cast_mask(camera)
        if cast is not None:  # the rest can only meet the ground plane: intersect it in numpy
            gw, _ = self.bodies[self.ground_id]
            gz, lo, hi = gw[0, 2], gw.min(axis=0), gw.max(axis=0)
            rest = ~cast
            if self.ground_distances is not None:
                t = self.ground_distances(origin, dirs[rest])
                ok = np.isfinite(t) & (t > 0) & (t <= far)
            else:
                with np.errstate(divide="ignore", invalid="ignore"):
                    t = (gz - origin[2]) / dirs[rest, 2]
                pts = origin + dirs[rest] * t[:, None]
                ok = (t > 0) & (t <= far) & np.all((pts[:, :2] >= lo[:2]) & (pts[:, :2] <= hi[:2]), axis=1)
            dist[np.flatnonzero(rest)[ok]] = t[ok]
            owner_of[np.flatnonzero(rest)[ok]] = self.ground_id
            todo = np.flatnonzero(cast)
        else:
            todo = np.arange(n)
        for k, d in zip(todo.tolist(), dirs[todo].tolist()):
            _, _, idx, t = ray_cast(o, Vector(d), far)
            if idx is not None:
                dist[k], index[k] = t, idx
        owner_of = np.where(index >= 0, self.owner[np.maximum(index, 0)], owner_of)
        depth = dist * zfac
        hit = (owner_of >= 0) & (depth >= camera.clip_start_m) & (depth <= camera.clip_end_m)
        ids = np.where(hit, owner_of, 0)
        depth = np.where(hit, depth, 0.0)
        shape = (intr.height, intr.width)
        return depth.reshape(shape).astype(np.float32), ids.reshape(shape).astype(np.uint16)

    def unoccluded_pixels(self, camera, inst_id: int, max_rays: int = 40000) -> int:
        """Pixels the instance would cover with nothing in front (rays over its projected box; subsampled when large)."""
        intr = camera.intrinsics
        w, _ = self.bodies[inst_id]
        T_cam_world = np.linalg.inv(camera.T_world_cam)
        p = w @ T_cam_world[:3, :3].T + T_cam_world[:3, 3]
        p = p[p[:, 2] > 1e-6]
        if len(p) == 0:
            return 0
        uv = (p @ intr.K.T)[:, :2] / p[:, 2:3]
        u0, v0 = (int(np.clip(np.floor(uv[:, k].min()), 0, lim)) for k, lim in ((0, intr.width), (1, intr.height)))
        u1, v1 = (int(np.clip(np.ceil(uv[:, k].max()), 0, lim)) for k, lim in ((0, intr.width), (1, intr.height)))
        if u1 <= u0 or v1 <= v0:
            return 0
        area = (u1 - u0) * (v1 - v0)
        stride = max(1, int(np.ceil(np.sqrt(area / max_rays))))
        rows, cols = np.arange(v0, v1, stride), np.arange(u0, u1, stride)
        origin, dirs, _ = self.pixel_rays(camera, rows, cols)
        o = Vector(origin.tolist())
        ray_cast = self.body_tree(inst_id).ray_cast
        far = camera.clip_end_m * 2
        hits = sum(1 for d in dirs.tolist() if ray_cast(o, Vector(d), far)[2] is not None)
        return int(round(hits * stride * stride))

    # ------------------------------------------------------------ interpenetration
    def penetration_depth(self, a: int, b: int) -> float:
        """Deepest vertex or face centre of one body inside the other (metres, 0 if none); needs closed, outward meshes.

        A sample counts as inside when the nearest face's normal says so and rays in
        most of three directions meet a face from behind first: the nearest face alone
        misjudges points next to an edge of a body they merely touch.
        """
        ta, tb = self.body_tree(a), self.body_tree(b)
        if not ta.overlap(tb):
            return 0.0
        worst = 0.0
        for src, tree in ((a, tb), (b, ta)):
            w, f = self.bodies[src]
            samples = np.vstack([w, w[f].mean(axis=1)])
            for v in samples.tolist():
                p = Vector(v)
                loc, nrm, _, dist = tree.find_nearest(p)
                if loc is not None and dist > worst and (p - loc).dot(nrm) < 0 and _inside_by_rays(tree, p):
                    worst = dist
        return worst

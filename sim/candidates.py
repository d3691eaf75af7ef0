"""Grasp candidates: approach directions around each centre, kept only where the jaw can close.

From each grasp centre the hand approaches from directions on a sphere (azimuth,
elevation; poles counted once) and from straight above in each of the object's
likely resting poses (what a bin offers a top-down gripper), with jaw rolls about
the approach axis. For each
pose the jaw is checked by ray casting (trimesh, embree when installed), in the
grasp frame (origin between the pads, +z approach, +y closing axis):

* closing: a grid of rays over each pad, from the fully open finger towards the
  other; the nearest hit of each pad is its contact. No hit on a side, a ray that
  starts inside the object (the object is wider than the stroke there) or a width
  outside ``[min_width, stroke]`` rejects the pose. The grasp origin is moved to the
  middle of the two contacts, and the pre-grasp opening is the width plus a
  clearance per side (at most the stroke).
* approach: rays along +z over each open finger's cross-section and over the palm
  must not hit the object before the finger tips / palm face reach their place.
  A pose whose palm hits is retried shallower (``depth_offsets_m``).

Contact normals point out of the object towards the finger. Where a pad's face
touches an edge or a vertex of the object the normal is the pad's (the force acts
along the closing axis); where the pad's rim bites into a slanted face it is that
face's normal. Units: metres, radians; all poses in the object frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from .config import CandidatesConfig
from .gripper import GripperSpec

REJECT_REASONS = ("no_contact", "inside", "too_wide", "too_narrow", "finger_collision", "palm_collision")


@dataclass(frozen=True)
class Candidate:
    grasp_id: str
    centre_index: int
    azimuth_rad: float
    elevation_rad: float
    roll_rad: float
    depth_offset_m: float
    T_obj_grasp: np.ndarray  # 4x4
    width_m: float  # distance between the pads at contact
    open_width_m: float  # pre-grasp opening
    contact_points: np.ndarray  # (2, 3): finger 1 (-y side), finger 2 (+y side)
    contact_normals: np.ndarray  # (2, 3), out of the object
    antipodal_angle_rad: float  # largest angle between a contact normal and the closing axis


def rolled_frames(z: np.ndarray, n_roll: int) -> list[tuple[float, np.ndarray]]:
    """(roll, R_obj_grasp) for ``n_roll`` jaw rolls in [0, pi) about the approach ``z``; R's columns are x, y, z."""
    z = np.asarray(z, dtype=float) / np.linalg.norm(z)
    up = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.99 else np.array([1.0, 0.0, 0.0])
    x0 = np.cross(up, z)
    x0 /= np.linalg.norm(x0)
    y0 = np.cross(z, x0)
    out = []
    for ri in range(n_roll):
        roll = np.pi * ri / n_roll
        x = np.cos(roll) * x0 + np.sin(roll) * y0
        out.append((float(roll), np.column_stack([x, np.cross(z, x), z])))
    return out


def approach_frames(n_azimuth: int, n_elevation: int, n_roll: int):
    """(az, el, roll, indices, R_obj_grasp) for every direction; R's columns are x, y (closing), z (approach)."""
    out = []
    elevations = np.linspace(-np.pi / 2, np.pi / 2, n_elevation) if n_elevation > 1 else np.array([0.0])
    for ei, el in enumerate(elevations):
        pole = abs(abs(el) - np.pi / 2) < 1e-9
        for ai in range(1 if pole else n_azimuth):
            az = 2 * np.pi * ai / n_azimuth
            hand_dir = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
            for ri, (roll, R) in enumerate(rolled_frames(-hand_dir, n_roll)):  # approach: hand towards centre
                out.append((float(az), float(el), roll, (ai, ei, ri), R))
    return out


def stable_up_directions(mesh: trimesh.Trimesh, cumulative: float, max_poses: int) -> list[tuple[float, np.ndarray]]:
    """(probability, up) of the most likely resting poses on a plane, object frame.

    ``up`` is the object-frame direction that points up while the object rests in that
    pose (trimesh's quasi-static estimate on the convex hull); poses are taken by
    probability until ``cumulative`` is reached or ``max_poses`` are listed.
    """
    if max_poses <= 0:
        return []
    transforms, probs = trimesh.poses.compute_stable_poses(mesh if mesh.is_watertight else mesh.convex_hull)
    out, total = [], 0.0
    for T, p in zip(transforms, probs):
        out.append((float(p), T[:3, :3].T @ np.array([0.0, 0.0, 1.0])))
        total += float(p)
        if total >= cumulative or len(out) >= max_poses:
            break
    return out


def stable_pose_frames(mesh: trimesh.Trimesh, cfg: CandidatesConfig):
    """(az, el, roll, indices, R_obj_grasp) of top-down approaches in the likely resting poses.

    A bin holds objects in their resting poses and picks them from above, so these
    approaches are the ones a top-down planner can use; the sphere of directions
    rarely lands close enough to them. Indices are (pose, 0, roll).
    """
    out = []
    for si, (_, up) in enumerate(stable_up_directions(mesh, cfg.stable_cumulative, cfg.stable_poses)):
        hand_dir = up / np.linalg.norm(up)
        az, el = float(np.arctan2(hand_dir[1], hand_dir[0])), float(np.arcsin(np.clip(hand_dir[2], -1, 1)))
        for ri, (roll, R) in enumerate(rolled_frames(-hand_dir, cfg.stable_rolls)):
            out.append((az, el, roll, (si, 0, ri), R))
    return out


def _first_hits(mesh: trimesh.Trimesh, origins: np.ndarray, dirs: np.ndarray):
    """Distance, point and face normal of each ray's first hit (inf / nan without one)."""
    n = len(origins)
    dist = np.full(n, np.inf)
    points = np.full((n, 3), np.nan)
    normals = np.full((n, 3), np.nan)
    if n == 0:
        return dist, points, normals
    tri, ray, loc = mesh.ray.intersects_id(origins, dirs, multiple_hits=False, return_locations=True)
    if len(ray):
        d = np.einsum("ij,ij->i", loc - origins[ray], dirs[ray])
        dist[ray] = d
        points[ray] = loc
        normals[ray] = mesh.face_normals[tri]
    return dist, points, normals


def _grid(n: int, half: float) -> np.ndarray:
    return np.linspace(-half, half, n) if n > 1 else np.zeros(1)


def probe_vertices(mesh: trimesh.Trimesh, gripper: GripperSpec, max_vertices: int = 20000) -> np.ndarray:
    """Surface points no farther apart than a sixth of the pad: the mesh subdivided (edges and corners
    that cross a pad between its rays then have a vertex on the pad)."""
    step = min(gripper.finger_width_m, gripper.pad_length_m) / 6
    try:
        v, _ = trimesh.remesh.subdivide_to_size(mesh.vertices, mesh.faces, max_edge=step, max_iter=10)
    except ValueError:  # would need more than max_iter rounds: a huge mesh, its own vertices are dense
        return np.asarray(mesh.vertices, dtype=float)
    v = np.unique(np.round(v, 7), axis=0)
    return v if len(v) <= max_vertices else np.asarray(mesh.vertices, dtype=float)


def evaluate_poses(
    mesh: trimesh.Trimesh, poses: np.ndarray, gripper: GripperSpec, cfg: CandidatesConfig, vertices: np.ndarray | None = None
) -> list[dict]:
    """Check grasp poses (N, 4, 4) in the object frame; one dict per pose: ``ok`` plus either ``reason``
    or the centred pose, width, opening, contacts and normals."""
    poses = np.asarray(poses, dtype=float).reshape(-1, 4, 4)
    N = len(poses)
    S, t, w, pl = gripper.stroke_m, gripper.pad_thickness_m, gripper.finger_width_m, gripper.pad_length_m
    R, P = poses[:, :3, :3], poses[:, :3, 3]
    X, Y, Z = R[:, :, 0], R[:, :, 1], R[:, :, 2]
    n = cfg.pad_rays
    us, vs = _grid(n, w / 2), _grid(n, pl / 2)
    uu, vv = [a.ravel() for a in np.meshgrid(us, vs, indexing="ij")]
    boundary = ((np.isclose(np.abs(uu), np.abs(us).max())) | (np.isclose(np.abs(vv), np.abs(vs).max()))) if n > 1 else np.zeros(1, bool)
    G = len(uu)
    eps = 1e-4

    # closing rays: finger 1 from -S/2 along +y, finger 2 from +S/2 along -y
    base = P[:, None, :] + uu[None, :, None] * X[:, None, :] + vv[None, :, None] * Z[:, None, :]
    side_data = []
    for sign in (-1.0, 1.0):
        origins = base + (sign * (S / 2 + eps)) * Y[:, None, :]
        dirs = np.broadcast_to((-sign) * Y[:, None, :], origins.shape)
        d, pts, nrm = _first_hits(mesh, origins.reshape(-1, 3), np.ascontiguousarray(dirs.reshape(-1, 3)))
        d, pts, nrm = d.reshape(N, G), pts.reshape(N, G, 3), nrm.reshape(N, G, 3)
        entering = np.einsum("ngk,ngk->ng", np.nan_to_num(nrm), dirs) < 0
        side_data.append((d, pts, nrm, entering, dirs))
    length_back = float(np.linalg.norm(mesh.extents)) + gripper.finger_length_m + 0.02
    out = [dict(ok=False, reason="") for _ in range(N)]
    travel = np.zeros((N, 2))
    valid = np.ones(N, bool)
    for s, (d, _pts, _nrm, entering, _) in enumerate(side_data):
        inside = np.isfinite(d) & ~entering  # the first surface met is an exit: the ray starts inside
        hit = np.isfinite(d) & (d <= S + 2 * eps) & entering
        for i in np.where(inside.any(axis=1))[0]:
            out[i]["reason"] = "inside"
        for i in np.where(~hit.any(axis=1))[0]:
            out[i]["reason"] = out[i]["reason"] or "no_contact"
        valid &= hit.any(axis=1) & ~inside.any(axis=1)
        travel[:, s] = np.where(hit, d, np.inf).min(axis=1)
    travel[~valid] = 0.0
    # a vertex (edge, corner) of the object between the rays can touch first: exact for polyhedra
    vertex_travel = np.full((N, 2), np.inf)
    vertex_point = np.full((N, 2, 3), np.nan)
    V = probe_vertices(mesh, gripper) if vertices is None else vertices
    for start in range(0, N, 128):
        sl = slice(start, min(N, start + 128))
        local = np.einsum("nkj,nvk->nvj", R[sl], V[None, :, :] - P[sl, None, :])  # (n, V, 3) in the grasp frame
        inside_pad = (np.abs(local[:, :, 0]) < w / 2 - 1e-6) & (np.abs(local[:, :, 2]) < pl / 2 - 1e-6) & (np.abs(local[:, :, 1]) <= S / 2)
        for s_i, sign in enumerate((-1.0, 1.0)):
            tv = np.where(inside_pad, (S / 2 + eps) - sign * local[:, :, 1], np.inf)
            k = np.argmin(tv, axis=1)
            vertex_travel[sl, s_i] = tv[np.arange(len(k)), k]
            vertex_point[sl, s_i] = V[k]
    use_vertex = valid[:, None] & (vertex_travel < travel - 1e-4)
    travel = np.where(use_vertex, vertex_travel, travel)
    width = S + 2 * eps - travel.sum(axis=1)
    for i in np.where(valid & (width > S))[0]:
        out[i]["reason"] = "too_wide"
    for i in np.where(valid & (width < cfg.min_width_m))[0]:
        out[i]["reason"] = "too_narrow"
    valid &= (width <= S) & (width >= cfg.min_width_m)
    opening = np.minimum(S, width + 2 * cfg.clearance_m)
    shift = (travel[:, 0] - travel[:, 1]) / 2
    centre = P + np.where(valid, shift, 0.0)[:, None] * Y

    # approach sweep of the open fingers (inner and outer face of the pad) and of the palm
    fu = _grid(n, w / 2)
    sweep_o, sweep_len = [], []
    for sign in (-1.0, 1.0):
        for yoff in (eps * 10, t):
            y = sign * (opening / 2 + yoff)
            o = centre[:, None, :] + fu[None, :, None] * X[:, None, :] + y[:, None, None] * Y[:, None, :] - length_back * Z[:, None, :]
            sweep_o.append(o)
            sweep_len.append(np.full((N, len(fu)), length_back + pl / 2))
    px, py, _ = gripper.palm_size_m
    gu, gv = [a.ravel() for a in np.meshgrid(_grid(5, px / 2), _grid(7, py / 2), indexing="ij")]
    palm_z = gripper.finger_base_z_m - gripper.pad_centre_z_m
    palm_o = centre[:, None, :] + gu[None, :, None] * X[:, None, :] + gv[None, :, None] * Y[:, None, :] - length_back * Z[:, None, :]
    finger_o = np.concatenate(sweep_o, axis=1)
    finger_len = np.concatenate(sweep_len, axis=1)
    for origins, limit, reason in (
        (finger_o, finger_len, "finger_collision"),
        (palm_o, np.full(palm_o.shape[:2], length_back + palm_z), "palm_collision"),
    ):
        idx = np.where(valid)[0]
        if len(idx) == 0:
            break
        o = origins[idx]
        dirs = np.broadcast_to(Z[idx][:, None, :], o.shape)
        d, _, _ = _first_hits(mesh, o.reshape(-1, 3), np.ascontiguousarray(dirs.reshape(-1, 3)))
        blocked = (d.reshape(o.shape[:2]) < limit[idx]).any(axis=1)
        for i in idx[blocked]:
            out[i]["reason"] = reason
        valid[idx[blocked]] = False

    tol = 5e-4
    for i in np.where(valid)[0]:
        contacts, normals = [], []
        for s, (d, pts, nrm, _, dirs) in enumerate(side_data):
            pad_normal = dirs[i, 0] * -1.0  # out of the object, towards this finger
            if use_vertex[i, s]:  # an edge or corner between the rays touches the pad's face
                contacts.append(vertex_point[i, s])
                normals.append(pad_normal / np.linalg.norm(pad_normal))
                continue
            near = np.isfinite(d[i]) & (d[i] <= travel[i, s] + tol)
            contacts.append(pts[i][near].mean(axis=0))
            # the pad's face touches (an interior ray is among the nearest): force along the pad normal;
            # only the pad's rim touches: the object's face normal there
            normal = pad_normal if (near & ~boundary).any() else nrm[i][near].mean(axis=0)
            normals.append(normal / np.linalg.norm(normal))
        T = np.eye(4)
        T[:3, :3] = R[i]
        T[:3, 3] = centre[i]
        axis = Y[i]
        angles = [np.arccos(np.clip(abs(float(np.dot(nv, axis))), 0.0, 1.0)) for nv in normals]
        out[i] = dict(
            ok=True,
            T_obj_grasp=T,
            width_m=float(width[i]),
            open_width_m=float(opening[i]),
            contact_points=np.array(contacts),
            contact_normals=np.array(normals),
            antipodal_angle_rad=float(max(angles)),
        )
    return out


def generate_candidates(
    mesh: trimesh.Trimesh, centres: np.ndarray, gripper: GripperSpec, cfg: CandidatesConfig, rng: np.random.Generator
) -> tuple[list[Candidate], dict]:
    """Feasible candidates of all centres and rejection counts.

    Two groups: the sphere of approach directions (ids ``cCC-eEE-aAA-rRR``, at most
    ``max_candidates``) and top-down approaches in the likely resting poses (ids
    ``cCC-sSS-rRR``, at most ``max_stable_candidates``); each group is subsampled
    with ``rng`` above its cap.
    """
    groups = (
        ("sphere", approach_frames(cfg.n_azimuth, cfg.n_elevation, cfg.n_roll), cfg.max_candidates),
        ("stable", stable_pose_frames(mesh, cfg), cfg.max_stable_candidates),
    )
    keys, poses = [], []
    for group, frames, _ in groups:
        for ci, c in enumerate(np.asarray(centres, dtype=float)):
            for az, el, roll, indices, Rm in frames:
                keys.append((group, ci, az, el, roll, indices))
                T = np.eye(4)
                T[:3, :3] = Rm
                T[:3, 3] = c
                poses.append(T)
    poses = np.array(poses).reshape(-1, 4, 4)
    pending = np.arange(len(poses))
    vertices = probe_vertices(mesh, gripper)
    chosen: dict[int, tuple[float, dict]] = {}
    rejected: dict[str, int] = {}
    last_reason = {}
    for depth in cfg.depth_offsets_m:
        if len(pending) == 0:
            break
        shifted = poses[pending].copy()
        shifted[:, :3, 3] -= depth * shifted[:, :3, 2]
        results = evaluate_poses(mesh, shifted, gripper, cfg, vertices)
        retry = []
        for idx, res in zip(pending, results):
            if res["ok"]:
                chosen[int(idx)] = (float(depth), res)
            else:
                last_reason[int(idx)] = res["reason"]
                if res["reason"] in ("palm_collision", "finger_collision", "no_contact", "inside"):
                    retry.append(idx)
        pending = np.array(retry, dtype=int)
    for idx, reason in last_reason.items():
        if idx not in chosen:
            rejected[reason] = rejected.get(reason, 0) + 1
    order = []
    kept_by_group = {}
    for group, _, cap in groups:
        members = sorted(i for i in chosen if keys[i][0] == group)
        if len(members) > cap:
            members = sorted(rng.choice(members, size=cap, replace=False).tolist())
        kept_by_group[group] = len(members)
        order += members
    out = []
    for idx in order:
        depth, res = chosen[idx]
        group, ci, az, el, roll, (i0, i1, ri) = keys[idx]
        grasp_id = f"c{ci:02d}-e{i1:02d}-a{i0:02d}-r{ri:02d}" if group == "sphere" else f"c{ci:02d}-s{i0:02d}-r{ri:02d}"
        out.append(
            Candidate(
                grasp_id=grasp_id,
                centre_index=ci,
                azimuth_rad=az,
                elevation_rad=el,
                roll_rad=roll,
                depth_offset_m=depth,
                T_obj_grasp=res["T_obj_grasp"],
                width_m=res["width_m"],
                open_width_m=res["open_width_m"],
                contact_points=res["contact_points"],
                contact_normals=res["contact_normals"],
                antipodal_angle_rad=res["antipodal_angle_rad"],
            )
        )
    stats = {
        "poses_tried": int(len(poses)),
        "feasible": len(chosen),
        "kept": len(out),
        "kept_stable_pose": kept_by_group["stable"],
        "rejected": rejected,
    }
    return out, stats

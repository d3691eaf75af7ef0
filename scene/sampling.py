"""Drawing a scene plan from the config (no bpy): carrier, instances and drop poses, lights, camera.

Every function takes an explicit ``numpy.random.Generator``; the same generator
state gives the same plan.
"""

from __future__ import annotations

import numpy as np

from . import carrier_geometry, fill, shapes, surroundings
from .config import SceneConfig
from .library import CARRIER_CLASS, PACKAGING_CLASS
from .plan import CameraSpec, InstanceSpec, LightSpec, ScenePlan


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random rotation matrix (from a normalised Gaussian quaternion)."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def blackbody_rgb(temperature_k: float) -> tuple:
    """Approximate linear RGB (max component 1) of a black body at ``temperature_k`` (1000-40000 K)."""
    t = np.clip(temperature_k, 1000.0, 40000.0) / 100.0
    r = 255.0 if t <= 66 else 329.698727446 * (t - 60) ** -0.1332047592
    g = 99.4708025861 * np.log(t) - 161.1195681661 if t <= 66 else 288.1221695283 * (t - 60) ** -0.0755148492
    b = 255.0 if t >= 66 else (0.0 if t <= 19 else 138.5177312231 * np.log(t - 10) - 305.0447927307)
    srgb = np.clip(np.array([r, g, b]) / 255.0, 0.0, 1.0)
    linear = np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
    return tuple(float(c) for c in linear / max(linear.max(), 1e-9))


def look_at(position, target, up_hint=(1.0, 0.0, 0.0)) -> np.ndarray:
    """Rotation whose +z points from ``position`` to ``target`` and whose +x is closest to ``up_hint``."""
    z = np.asarray(target, dtype=float) - np.asarray(position, dtype=float)
    z /= np.linalg.norm(z)
    x = np.asarray(up_hint, dtype=float) - np.dot(up_hint, z) * z
    if np.linalg.norm(x) < 1e-6:
        x = np.array([0.0, 1.0, 0.0]) - z[1] * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def _jitter_color(colors, value_jitter, rng) -> tuple:
    base = np.asarray(colors[rng.integers(len(colors))], dtype=float)
    return tuple(float(c) for c in np.clip(base * rng.uniform(*value_jitter), 0.0, 1.0))


def sample_counts(cfg, objects, rng, fill_volume_m3: float | None = None) -> list:
    """Instance count per scene object, within the per-object ranges and the total range.

    ``fill_volume_m3`` (``[objects] fill_fraction`` times the carrier's inner volume, see :mod:`.fill`): start from
    each object's low end and add one instance at a time, of an object drawn uniformly among those below their high
    end, until the objects' mesh volume reaches it (and the total its low end) or the total reaches its high end.
    """
    if fill_volume_m3 is not None:
        return _fill_counts(cfg, objects, rng, float(fill_volume_m3))
    counts = []
    for obj in objects:
        lo, hi = cfg.counts.get(obj.object_id, cfg.count_per_object)
        counts.append(int(rng.integers(lo, hi + 1)))
    counts = np.array(counts, dtype=int)
    lo_total, hi_total = cfg.total_count
    while counts.sum() > hi_total:  # drop random instances until the total fits
        k = rng.choice(np.flatnonzero(counts > 0))
        counts[k] -= 1
    while counts.sum() < lo_total:  # add random instances up to the minimum
        counts[rng.integers(len(counts))] += 1
    return counts.tolist()


def _fill_counts(cfg, objects, rng, volume_m3: float) -> list:
    ranges = np.array([cfg.counts.get(obj.object_id, cfg.count_per_object) for obj in objects], dtype=int).reshape(-1, 2)
    counts, highs = ranges[:, 0].copy(), ranges[:, 1]
    volumes = np.array([obj.volume for obj in objects], dtype=float)
    lo_total, hi_total = cfg.total_count
    while counts.sum() > hi_total:  # the low ends alone are too many: drop random instances until the total fits
        counts[rng.choice(np.flatnonzero(counts > 0))] -= 1
    while counts.sum() < hi_total and (counts @ volumes < volume_m3 or counts.sum() < lo_total):
        free = np.flatnonzero(counts < highs)
        if not len(free):
            break
        counts[rng.choice(free)] += 1
    return counts.tolist()


def _drop_poses(bodies, carrier, drop_height, upright, rng):
    """Non-overlapping release poses above the opening: spheres stacked where they meet in xy."""
    placed = []  # (xy, z, r)
    for body in bodies:
        r = body.radius
        half = carrier.inner_half(carrier.rim_z) - r - 0.002
        half = np.maximum(half, 0.0)
        xy = rng.uniform(-half, half)
        z = carrier.rim_z + r + rng.uniform(*drop_height)
        for pxy, pz, pr in placed:
            if np.linalg.norm(xy - pxy) < r + pr + 0.002:
                z = max(z, pz + pr + r + 0.004)
        placed.append((xy, z, r))
        R = rot_z(rng.uniform(0, 2 * np.pi)) if upright else random_rotation(rng)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, (xy[0], xy[1], z)
        body.T_world_drop = T


def sample_instances(config: SceneConfig, objects, carrier, rng, extra_bodies=(), fill_target: float | None = None) -> list:
    """Object and packaging instances (and ``extra_bodies``, e.g. inside distractors) with masses, materials and drop poses.

    ``fill_target``: a drawn target volume fraction (:func:`.fill.draw_target`): objects are added until they fill it.
    """
    oc, pc = config.objects, config.packaging
    bodies = []
    fill_volume = None if fill_target is None else fill_target * fill.inner_volume(carrier)
    for obj, n in zip(objects, sample_counts(oc, objects, rng, fill_volume)):
        for _ in range(n):
            bodies.append(
                InstanceSpec(
                    instance_id=0,
                    category="object",
                    kind=obj.object_id,
                    object_id=obj.object_id,
                    class_id=obj.class_id,
                    vertices=obj.vertices,
                    faces=obj.faces,
                    T_world_drop=np.eye(4),
                    mass_kg=float(rng.uniform(*oc.density_kg_m3) * obj.volume),
                    friction=float(rng.uniform(*oc.friction)),
                    restitution=float(rng.uniform(*oc.restitution)),
                    material={
                        "name": f"obj_{obj.object_id}",
                        "base_color": _jitter_color(oc.colors, oc.value_jitter, rng),
                        "roughness": float(rng.uniform(*oc.roughness)),
                        "metallic": float(rng.uniform(*oc.metallic)),
                    },
                )
            )
    n_flips = int(rng.integers(pc.flips_count[0], pc.flips_count[1] + 1)) if "flips" in pc.kinds else 0
    n_crumpled = int(rng.integers(pc.crumpled_count[0], pc.crumpled_count[1] + 1)) if "crumpled" in pc.kinds else 0
    for kind, n, size_range, colors in (
        ("flips", n_flips, pc.flip_size_m, pc.flips_colors),
        ("crumpled", n_crumpled, pc.crumpled_size_m, pc.crumpled_colors),
    ):
        for _ in range(n):
            size = float(rng.uniform(*size_range))
            verts, faces = (shapes.packing_flip if kind == "flips" else shapes.crumpled_paper)(size, rng)
            volume = abs(shapes.signed_volume(verts, faces))
            bodies.append(
                InstanceSpec(
                    instance_id=0,
                    category="packaging",
                    kind=kind,
                    object_id=None,
                    class_id=PACKAGING_CLASS,
                    vertices=verts,
                    faces=faces,
                    T_world_drop=np.eye(4),
                    mass_kg=float(rng.uniform(*pc.density_kg_m3) * volume),
                    friction=0.6,
                    restitution=0.05,
                    material={
                        "name": f"packaging_{kind}",
                        "base_color": _jitter_color(colors, (0.9, 1.1), rng),
                        "roughness": float(rng.uniform(*pc.roughness)),
                        "metallic": 0.0,
                    },
                )
            )
    bodies += list(extra_bodies)
    order = rng.permutation(len(bodies))
    bodies = [bodies[k] for k in order]
    _drop_poses(bodies, carrier, oc.drop_height_m, oc.orientation == "upright", rng)
    for k, body in enumerate(bodies):
        body.instance_id = k + 2  # 1 is the carrier
    return bodies


def sample_lights(config: SceneConfig, carrier, rng) -> list:
    lc = config.lights
    lights = []
    centre = np.array([0.0, 0.0, carrier.floor_z])
    for _ in range(int(rng.integers(lc.count[0], lc.count[1] + 1))):
        kind = lc.types[rng.integers(len(lc.types))]
        r, phi = rng.uniform(*lc.radius_m), rng.uniform(0, 2 * np.pi)
        pos = centre + np.array([r * np.cos(phi), r * np.sin(phi), rng.uniform(*lc.height_m)])
        # a light shines along its local -z: build +z pointing away from the target
        R = look_at(pos, centre)
        R = R @ np.diag([1.0, -1.0, -1.0])
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, pos
        temperature = float(rng.uniform(*lc.temperature_k))
        lights.append(
            LightSpec(
                kind,
                T,
                float(rng.uniform(*lc.power_w)),
                temperature,
                blackbody_rgb(temperature),
                float(rng.uniform(*lc.size_m)),
                float(np.radians(rng.uniform(*lc.spot_angle_deg))),
            )
        )
    return lights


def _fits(K, width, height, T_world_cam, points, margin_px) -> bool:
    T_cam_world = np.linalg.inv(T_world_cam)
    p = points @ T_cam_world[:3, :3].T + T_cam_world[:3, 3]
    if np.any(p[:, 2] <= 1e-6):
        return False
    uv = (p @ K.T)[:, :2] / p[:, 2:3]
    return bool(
        np.all(uv[:, 0] >= margin_px)
        and np.all(uv[:, 0] <= width - margin_px)
        and np.all(uv[:, 1] >= margin_px)
        and np.all(uv[:, 1] <= height - margin_px)
    )


def camera_pose(target, height, tilt, tilt_dir, yaw) -> np.ndarray:
    """OpenCV camera pose looking at ``target`` from ``height`` metres above it, tilted by ``tilt`` rad from straight down.

    At zero tilt and yaw the image x axis is world +x and image y is world -y.
    """
    target = np.asarray(target, dtype=float)
    offset = np.array([np.sin(tilt) * np.cos(tilt_dir), np.sin(tilt) * np.sin(tilt_dir), np.cos(tilt)])
    position = target + offset * (height / max(np.cos(tilt), 1e-6))
    R = look_at(position, target, up_hint=(np.cos(yaw), np.sin(yaw), 0.0))
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, position
    return T


def rim_points(carrier, per_side: int = 5) -> np.ndarray:
    """World points along the carrier's outer rim (m): ``per_side`` per edge, corners included."""
    hx, hy = carrier.length / 2, carrier.width / 2
    t = np.linspace(-1.0, 1.0, per_side)
    xy = np.vstack(
        [np.column_stack([t * hx, np.full(per_side, s * hy)]) for s in (-1, 1)]
        + [np.column_stack([np.full(per_side, s * hx), t * hy]) for s in (-1, 1)]
    )
    return np.column_stack([xy, np.full(len(xy), carrier.rim_z)])


def fraction_in_view(K, width, height, T_world_cam, points) -> float:
    """Fraction of world ``points`` that project into the image in front of the camera."""
    T_cam_world = np.linalg.inv(T_world_cam)
    p = points @ T_cam_world[:3, :3].T + T_cam_world[:3, 3]
    z = np.where(p[:, 2] > 1e-6, p[:, 2], np.nan)
    u, v = K[0, 0] * p[:, 0] / z + K[0, 2], K[1, 1] * p[:, 1] / z + K[1, 2]
    return float(np.mean((u >= 0) & (u <= width) & (v >= 0) & (v <= height)))


def sample_camera(config: SceneConfig, carrier, rng) -> CameraSpec:
    """A camera as real cells mount it: ``height`` above the carrier floor, tilted ``tilt`` off vertical towards azimuth
    ``tilt_azimuth``, looking at a point drawn inside the carrier; fitted (raised until the rim is in view) with
    ``fit_probability``, else the carrier may be partly out of view."""
    cc = config.camera
    intr = cc.render_intrinsics()
    fraction = float(rng.uniform(*cc.look_at_fraction))
    inner = np.maximum(carrier.inner_half(carrier.floor_z), 0.0)
    local = rng.uniform(-1.0, 1.0, size=2) * inner * fraction
    jr, jphi = rng.uniform(*cc.xy_jitter_m), rng.uniform(0, 2 * np.pi)
    target = np.array([local[0] + jr * np.cos(jphi), local[1] + jr * np.sin(jphi), carrier.floor_z])
    height = float(rng.uniform(*cc.height_m))
    tilt = float(np.radians(rng.uniform(*cc.tilt_deg)))
    tilt_dir = float(np.radians(rng.uniform(*cc.tilt_azimuth_deg)))
    yaw = float(np.radians(rng.uniform(*cc.yaw_deg)))
    fit = bool(cc.fit_carrier and rng.random() < cc.fit_probability)
    T = camera_pose(target, height, tilt, tilt_dir, yaw)
    if fit:
        hx, hy = carrier.length / 2, carrier.width / 2
        corners = np.array([[sx * hx, sy * hy, carrier.rim_z] for sx in (-1, 1) for sy in (-1, 1)])
        for _ in range(60):
            if _fits(intr.K, intr.width, intr.height, T, corners, cc.fit_margin_px):
                break
            height *= 1.05
            T = camera_pose(target, height, tilt, tilt_dir, yaw)
    preset = None if cc.intrinsics == "custom" else cc.intrinsics
    seen = fraction_in_view(intr.K, intr.width, intr.height, T, rim_points(carrier))
    return CameraSpec(
        intr,
        T,
        preset,
        cc.clip_start_m,
        cc.clip_end_m,
        tilt,
        yaw,
        tilt_azimuth_rad=tilt_dir,
        height_m=height,
        look_at=tuple(float(x) for x in target),
        look_at_fraction=fraction,
        fitted=fit,
        carrier_in_view=seen,
    )


def sample_plan(
    config: SceneConfig,
    objects,
    rng: np.random.Generator,
    attempt: int = 0,
    carrier_mesh=None,
    distractor_meshes=(),
    distractor_class: int | None = None,
) -> ScenePlan:
    """One scene attempt: ``objects`` are :class:`SceneObject`; ``carrier_mesh`` (verts, faces) for a mesh carrier;
    ``distractor_meshes``: (name, verts, faces) of ``[distractors] mesh_folder``; ``distractor_class``: their class id
    (default: one past the objects' highest)."""
    bounds = None
    if config.carrier.source == "mesh":
        bounds = (carrier_mesh[0].min(axis=0), carrier_mesh[0].max(axis=0))
    carrier = carrier_geometry.sample_carrier(config.carrier, rng, bounds)
    if carrier.source == "mesh":
        verts, faces = carrier_mesh
    else:
        verts, faces = carrier_geometry.carrier_mesh(carrier)
    carrier_inst = InstanceSpec(
        instance_id=1,
        category="carrier",
        kind="carrier",
        object_id=None,
        class_id=CARRIER_CLASS,
        vertices=verts,
        faces=faces,
        T_world_drop=np.eye(4),
        dynamic=False,
        friction=0.6,
        material={"name": "carrier_plastic", "base_color": carrier.color, "roughness": carrier.roughness, "metallic": 0.0},
    )
    dc = config.distractors
    if dc.source == "mesh_folder" and dc.enabled and not distractor_meshes:
        raise ValueError("[distractors] source = 'mesh_folder' needs the folder's meshes (distractor_meshes)")
    if distractor_class is None:
        distractor_class = max((o.class_id for o in objects), default=2) + 1
    inside = surroundings.make_distractors(dc, distractor_class, rng, "inside", distractor_meshes)
    fill_target = fill.draw_target(config.objects, rng)  # None, and nothing drawn, without [objects] fill_fraction
    instances = sample_instances(config, objects, carrier, rng, extra_bodies=inside, fill_target=fill_target)
    lights = sample_lights(config, carrier, rng)
    camera = sample_camera(config, carrier, rng)
    ambient = float(rng.uniform(*config.lights.ambient))
    ground = _jitter_color(config.carrier.ground_colors, (0.9, 1.1), rng)
    table = surroundings.sample_table(config.table, carrier, rng)
    outside = surroundings.make_distractors(dc, distractor_class, rng, "outside", distractor_meshes)
    placed = surroundings.place_outside(outside, carrier, table, dc.outside_gap_m, rng)
    for k, inst in enumerate(placed):
        inst.instance_id = len(instances) + 2 + k
    sampled = {
        "distractors": {
            "source": dc.source,
            "class_id": int(distractor_class),
            "inside": len(inside),
            "outside_requested": len(outside),
            "outside_placed": len(placed),
        }
    }
    if fill_target is not None:
        sampled["fill"] = {"target_volume_fraction": fill_target}
    return ScenePlan(
        carrier, carrier_inst, instances, lights, camera, ambient, ground, attempt, table=table, surroundings=placed, sampled=sampled
    )


def plan_metadata(plan: ScenePlan) -> dict:
    """Annotation blocks of what the plan sampled beyond the camera, carrier and lights: the table, the distractors and
    the fill (:func:`.fill.fill_report`, from the poses the plan holds: call it after settling)."""
    items = [
        {
            "instance_id": int(i.instance_id),
            "kind": i.kind,
            "placement": "inside" if i.dynamic else "outside",
            "size_m": [float(x) for x in i.vertices.max(axis=0) - i.vertices.min(axis=0)],
        }
        for i in plan.all_instances()
        if i.category == "distractor"
    ]
    table = plan.table.to_dict() if plan.table is not None else {"enabled": False}
    return {"table": table, "distractors": dict(plan.sampled.get("distractors", {}), items=items), "fill": fill.fill_report(plan)}

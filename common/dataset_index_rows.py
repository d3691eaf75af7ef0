"""Rows of the scene index (common/dataset_index.py): one annotation turned into table rows.

Standard library only. Each ``insert_*`` function writes one table's rows of scene ``sid``;
the free-form parts of an annotation (lights, carrier, packaging, materials) are read with
the key fallbacks the index module's docstring lists.
"""

from __future__ import annotations

import json
import math


def _dump(value) -> str | None:
    return None if value is None else json.dumps(value, sort_keys=True)


def _first(doc, *keys, default=None):
    if not isinstance(doc, dict):
        return default
    for key in keys:
        if doc.get(key) is not None:
            return doc[key]
    return default


def _num(value):
    try:
        out = float(value)
    except (TypeError, ValueError):
        return None
    return out if math.isfinite(out) else None


def _rgb(value):
    """(r, g, b) from a list of 3 or 4 numbers, else (None, None, None)."""
    if isinstance(value, (list, tuple)) and len(value) >= 3:
        return tuple(_num(c) for c in value[:3])
    return (None, None, None)


def _xyz(value):
    if isinstance(value, (list, tuple)) and len(value) >= 3:
        return tuple(_num(c) for c in value[:3])
    return (None, None, None)


def _translation(T):
    try:
        return (float(T[0][3]), float(T[1][3]), float(T[2][3]))
    except (TypeError, IndexError, ValueError):
        return (None, None, None)


def _name(value):
    if isinstance(value, dict):
        return _first(value, "name", "kind", "type")
    return None if value is None else str(value)


def camera_angles(T_world_cam) -> dict:
    """Position, distance, tilt (optical axis vs world -z), azimuth and roll of an OpenCV camera pose."""
    R = [[float(T_world_cam[r][c]) for c in range(3)] for r in range(3)]
    x, y, z = (float(T_world_cam[r][3]) for r in range(3))
    axis = (R[0][2], R[1][2], R[2][2])  # optical axis (+z of the OpenCV camera) in the world
    tilt = math.acos(max(-1.0, min(1.0, -axis[2])))
    image_x = (R[0][0], R[1][0], R[2][0])
    return {
        "x": x,
        "y": y,
        "z": z,
        "distance_m": math.sqrt(x * x + y * y + z * z),
        "tilt_rad": tilt,
        "azimuth_rad": math.atan2(y, x) if (x or y) else 0.0,
        "roll_rad": math.atan2(image_x[1], image_x[0]),
    }


def insert_scene(conn, sid, doc, annotation_path):
    instances = doc.get("instances") or []
    grasps = doc.get("grasps") or []
    render = doc.get("render") or {}
    library = doc.get("library")
    library_path = library.get("path") if isinstance(library, dict) else (library if isinstance(library, str) else None)
    cam = doc.get("camera", {})
    fill = doc.get("fill") if isinstance(doc.get("fill"), dict) else {}
    conn.execute(
        "INSERT INTO scenes VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
        (
            sid,
            doc.get("scene_index"),
            doc.get("seed"),
            doc.get("scene_seed"),
            cam.get("width"),
            cam.get("height"),
            len(instances),
            sum(1 for i in instances if i.get("category") == "object"),
            sum(1 for i in instances if i.get("category") == "packaging"),
            len(grasps),
            sum(1 for g in grasps if g.get("reachable")),
            _first(render, "engine"),
            _first(render, "samples"),
            library_path,
            annotation_path,
            _dump(doc.get("versions")),
            _dump(render or None),
            _num(fill.get("volume_fraction")),
            _num(fill.get("height_fraction")),
            _num(fill.get("packaging_volume_fraction")),
            _num(fill.get("target_volume_fraction")),
        ),
    )


def insert_camera(conn, sid, cam):
    K = cam.get("K") or [[None] * 3] * 3
    T = cam.get("T_world_cam")
    angles = camera_angles(T) if T else {}
    clip = cam.get("clip_m") or [None, None]
    conn.execute(
        "INSERT INTO cameras VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
        (
            sid,
            0,
            cam.get("preset"),
            cam.get("width"),
            cam.get("height"),
            _num(K[0][0]),
            _num(K[1][1]),
            _num(K[0][2]),
            _num(K[1][2]),
            angles.get("x"),
            angles.get("y"),
            angles.get("z"),
            angles.get("distance_m"),
            angles.get("tilt_rad"),
            angles.get("azimuth_rad"),
            angles.get("roll_rad"),
            _num(clip[0]),
            _num(clip[1]),
            _dump(T),
        ),
    )


def insert_lights(conn, sid, lights):
    for k, light in enumerate(lights):
        if not isinstance(light, dict):
            continue
        pos = _xyz(_first(light, "position", "location"))
        if pos[0] is None and light.get("T_world_light"):
            pos = _translation(light["T_world_light"])
        r, g, b = _rgb(_first(light, "color", "colour", "color_rgb"))
        conn.execute(
            "INSERT INTO lights VALUES (?,?,?,?,?,?,?,?,?,?,?)",
            (
                sid,
                k,
                _first(light, "type", "kind"),
                _num(_first(light, "power_w", "power", "energy_w", "energy")),
                r,
                g,
                b,
                *pos,
                _dump(light),
            ),
        )


def insert_carrier(conn, sid, carrier):
    if not isinstance(carrier, dict) or not carrier:
        return
    size = _xyz(_first(carrier, "inner_size_m", "size_m", "dimensions_m"))
    material = carrier.get("material")
    color = _first(carrier, "color", "colour") or _first(material, "base_color", "color", "colour")
    conn.execute(
        "INSERT INTO carriers VALUES (?,?,?,?,?,?,?,?,?,?,?)",
        (
            sid,
            _first(carrier, "kind", "type", "name", "preset"),
            *size,
            _num(_first(carrier, "wall_m", "wall_thickness_m")),
            _name(material),
            *_rgb(color),
            _dump(carrier),
        ),
    )


def _packaging_items(packaging):
    if isinstance(packaging, list):
        return [p for p in packaging if isinstance(p, dict)]
    if not isinstance(packaging, dict) or not packaging:
        return []
    items = _first(packaging, "items", "kinds")
    if isinstance(items, list):
        return [p for p in items if isinstance(p, dict)]
    return [packaging]


def insert_packaging(conn, sid, packaging):
    for k, item in enumerate(_packaging_items(packaging)):
        count = _first(item, "count", "n", "amount")
        conn.execute(
            "INSERT INTO packaging VALUES (?,?,?,?,?,?)",
            (
                sid,
                k,
                _first(item, "kind", "type", "name"),
                int(count) if _num(count) is not None else None,
                _name(item.get("material")),
                _dump(item),
            ),
        )


def insert_materials(conn, sid, doc):
    rows = []
    for source in (doc.get("materials"), (doc.get("render") or {}).get("materials")):
        if isinstance(source, list):
            rows += [m for m in source if isinstance(m, dict)]
    carrier = doc.get("carrier")
    if isinstance(carrier, dict) and isinstance(carrier.get("material"), dict):
        rows.append({"owner": "carrier", **carrier["material"]})
    for item in _packaging_items(doc.get("packaging")):
        if isinstance(item.get("material"), dict):
            rows.append({"owner": "packaging", **item["material"]})
    for k, mat in enumerate(rows):
        r, g, b = _rgb(_first(mat, "base_color", "color", "colour"))
        conn.execute(
            "INSERT INTO materials VALUES (?,?,?,?,?,?,?,?,?)",
            (sid, k, mat.get("owner"), mat.get("name"), r, g, b, _num(mat.get("roughness")), _dump(mat)),
        )


def insert_instances(conn, sid, doc) -> dict:
    names = {c.get("id"): c.get("name") for c in doc.get("classes") or [] if isinstance(c, dict)}
    out = {}
    for inst in doc.get("instances") or []:
        bbox = list(inst.get("bbox") or [None] * 4) + [None] * 4
        T = inst.get("T_cam_obj")
        depth = _num(T[2][3]) if T else None
        iid = int(inst["instance_id"])
        out[iid] = inst
        conn.execute(
            "INSERT INTO instances VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
            (
                sid,
                iid,
                inst.get("object_id"),
                inst.get("category"),
                inst.get("class_id"),
                names.get(inst.get("class_id")),
                inst.get("visible_pixels"),
                _num(inst.get("visible_fraction")),
                *(_num(v) for v in bbox[:4]),
                depth,
                _dump(T),
                _dump(inst.get("T_world_obj")),
            ),
        )
    return out


def insert_grasps(conn, sid, grasps, instances):
    for k, g in enumerate(grasps):
        rect = g.get("rect") or {}
        center = list(rect.get("center_px") or [None, None]) + [None, None]
        T = g.get("T_cam_grasp")
        tilt = math.acos(max(-1.0, min(1.0, float(T[2][2])))) if T else None
        object_id = g.get("object_id") or (instances.get(g.get("instance_id")) or {}).get("object_id")
        conn.execute(
            "INSERT INTO grasps VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
            (
                sid,
                k,
                g.get("instance_id"),
                object_id,
                g.get("grasp_id"),
                _num(g.get("quality")),
                _num(g.get("success_rate")),
                1 if g.get("reachable") else 0,
                None if g.get("reachable") else (g.get("reason") or "unknown"),
                g.get("blocker_instance_id"),
                _num(g.get("width_m")),
                _num(center[0]),
                _num(center[1]),
                _num(rect.get("angle_rad")),
                _num(rect.get("width_px")),
                _num(rect.get("jaw_px")),
                tilt,
                _dump(T),
            ),
        )

"""The SQLite scene index of a dataset (``DATASET/index.sqlite``): the paper's scene database.

Standard library only (sqlite3, json, math): the Blender add-on calls
:func:`add_scene` after writing each scene, and dataset/ reads it for the bias report.

Use::

    conn = open_index(dataset / "index.sqlite")   # creates the tables if needed
    add_scene(conn, annotation)                   # idempotent: replaces that scene's rows
    conn.close()
    rebuild_index(dataset)                        # from scenes/*/annotation.json, atomically

Tables (one row per ...; every table has ``scene_id``; ``*_json`` columns keep the
annotation's own sub-document, so nothing the writer recorded is lost):

``scenes``      scene: index, seeds, counts (instances, objects, packaging, grasps,
                reachable grasps), render engine and samples, library path.
``cameras``     camera of a scene: K (fx, fy, cx, cy), size, preset, position in the
                world (m), distance to the world origin, ``tilt_rad`` (angle between the
                optical axis and straight down, world -z), ``azimuth_rad`` of the camera
                position about the world z axis, ``roll_rad`` of the image x axis.
``lights``      light: type, power (W), colour (r, g, b in 0..1), position (m).
``materials``   one row per material named in the scene: ``owner`` (carrier, packaging,
                object, floor, ...), name, base colour, roughness.
``carriers``    the load carrier: kind/name, inner size (m), wall thickness, colour.
``packaging``   one row per packaging kind: kind, count, material name.
``instances``   instance: object_id, category (object, packaging, carrier), class,
                visible pixels / fraction, bbox, depth of its origin (m).
``grasps``      grasp of an instance: object_id, quality, success rate, reachable flag,
                reason (NULL when reachable), blocker instance, width (m), the 2D
                rectangle (centre, angle, width, jaw in px) and ``approach_tilt_rad``,
                the angle between the approach axis (+z of the grasp frame) and the
                camera's optical axis (0 = straight along the view).

Keys read from the free-form annotation parts (the first one present wins):

- light: ``type``; power from ``power_w``, ``power``, ``energy_w``, ``energy``; colour from
  ``color``, ``colour``, ``color_rgb``; position from ``position``, ``location`` or the
  translation of ``T_world_light``.
- carrier: kind from ``kind``, ``type``, ``name``, ``preset``; inner size from
  ``inner_size_m``, ``size_m``, ``dimensions_m``; ``wall_m`` / ``wall_thickness_m``;
  colour from ``color`` / ``colour`` or its ``material``'s; ``material`` (dict or name).
- packaging: either ``{"items": [...]}`` / ``{"kinds": [...]}`` of dicts or a dict with
  ``kind``/``type``, ``count``, ``material``. ``materials`` lists (at the annotation root
  or in ``render``) of dicts with ``owner``/``name``/``base_color``/``roughness`` are
  stored too.

Concurrency: a connection waits up to 60 s for another writer's lock. Over a network
file system, give each farm machine its own dataset folder (or none) and run
:func:`rebuild_index` once on the merged folder.
"""

from __future__ import annotations

import json
import math
import os
import sqlite3
import tempfile
from pathlib import Path

SCHEMA_VERSION = 1
INDEX_NAME = "index.sqlite"
SCENES_DIR = "scenes"
ANNOTATION_NAME = "annotation.json"

_TABLES = """
CREATE TABLE IF NOT EXISTS scenes (
    scene_id TEXT PRIMARY KEY,
    scene_index INTEGER,
    seed INTEGER,
    scene_seed INTEGER,
    width INTEGER,
    height INTEGER,
    n_instances INTEGER,
    n_objects INTEGER,
    n_packaging INTEGER,
    n_grasps INTEGER,
    n_reachable INTEGER,
    render_engine TEXT,
    render_samples INTEGER,
    library_path TEXT,
    annotation_path TEXT,
    versions_json TEXT,
    render_json TEXT
);
CREATE TABLE IF NOT EXISTS cameras (
    scene_id TEXT NOT NULL,
    camera_index INTEGER NOT NULL,
    preset TEXT,
    width INTEGER, height INTEGER,
    fx REAL, fy REAL, cx REAL, cy REAL,
    x REAL, y REAL, z REAL,
    distance_m REAL,
    tilt_rad REAL,
    azimuth_rad REAL,
    roll_rad REAL,
    clip_near_m REAL, clip_far_m REAL,
    T_world_cam_json TEXT,
    PRIMARY KEY (scene_id, camera_index)
);
CREATE TABLE IF NOT EXISTS lights (
    scene_id TEXT NOT NULL,
    light_index INTEGER NOT NULL,
    type TEXT,
    power_w REAL,
    color_r REAL, color_g REAL, color_b REAL,
    x REAL, y REAL, z REAL,
    light_json TEXT,
    PRIMARY KEY (scene_id, light_index)
);
CREATE TABLE IF NOT EXISTS materials (
    scene_id TEXT NOT NULL,
    material_index INTEGER NOT NULL,
    owner TEXT,
    name TEXT,
    color_r REAL, color_g REAL, color_b REAL,
    roughness REAL,
    material_json TEXT,
    PRIMARY KEY (scene_id, material_index)
);
CREATE TABLE IF NOT EXISTS carriers (
    scene_id TEXT PRIMARY KEY,
    kind TEXT,
    size_x_m REAL, size_y_m REAL, size_z_m REAL,
    wall_m REAL,
    material TEXT,
    color_r REAL, color_g REAL, color_b REAL,
    carrier_json TEXT
);
CREATE TABLE IF NOT EXISTS packaging (
    scene_id TEXT NOT NULL,
    packaging_index INTEGER NOT NULL,
    kind TEXT,
    count INTEGER,
    material TEXT,
    packaging_json TEXT,
    PRIMARY KEY (scene_id, packaging_index)
);
CREATE TABLE IF NOT EXISTS instances (
    scene_id TEXT NOT NULL,
    instance_id INTEGER NOT NULL,
    object_id TEXT,
    category TEXT,
    class_id INTEGER,
    class_name TEXT,
    visible_pixels INTEGER,
    visible_fraction REAL,
    bbox_x REAL, bbox_y REAL, bbox_w REAL, bbox_h REAL,
    depth_m REAL,
    T_cam_obj_json TEXT,
    T_world_obj_json TEXT,
    PRIMARY KEY (scene_id, instance_id)
);
CREATE TABLE IF NOT EXISTS grasps (
    scene_id TEXT NOT NULL,
    grasp_index INTEGER NOT NULL,
    instance_id INTEGER,
    object_id TEXT,
    grasp_id TEXT,
    quality REAL,
    success_rate REAL,
    reachable INTEGER,
    reason TEXT,
    blocker_instance_id INTEGER,
    width_m REAL,
    center_u REAL, center_v REAL,
    angle_rad REAL,
    width_px REAL,
    jaw_px REAL,
    approach_tilt_rad REAL,
    T_cam_grasp_json TEXT,
    PRIMARY KEY (scene_id, grasp_index)
);
CREATE INDEX IF NOT EXISTS grasps_object ON grasps (object_id);
CREATE INDEX IF NOT EXISTS grasps_instance ON grasps (scene_id, instance_id);
CREATE INDEX IF NOT EXISTS instances_object ON instances (object_id);
"""

TABLES = ("scenes", "cameras", "lights", "materials", "carriers", "packaging", "instances", "grasps")


class DatasetIndexError(RuntimeError):
    """The index file cannot be used (other schema version, not SQLite); the message says what to do."""


def open_index(path: str | os.PathLike, timeout_s: float = 60.0) -> sqlite3.Connection:
    """Open (creating if needed) the scene index at ``path``; rows come back as ``sqlite3.Row``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    conn = sqlite3.connect(str(path), timeout=timeout_s)
    conn.row_factory = sqlite3.Row
    try:
        version = conn.execute("PRAGMA user_version").fetchone()[0]
        has_tables = conn.execute("SELECT count(*) FROM sqlite_master WHERE type='table'").fetchone()[0]
    except sqlite3.DatabaseError as err:
        conn.close()
        raise DatasetIndexError(f"{path}: not an SQLite scene index ({err}); delete it and run `python -m bingrasp.dataset index DATASET` to rebuild it") from None
    if has_tables and version != SCHEMA_VERSION:
        conn.close()
        raise DatasetIndexError(f"{path}: scene index schema version {version}, this bingrasp writes {SCHEMA_VERSION}; rebuild it with `python -m bingrasp.dataset index DATASET`")
    with conn:
        conn.executescript(_TABLES)
        conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
    return conn


def add_scene(conn: sqlite3.Connection, annotation: dict, annotation_path: str | None = None) -> str:
    """Insert one scene annotation (schema scene_annotation) into the index; returns its scene_id.

    Idempotent: the scene's old rows in every table are deleted first, in the same
    transaction, so re-adding a scene replaces it.
    """
    sid = str(annotation["scene_id"])
    with conn:
        for table in TABLES:
            conn.execute(f"DELETE FROM {table} WHERE scene_id = ?", (sid,))
        _insert_scene(conn, sid, annotation, annotation_path)
        _insert_camera(conn, sid, annotation.get("camera", {}))
        _insert_lights(conn, sid, annotation.get("lights") or [])
        _insert_carrier(conn, sid, annotation.get("carrier"))
        _insert_packaging(conn, sid, annotation.get("packaging"))
        _insert_materials(conn, sid, annotation)
        instances = _insert_instances(conn, sid, annotation)
        _insert_grasps(conn, sid, annotation.get("grasps") or [], instances)
    return sid


def remove_scene(conn: sqlite3.Connection, scene_id: str) -> None:
    """Delete every row of ``scene_id``."""
    with conn:
        for table in TABLES:
            conn.execute(f"DELETE FROM {table} WHERE scene_id = ?", (scene_id,))


def rebuild_index(dataset_dir: str | os.PathLike, progress=None) -> dict:
    """Rebuild ``DATASET/index.sqlite`` from every ``scenes/*/annotation.json``.

    Written to a temporary file and renamed over the old index, so readers never see
    half an index. A scene whose annotation cannot be read is skipped and listed.
    ``progress`` (optional) wraps the list of annotation paths (e.g. ``tqdm``).
    Returns ``{"path", "scenes", "skipped": [(path, reason), ...]}``.
    """
    root = Path(dataset_dir).expanduser().resolve()
    scenes = root / SCENES_DIR
    if not scenes.is_dir():
        raise FileNotFoundError(f"{root}: not a bingrasp dataset (no {SCENES_DIR}/ folder)")
    paths = sorted(scenes.glob(f"*/{ANNOTATION_NAME}"))
    fd, tmp = tempfile.mkstemp(prefix=f".{INDEX_NAME}.", suffix=".tmp", dir=root)
    os.close(fd)
    os.unlink(tmp)
    skipped = []
    count = 0
    try:
        conn = open_index(tmp)
        try:
            for path in progress(paths) if progress else paths:
                try:
                    doc = json.loads(path.read_text(encoding="utf-8"))
                    if doc.get("format") != "bingrasp.scene_annotation":
                        raise ValueError(f"format tag {doc.get('format')!r} is not bingrasp.scene_annotation")
                    add_scene(conn, doc, str(path.relative_to(root)))
                    count += 1
                except (OSError, ValueError, KeyError, TypeError) as err:
                    skipped.append((str(path), f"{type(err).__name__}: {err}"))
        finally:
            conn.close()
        os.replace(tmp, root / INDEX_NAME)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return {"path": str(root / INDEX_NAME), "scenes": count, "skipped": skipped}


# ---------------------------------------------------------------- helpers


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


def _insert_scene(conn, sid, doc, annotation_path):
    instances = doc.get("instances") or []
    grasps = doc.get("grasps") or []
    render = doc.get("render") or {}
    library = doc.get("library")
    library_path = library.get("path") if isinstance(library, dict) else (library if isinstance(library, str) else None)
    cam = doc.get("camera", {})
    conn.execute(
        "INSERT INTO scenes VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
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
        ),
    )


def _insert_camera(conn, sid, cam):
    K = cam.get("K") or [[None] * 3] * 3
    T = cam.get("T_world_cam")
    angles = camera_angles(T) if T else {}
    clip = cam.get("clip_m") or [None, None]
    conn.execute(
        "INSERT INTO cameras VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
        (
            sid, 0, cam.get("preset"), cam.get("width"), cam.get("height"),
            _num(K[0][0]), _num(K[1][1]), _num(K[0][2]), _num(K[1][2]),
            angles.get("x"), angles.get("y"), angles.get("z"), angles.get("distance_m"),
            angles.get("tilt_rad"), angles.get("azimuth_rad"), angles.get("roll_rad"),
            _num(clip[0]), _num(clip[1]), _dump(T),
        ),
    )


def _insert_lights(conn, sid, lights):
    for k, light in enumerate(lights):
        if not isinstance(light, dict):
            continue
        pos = _xyz(_first(light, "position", "location"))
        if pos[0] is None and light.get("T_world_light"):
            pos = _translation(light["T_world_light"])
        r, g, b = _rgb(_first(light, "color", "colour", "color_rgb"))
        conn.execute(
            "INSERT INTO lights VALUES (?,?,?,?,?,?,?,?,?,?,?)",
            (sid, k, _first(light, "type", "kind"), _num(_first(light, "power_w", "power", "energy_w", "energy")), r, g, b, *pos, _dump(light)),
        )


def _insert_carrier(conn, sid, carrier):
    if not isinstance(carrier, dict) or not carrier:
        return
    size = _xyz(_first(carrier, "inner_size_m", "size_m", "dimensions_m"))
    material = carrier.get("material")
    color = _first(carrier, "color", "colour") or _first(material, "base_color", "color", "colour")
    conn.execute(
        "INSERT INTO carriers VALUES (?,?,?,?,?,?,?,?,?,?,?)",
        (sid, _first(carrier, "kind", "type", "name", "preset"), *size, _num(_first(carrier, "wall_m", "wall_thickness_m")), _name(material), *_rgb(color), _dump(carrier)),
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


def _insert_packaging(conn, sid, packaging):
    for k, item in enumerate(_packaging_items(packaging)):
        count = _first(item, "count", "n", "amount")
        conn.execute(
            "INSERT INTO packaging VALUES (?,?,?,?,?,?)",
            (sid, k, _first(item, "kind", "type", "name"), int(count) if _num(count) is not None else None, _name(item.get("material")), _dump(item)),
        )


def _insert_materials(conn, sid, doc):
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


def _insert_instances(conn, sid, doc) -> dict:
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
                sid, iid, inst.get("object_id"), inst.get("category"), inst.get("class_id"), names.get(inst.get("class_id")),
                inst.get("visible_pixels"), _num(inst.get("visible_fraction")), *(_num(v) for v in bbox[:4]), depth,
                _dump(T), _dump(inst.get("T_world_obj")),
            ),
        )
    return out


def _insert_grasps(conn, sid, grasps, instances):
    for k, g in enumerate(grasps):
        rect = g.get("rect") or {}
        center = list(rect.get("center_px") or [None, None]) + [None, None]
        T = g.get("T_cam_grasp")
        tilt = math.acos(max(-1.0, min(1.0, float(T[2][2])))) if T else None
        object_id = g.get("object_id") or (instances.get(g.get("instance_id")) or {}).get("object_id")
        conn.execute(
            "INSERT INTO grasps VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
            (
                sid, k, g.get("instance_id"), object_id, g.get("grasp_id"), _num(g.get("quality")), _num(g.get("success_rate")),
                1 if g.get("reachable") else 0, None if g.get("reachable") else (g.get("reason") or "unknown"),
                g.get("blocker_instance_id"), _num(g.get("width_m")), _num(center[0]), _num(center[1]),
                _num(rect.get("angle_rad")), _num(rect.get("width_px")), _num(rect.get("jaw_px")), tilt, _dump(T),
            ),
        )

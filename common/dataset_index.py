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
                reachable grasps), render engine and samples, library path, and the
                annotation's ``fill`` block (scene/fill.py): ``fill_volume_fraction``,
                ``fill_height_fraction``, ``fill_packaging_volume_fraction``,
                ``fill_target_volume_fraction`` (NULL where the annotation has none).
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
import os
import sqlite3
import tempfile
from pathlib import Path

from . import dataset_index_rows as rows
from .dataset_index_rows import camera_angles  # noqa: F401  (part of this module's API)

SCHEMA_VERSION = 2  # 2: the scenes' fill columns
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
    render_json TEXT,
    fill_volume_fraction REAL,
    fill_height_fraction REAL,
    fill_packaging_volume_fraction REAL,
    fill_target_volume_fraction REAL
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


class IndexVersionError(DatasetIndexError):
    """The index was written with another schema version (it is derived data: rebuild it from the annotations)."""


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
        raise DatasetIndexError(
            f"{path}: not an SQLite scene index ({err}); delete it and run `python -m bingrasp.dataset index DATASET` to rebuild it"
        ) from None
    if has_tables and version != SCHEMA_VERSION:
        conn.close()
        raise IndexVersionError(
            f"{path}: scene index schema version {version}, this bingrasp writes {SCHEMA_VERSION}; rebuild it with `python -m bingrasp.dataset index DATASET`"
        )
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
        rows.insert_scene(conn, sid, annotation, annotation_path)
        rows.insert_camera(conn, sid, annotation.get("camera", {}))
        rows.insert_lights(conn, sid, annotation.get("lights") or [])
        rows.insert_carrier(conn, sid, annotation.get("carrier"))
        rows.insert_packaging(conn, sid, annotation.get("packaging"))
        rows.insert_materials(conn, sid, annotation)
        instances = rows.insert_instances(conn, sid, annotation)
        rows.insert_grasps(conn, sid, annotation.get("grasps") or [], instances)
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

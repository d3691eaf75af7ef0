"""Bias statistics of a dataset from its SQLite index (common/dataset_index.py).

:func:`collect` reads the index into plain arrays and counts; :func:`warnings_for`
turns them into bias warnings (one object or one shape holding the grasps, parallel-face
grasps, low diversity of camera, light, carrier and packaging, sparse bins); :func:`write_report`
writes plots and report.md / report.html / stats.json (dataset/report.py).

Grasp geometry comes from the grasp library when the dataset names one: a grasp
"closes on parallel faces" when its two contact normals are within
``parallel_face_deg`` of opposite. An object's shape class is the library's
``mesh.shape`` when given, else its fill ratio volume / bounding-box volume
(box-like >= 0.9 > cylinder-like >= 0.6 > rounded >= 0.35 > thin or irregular).
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np

from ..common import dataset_index
from ..common.dataset_layout import INDEX_NAME, DatasetError
from .config import StatsConfig
from .reader import Dataset


def ensure_index(dataset: Dataset, rebuild: bool = False) -> Path:
    """The index path, rebuilt from the annotations when missing, stale (older than an annotation, other scene count) or asked for."""
    path = dataset.root / INDEX_NAME
    dirs = dataset.scene_dirs()
    n_dirs = len(dirs)
    stale = not path.is_file()
    if not stale:
        newest = max((d / "annotation.json").stat().st_mtime for d in dirs) if dirs else 0.0
        stale = newest > path.stat().st_mtime
    if not stale and not rebuild:
        try:
            conn = dataset_index.open_index(path)
        except dataset_index.DatasetIndexError:
            stale = True
        else:
            try:
                stale = conn.execute("SELECT count(*) FROM scenes").fetchone()[0] != n_dirs
            finally:
                conn.close()
    if stale or rebuild:
        summary = dataset_index.rebuild_index(dataset.root)
        dataset.errors.extend(summary["skipped"])
    return path


FILL_COLUMNS = ("volume_fraction", "height_fraction", "packaging_volume_fraction", "target_volume_fraction")
"""The scenes' fill columns (index ``fill_<name>``, the annotation's fill block, scene/fill.py); NULLs are left out."""


def _column(conn, sql, params=()) -> np.ndarray:
    return np.array([r[0] for r in conn.execute(sql, params) if r[0] is not None], dtype=float)


def shape_class(obj: dict) -> str:
    """Shape class of a library object (see module docstring)."""
    mesh = obj.get("mesh", {})
    if mesh.get("shape"):
        return str(mesh["shape"])
    ext, vol = mesh.get("extents_m"), mesh.get("volume_m3")
    if not ext or vol is None or min(ext) <= 0:
        return "unknown"
    fill = vol / float(np.prod(ext))
    if min(ext) / max(ext) < 0.1:
        return "thin"
    return "box-like" if fill >= 0.9 else "cylinder-like" if fill >= 0.6 else "rounded" if fill >= 0.35 else "thin or irregular"


def grasp_geometry(objects: dict, parallel_deg: float) -> dict:
    """(object_id, grasp_id) -> True when the grasp closes on parallel faces."""
    cos_tol = math.cos(math.radians(parallel_deg))
    out = {}
    for oid, obj in objects.items():
        for g in obj.get("grasps", []):
            n1, n2 = (np.asarray(c["normal"], float) for c in g["contacts"])
            denom = np.linalg.norm(n1) * np.linalg.norm(n2)
            out[(oid, g["grasp_id"])] = bool(denom > 0 and -(n1 @ n2) / denom >= cos_tol)
    return out


def collect(dataset: Dataset, cfg: StatsConfig) -> dict:
    """Everything the report shows, as numbers (JSON-friendly apart from numpy arrays)."""
    path = ensure_index(dataset, cfg.rebuild_index)
    conn = dataset_index.open_index(path)
    try:
        s = {"n_scenes": conn.execute("SELECT count(*) FROM scenes").fetchone()[0]}
        if s["n_scenes"] == 0:
            raise DatasetError(f"{dataset.root}: the index holds no scenes; generate some first")
        s["camera_tilt_deg"] = np.degrees(_column(conn, "SELECT tilt_rad FROM cameras"))
        s["camera_distance_m"] = _column(conn, "SELECT distance_m FROM cameras")
        s["camera_azimuth_deg"] = np.degrees(_column(conn, "SELECT azimuth_rad FROM cameras"))
        s["camera_height_m"] = _column(conn, "SELECT z FROM cameras")
        s["camera_xy"] = np.array([[r[0], r[1]] for r in conn.execute("SELECT x, y FROM cameras WHERE x IS NOT NULL")], float).reshape(
            -1, 2
        )
        s["light_power_w"] = _column(conn, "SELECT power_w FROM lights")
        s["light_colors"] = np.array(
            [list(r) for r in conn.execute("SELECT color_r, color_g, color_b FROM lights WHERE color_r IS NOT NULL")], float
        ).reshape(-1, 3)
        s["light_types"] = Counter(r[0] or "unknown" for r in conn.execute("SELECT type FROM lights"))
        s["lights_per_scene"] = _column(conn, "SELECT (SELECT count(*) FROM lights l WHERE l.scene_id = s.scene_id) FROM scenes s")
        s["carrier_kinds"] = Counter(r[0] or "unknown" for r in conn.execute("SELECT kind FROM carriers"))
        s["carrier_colors"] = np.array(
            [list(r) for r in conn.execute("SELECT color_r, color_g, color_b FROM carriers WHERE color_r IS NOT NULL")], float
        ).reshape(-1, 3)
        s["carrier_outer_m"] = np.array(
            [
                sorted((r[0] + 2 * (r[2] or 0.0), r[1] + 2 * (r[2] or 0.0)), reverse=True)
                for r in conn.execute("SELECT size_x_m, size_y_m, wall_m FROM carriers WHERE size_x_m IS NOT NULL AND size_y_m IS NOT NULL")
            ],
            float,
        ).reshape(-1, 2)  # outer length x width (inner size + two walls), as [carrier] footprints_m names them
        s["packaging_kinds"] = Counter(r[0] or "unknown" for r in conn.execute("SELECT kind FROM packaging WHERE coalesce(count, 1) > 0"))
        s["packaging_per_scene"] = _column(conn, "SELECT n_packaging FROM scenes")
        s["objects_per_scene"] = _column(conn, "SELECT n_objects FROM scenes")
        s["instances_per_object"] = Counter(
            r[0] for r in conn.execute("SELECT object_id FROM instances WHERE category = 'object' AND object_id IS NOT NULL")
        )
        s["visible_fraction"] = _column(conn, "SELECT visible_fraction FROM instances WHERE category = 'object'")
        for key in FILL_COLUMNS:
            s[f"fill_{key}"] = _column(conn, f"SELECT fill_{key} FROM scenes")
        rows = conn.execute("SELECT object_id, grasp_id, quality, reachable, reason, approach_tilt_rad, angle_rad FROM grasps").fetchall()
    finally:
        conn.close()
    s["n_grasps"] = len(rows)
    s["n_reachable"] = sum(1 for r in rows if r["reachable"])
    s["quality_all"] = np.array([r["quality"] for r in rows if r["quality"] is not None], float)
    s["quality_reachable"] = np.array([r["quality"] for r in rows if r["reachable"] and r["quality"] is not None], float)
    s["reasons"] = Counter(r["reason"] or "reachable" for r in rows)
    s["approach_tilt_deg"] = np.degrees(
        np.array([r["approach_tilt_rad"] for r in rows if r["reachable"] and r["approach_tilt_rad"] is not None], float)
    )
    s["rect_angle_deg"] = np.degrees(np.array([r["angle_rad"] for r in rows if r["reachable"] and r["angle_rad"] is not None], float))
    s["grasps_per_object"] = Counter(r["object_id"] or "unknown" for r in rows)
    s["reachable_per_object"] = Counter(r["object_id"] or "unknown" for r in rows if r["reachable"])
    try:
        objects = dataset.library_objects
    except DatasetError as err:
        objects, s["library_note"] = {}, str(err)
    if objects:
        geometry = grasp_geometry(objects, cfg.parallel_face_deg)
        known = [(r["object_id"], r["grasp_id"]) for r in rows if r["reachable"] and (r["object_id"], r["grasp_id"]) in geometry]
        s["parallel_reachable"] = sum(geometry[k] for k in known)
        s["geometry_known_reachable"] = len(known)
        shapes = {oid: shape_class(obj) for oid, obj in objects.items()}
        s["object_shapes"] = shapes
        s["reachable_per_shape"] = Counter(shapes.get(r["object_id"], "unknown") for r in rows if r["reachable"])
    else:
        s.setdefault("library_note", "the dataset names no grasp library: grasp geometry and shapes are not analysed")
    return s


def _spread_note(values, name, unit, minimum):
    if len(values) >= 2 and float(np.ptp(values)) < minimum:
        return f"low diversity: {name} spans only {np.ptp(values):.3g} {unit} over {len(values)} scenes (min {values.min():.3g}, max {values.max():.3g})"
    return None


def warnings_for(s: dict, cfg: StatsConfig) -> list[str]:
    """Bias warnings, most important first."""
    out = []
    reach, inst = s["reachable_per_object"], s["instances_per_object"]
    total_reach, total_inst = sum(reach.values()), sum(inst.values())
    if total_reach:
        for oid, n in reach.most_common():
            share = n / total_reach
            inst_share = inst.get(oid, 0) / total_inst if total_inst else 0.0
            if len(inst) > 1 and share > cfg.object_dominance:
                out.append(
                    f"object '{oid}' holds {share:.0%} of the reachable grasps (threshold {cfg.object_dominance:.0%}); a model will learn mostly its grasps"
                )
            elif inst_share and share > cfg.overrepresentation * inst_share:
                out.append(f"object '{oid}' holds {share:.0%} of the reachable grasps but only {inst_share:.0%} of the object instances")
        for oid in sorted(inst):
            if reach.get(oid, 0) == 0:
                out.append(f"object '{oid}' appears {inst[oid]} times but never has a reachable grasp")
    else:
        out.append("no reachable grasps at all: check the reachability settings (approach cone, stroke) or the scene composition")
    if s.get("geometry_known_reachable"):
        share = s["parallel_reachable"] / s["geometry_known_reachable"]
        if share > cfg.parallel_face_share:
            out.append(
                f"{share:.0%} of the reachable grasps close on parallel faces (threshold {cfg.parallel_face_share:.0%}): the data favour parallel-face grasps; add objects with curved or slanted sides"
            )
    shapes = s.get("reachable_per_shape")
    if shapes and total_reach:
        shape, n = shapes.most_common(1)[0]
        if n / total_reach > cfg.object_dominance:
            out.append(f"shape class '{shape}' holds {n / total_reach:.0%} of the reachable grasps ({len(shapes)} shape class(es) in all)")
    if s["n_grasps"] and s["n_reachable"] / s["n_grasps"] < 0.05:
        out.append(
            f"only {s['n_reachable'] / s['n_grasps']:.1%} of the grasps are reachable; most common reason: {s['reasons'].most_common(1)[0][0]}"
        )
    for note in (
        _spread_note(s["camera_tilt_deg"], "camera tilt", "deg", 5.0),
        _spread_note(s["camera_distance_m"], "camera distance", "m", 0.05),
        _spread_note(s["light_power_w"], "light power", "W", 1.0),
    ):
        if note:
            out.append(note)
    if len(s["light_colors"]) >= 2 and float(s["light_colors"].std(axis=0).max()) < 0.01:
        out.append("low diversity: every light has the same colour")
    if s["n_scenes"] >= 2 and len(s["carrier_kinds"]) == 1:
        out.append(f"low diversity: one carrier kind only ({next(iter(s['carrier_kinds']))})")
    if s["n_scenes"] >= 2 and not s["packaging_kinds"]:
        out.append("no packaging material in any scene")
    fill = s.get("fill_volume_fraction")
    if fill is not None and len(fill) and float(fill.max()) < cfg.sparse_fill:
        out.append(
            f"bins are sparse: the objects fill at most {fill.max():.1%} of the carrier's inner volume over {len(fill)} scenes "
            f"(median {np.median(fill):.1%}, threshold {cfg.sparse_fill:.0%}); raise [objects] total_count or fill_fraction"
        )
    return out


def write_report(dataset: Dataset, out: Path, cfg: StatsConfig, contact_sheet: str | None = None, balance=None) -> dict:
    """Collect, warn, plot and write the report under ``out`` with its imbalance figures and rebalance config
    (dataset/balance.py, dataset/rebalance.py; ``balance``: a BalanceConfig or None for the defaults);
    returns paths, warnings, the figures and the rebalance config's path."""
    from . import rebalance
    from .balance import BalanceConfig, figures
    from .report import render_report

    balance = balance or BalanceConfig()
    s = collect(dataset, cfg)
    warnings = warnings_for(s, cfg)
    base, base_source = rebalance.dataset_scene_config(dataset.root)
    hists = figures(s, base, balance)
    Path(out).mkdir(parents=True, exist_ok=True)
    written = rebalance.write_for_report(dataset, Path(out), s, hists, base, base_source, balance)
    return render_report(dataset, Path(out), s, warnings, cfg, contact_sheet, {"figures": hists, "rebalance": written})

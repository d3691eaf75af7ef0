"""Where things are in a written bingrasp dataset, and reading its scenes (numpy + stdlib).

Layout::

    DATASET/
      dataset.json              run metadata: seed, library, versions, scene count
      config.toml               the scene config the run used
      index.sqlite              the scene database (see common/dataset_index.py)
      scenes/<scene_id>/
        annotation.json         schemas/scene_annotation.schema.json
        rgb.png                 8-bit RGB
        depth.npy               float32 z-depth in metres (OpenCV camera z), 0 = no surface
        depth_mm.png            16-bit depth, scale in annotation.files.depth_png_scale_m
        instances.png           16-bit instance ids (0 = background)
        classes.png             16-bit class ids

A scene folder is complete when its annotation.json exists: writers put it last
(atomically), so readers skip scene folders without one.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

SCENES_DIR = "scenes"
ANNOTATION_NAME = "annotation.json"
DATASET_META = "dataset.json"
INDEX_NAME = "index.sqlite"
ANNOTATION_FORMAT = "bingrasp.scene_annotation"


class DatasetError(ValueError):
    """A dataset or scene cannot be read; the message names the file and the fix."""


def scene_id(index: int) -> str:
    """The folder name of scene ``index``."""
    return f"scene_{index:06d}"


def scene_dirs(dataset: str | Path) -> list[Path]:
    """Complete scene folders (those with an annotation.json), sorted by name."""
    root = Path(dataset).expanduser().resolve()
    scenes = root / SCENES_DIR
    if not scenes.is_dir():
        raise DatasetError(f"{root}: not a bingrasp dataset (no {SCENES_DIR}/ folder); generate one with headless/generate.py --out {root}")
    return sorted(p.parent for p in scenes.glob(f"*/{ANNOTATION_NAME}"))


def load_annotation(scene_dir: str | Path) -> dict:
    """The parsed annotation.json of a scene folder."""
    path = Path(scene_dir) / ANNOTATION_NAME
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DatasetError(f"{path}: missing; the scene is incomplete, rerun the generator to finish it") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise DatasetError(f"{path}: corrupt JSON ({err}); delete the scene folder and rerun the generator") from None
    if doc.get("format") != ANNOTATION_FORMAT:
        raise DatasetError(f"{path}: not a bingrasp scene annotation (format {doc.get('format')!r})")
    return doc


def scene_file(scene_dir: str | Path, annotation: dict, key: str) -> Path:
    """The checked path of file ``key`` (rgb, depth, instance_mask, ...) of a scene."""
    name = annotation.get("files", {}).get(key)
    if not name:
        raise DatasetError(f"{Path(scene_dir).resolve() / ANNOTATION_NAME}: no '{key}' file listed")
    return _checked_file(scene_dir, name, key, annotation.get("scene_id"))


def _checked_file(scene_dir: str | Path, name: str, key: str, scene_id) -> Path:
    """``scene_dir / name``, refused when it leaves the scene folder or is missing (``key``: what the annotation calls it)."""
    scene_dir = Path(scene_dir).resolve()
    path = (scene_dir / name).resolve()
    if path.parent != scene_dir:
        raise DatasetError(f"{scene_dir / ANNOTATION_NAME}: file {name!r} for '{key}' is outside the scene folder; refusing it")
    if not path.is_file():
        raise DatasetError(f"{path}: missing ('{key}' of scene {scene_id}); rerun the generator for this scene")
    return path


def load_depth(scene_dir: str | Path, annotation: dict, sensor: str | None = None) -> np.ndarray:
    """The scene's float32 z-depth in metres, shape (height, width); 0 where no surface.

    ``sensor``: instead the reading of that sensor model written beside it (``files.sensor_depth``, scene/sensor_depth.py).
    """
    if sensor is None:
        path = scene_file(scene_dir, annotation, "depth")
    else:
        written = annotation.get("files", {}).get("sensor_depth") or {}
        if sensor not in written:
            raise DatasetError(
                f"{Path(scene_dir) / ANNOTATION_NAME}: no reading of sensor {sensor!r} written (has: {', '.join(written) or 'none'}); "
                "generate with [camera] sensor_depth = [...] naming it"
            )
        path = _checked_file(scene_dir, written[sensor], f"sensor_depth {sensor}", annotation.get("scene_id"))
    if path.suffix != ".npy":
        raise DatasetError(f"{path}: lossless depth is read from .npy here; regenerate the scene with depth_format = 'npy'")
    depth = np.load(path, allow_pickle=False)
    cam = annotation["camera"]
    if depth.shape != (cam["height"], cam["width"]):
        raise DatasetError(f"{path}: shape {depth.shape} does not match the camera's {cam['height']}x{cam['width']}")
    return depth.astype(np.float32, copy=False)

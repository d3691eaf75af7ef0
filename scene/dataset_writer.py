"""The dataset on disk (no bpy): scene folders written atomically, run metadata, the SQLite index.

A scene is built in a hidden temporary folder ``scenes/.tmp-<scene_id>-<pid>`` (its
annotation.json written last) and renamed to ``scenes/<scene_id>`` in one step, so a
scene folder either exists complete or not at all; a rerun skips complete scenes and
removes the leftovers of killed runs. The index (common/dataset_index.py) is derived
data: each scene is added after its rename, and :meth:`DatasetStore.sync_index`
adds scenes that a killed run wrote but did not index.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sqlite3
from pathlib import Path

import numpy as np

from ..common import dataset_index, png
from ..common.atomic import write_bytes_atomic, write_json_atomic, write_text_atomic
from ..common.dataset_layout import ANNOTATION_NAME, DATASET_META, INDEX_NAME, SCENES_DIR, scene_id

CONFIG_NAME = "config.toml"


class DatasetStoreError(RuntimeError):
    """The output folder cannot take this run (another run's dataset); the message says what to do."""


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def encode_depth_mm(depth_m: np.ndarray, scale_m: float) -> np.ndarray:
    """16-bit depth counts (``scale_m`` metres each, 0 = no surface; clipped at 65535)."""
    counts = np.round(np.asarray(depth_m, dtype=np.float64) / scale_m)
    return np.clip(counts, 0, 65535).astype(np.uint16)


class DatasetStore:
    """One dataset folder: ``root/dataset.json``, ``config.toml``, ``index.sqlite`` and ``scenes/``."""

    def __init__(self, root: str | Path):
        self.root = Path(root).expanduser().resolve()
        self.scenes = self.root / SCENES_DIR

    # ------------------------------------------------------------ run metadata
    def open_run(self, meta: dict, config_toml: str) -> None:
        """Start or continue a run; refuse a folder that holds a dataset of another seed or config."""
        self.scenes.mkdir(parents=True, exist_ok=True)
        config_hash = hashlib.sha256(config_toml.encode("utf-8")).hexdigest()
        meta = dict(meta, config_sha256=config_hash)
        path = self.root / DATASET_META
        if path.is_file():
            try:
                old = json.loads(path.read_text(encoding="utf-8"))
            except json.JSONDecodeError:
                old = {}
            for key in ("seed", "config_sha256", "library_sha256"):
                if key in old and old[key] != meta.get(key):
                    raise DatasetStoreError(
                        f"{self.root}: holds a dataset with another {key.replace('_sha256', '')} ({old[key]!r} vs {meta.get(key)!r}); "
                        "use a new --out folder, or the same seed, config and library to continue it"
                    )
            meta = {**old, **meta, "scene_count": max(int(old.get("scene_count", 0)), int(meta.get("scene_count", 0)))}
        write_text_atomic(self.root / CONFIG_NAME, config_toml)
        write_json_atomic(path, meta)

    # ------------------------------------------------------------ scenes
    def scene_dir(self, index: int) -> Path:
        return self.scenes / scene_id(index)

    def is_complete(self, index: int) -> bool:
        return (self.scene_dir(index) / ANNOTATION_NAME).is_file()

    def begin_scene(self, index: int) -> Path:
        """A fresh temporary folder for scene ``index``; stale ones of dead runs are removed."""
        sid = scene_id(index)
        for old in self.scenes.glob(f".tmp-{sid}-*"):
            pid = old.name.rsplit("-", 1)[-1]
            if not pid.isdigit() or int(pid) == os.getpid() or not _pid_alive(int(pid)):
                shutil.rmtree(old, ignore_errors=True)
        final = self.scene_dir(index)
        if final.exists() and not (final / ANNOTATION_NAME).is_file():
            shutil.rmtree(final, ignore_errors=True)  # a folder without annotation is not a scene
        tmp = self.scenes / f".tmp-{sid}-{os.getpid()}"
        tmp.mkdir(parents=True)
        return tmp

    def write_arrays(
        self, tmp: Path, depth_m, instance_mask, class_mask, depth_scale_m: float, level: int = 3, sensor_depths: dict | None = None
    ) -> None:
        """depth.npy (float32 m), depth_mm.png, instances.png and classes.png (16-bit) into ``tmp``;
        ``sensor_depths`` ({file name: float32 (H, W) m}) beside them (scene/sensor_depth.py)."""
        depth = np.asarray(depth_m, dtype=np.float32)
        for name, array in {"depth.npy": depth, **(sensor_depths or {})}.items():
            with open(tmp / name, "wb") as handle:
                np.save(handle, np.asarray(array, dtype=np.float32), allow_pickle=False)
        write_bytes_atomic(tmp / "depth_mm.png", png.encode_png(encode_depth_mm(depth, depth_scale_m), level))
        write_bytes_atomic(tmp / "instances.png", png.encode_png(np.asarray(instance_mask).astype(np.uint16), level))
        write_bytes_atomic(tmp / "classes.png", png.encode_png(np.asarray(class_mask).astype(np.uint16), level))

    def commit_scene(self, tmp: Path, index: int, annotation: dict) -> Path:
        """Write the annotation last, rename the folder into place, add the scene to the index."""
        write_json_atomic(tmp / ANNOTATION_NAME, annotation)
        final = self.scene_dir(index)
        if final.exists():  # another process finished the same scene meanwhile: keep theirs
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            os.replace(tmp, final)
        self.index_scene(annotation)
        return final

    def abandon_scene(self, tmp: Path) -> None:
        shutil.rmtree(tmp, ignore_errors=True)

    # ------------------------------------------------------------ index
    def index_scene(self, annotation: dict) -> None:
        conn = dataset_index.open_index(self.root / INDEX_NAME)
        try:
            dataset_index.add_scene(conn, annotation, f"{SCENES_DIR}/{annotation['scene_id']}/{ANNOTATION_NAME}")
        finally:
            conn.close()

    def sync_index(self) -> int:
        """Add complete scenes missing from the index (a run killed between rename and insert); returns how many.

        An index of another schema version (an older bingrasp's) is rebuilt from the annotations first."""
        try:
            conn = dataset_index.open_index(self.root / INDEX_NAME)
        except dataset_index.IndexVersionError:
            dataset_index.rebuild_index(self.root)
            conn = dataset_index.open_index(self.root / INDEX_NAME)
        try:
            have = {row[0] for row in conn.execute("SELECT scene_id FROM scenes")}
            added = 0
            for path in sorted(self.scenes.glob(f"*/{ANNOTATION_NAME}")):
                if path.parent.name in have or path.parent.name.startswith("."):
                    continue
                doc = json.loads(path.read_text(encoding="utf-8"))
                dataset_index.add_scene(conn, doc, str(path.relative_to(self.root)))
                added += 1
            return added
        except sqlite3.DatabaseError as err:
            raise DatasetStoreError(
                f"{self.root / INDEX_NAME}: {err}; delete it and run `python -m bingrasp.dataset index {self.root}`"
            ) from None
        finally:
            conn.close()

"""Reading a written bingrasp dataset: its scenes, their images, and the grasp library it names.

Images come back as numpy arrays: RGB (H, W, 3) uint8 in RGB order, depth (H, W)
float32 z-depth in metres (0 = no surface), masks (H, W) uint16. The library is looked
up, in order, from the ``library`` argument, ``dataset.json``'s ``library.path`` and the
first scene's ``annotation.library.path``; a relative path is taken relative to the
dataset folder.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import cv2
import numpy as np

from ..common import dataset_layout
from ..common.dataset_layout import DatasetError
from ..common.library import GraspLibrary, LibraryError


@dataclass
class Scene:
    """One complete scene folder and its annotation."""

    dir: Path
    annotation: dict

    @property
    def scene_id(self) -> str:
        return str(self.annotation["scene_id"])

    @property
    def width(self) -> int:
        return int(self.annotation["camera"]["width"])

    @property
    def height(self) -> int:
        return int(self.annotation["camera"]["height"])

    @property
    def K(self) -> np.ndarray:
        return np.asarray(self.annotation["camera"]["K"], dtype=float)

    @property
    def T_world_cam(self) -> np.ndarray:
        return np.asarray(self.annotation["camera"]["T_world_cam"], dtype=float)

    def path(self, key: str) -> Path:
        return dataset_layout.scene_file(self.dir, self.annotation, key)

    def has(self, key: str) -> bool:
        try:
            self.path(key)
        except DatasetError:
            return False
        return True

    def _png(self, key: str, flags=cv2.IMREAD_UNCHANGED) -> np.ndarray:
        path = self.path(key)
        image = cv2.imread(str(path), flags)
        if image is None:
            raise DatasetError(f"{path}: not a readable image ('{key}' of scene {self.scene_id}); rerun the generator for this scene")
        if image.shape[:2] != (self.height, self.width):
            raise DatasetError(f"{path}: size {image.shape[1]}x{image.shape[0]} does not match the camera's {self.width}x{self.height}")
        return image

    def rgb(self) -> np.ndarray:
        return cv2.cvtColor(self._png("rgb", cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)

    def depth(self) -> np.ndarray:
        return dataset_layout.load_depth(self.dir, self.annotation)

    def instance_mask(self) -> np.ndarray:
        mask = self._png("instance_mask")
        if mask.ndim != 2:
            raise DatasetError(f"{self.path('instance_mask')}: instance mask must be a single-channel 16-bit PNG")
        return mask.astype(np.uint16, copy=False)

    def class_mask(self) -> np.ndarray:
        return self._png("class_mask").astype(np.uint16, copy=False)

    def instances(self, category: str | None = None) -> list[dict]:
        return [i for i in self.annotation.get("instances", []) if category is None or i.get("category") == category]


@dataclass
class Dataset:
    """A dataset folder opened for reading. ``errors`` collects scenes that could not be read."""

    root: Path
    library_override: str | None = None
    errors: list = field(default_factory=list)
    skipped_objects: list = field(default_factory=list)  # [(object_id, message)] library objects that cannot be read

    def __post_init__(self):
        self.root = Path(self.root).expanduser().resolve()
        dataset_layout.scene_dirs(self.root)  # raises a clear error when it is no dataset

    @cached_property
    def meta(self) -> dict:
        path = self.root / dataset_layout.DATASET_META
        if not path.is_file():
            return {}
        try:
            return json.loads(path.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise DatasetError(f"{path}: corrupt JSON ({err}); rerun the generator to rewrite it") from None

    def scene_dirs(self) -> list[Path]:
        return dataset_layout.scene_dirs(self.root)

    def scenes(self, limit: int | None = None, only: list[str] | None = None):
        """Yield readable scenes in name order; unreadable ones go to ``errors`` and are skipped."""
        count = 0
        for scene_dir in self.scene_dirs():
            if only and scene_dir.name not in only:
                continue
            if limit is not None and count >= limit:
                return
            try:
                yield Scene(scene_dir, dataset_layout.load_annotation(scene_dir))
                count += 1
            except DatasetError as err:
                self.errors.append((scene_dir.name, str(err)))

    def library_path(self) -> Path | None:
        """The grasp library folder this dataset names, or None."""
        candidates = [self.library_override]
        lib = self.meta.get("library")
        candidates.append(lib.get("path") if isinstance(lib, dict) else lib)
        if not any(candidates):
            for scene_dir in self.scene_dirs()[:1]:
                lib = dataset_layout.load_annotation(scene_dir).get("library")
                candidates.append(lib.get("path") if isinstance(lib, dict) else lib)
        for cand in candidates:
            if cand:
                path = Path(cand).expanduser()
                return path if path.is_absolute() else (self.root / path).resolve()
        return None

    @cached_property
    def library(self) -> GraspLibrary | None:
        """The grasp library, or None when the dataset names none (raises if it names a missing one)."""
        path = self.library_path()
        if path is None:
            return None
        try:
            return GraspLibrary(path)
        except LibraryError as err:
            raise DatasetError(f"{self.root}: its grasp library cannot be read ({err}); pass --library PATH") from None

    @cached_property
    def library_objects(self) -> dict:
        """object_id -> parsed library object document ({} without a library).

        An object that cannot be read (or that the index lists as unreadable) is left
        out, named in ``skipped_objects`` and in ``errors`` (so a batch reports it).
        """
        lib = self.library
        if lib is None:
            return {}
        out = {}
        for item in lib.index.get("unreadable", []):
            self.skipped_objects.append((Path(item["file"]).stem, f"{lib.root / item['file']}: {item['reason']}"))
        for entry in lib.entries():
            try:
                out[entry.object_id] = lib.load_object(entry.object_id)
            except LibraryError as err:
                self.skipped_objects.append((entry.object_id, str(err)))
        self.errors.extend((f"library object {oid}", f"skipped: {message}") for oid, message in self.skipped_objects)
        return out

    def object_ids(self) -> list[str]:
        """Object ids in a stable order: the library's, then any other ids the scenes use (sorted)."""
        ids = list(self.library_objects) if self.library is not None else []
        seen = set(ids)
        extra = set()
        for scene in self.scenes():
            for inst in scene.instances("object"):
                if inst.get("object_id") and inst["object_id"] not in seen:
                    extra.add(inst["object_id"])
        return ids + sorted(extra)

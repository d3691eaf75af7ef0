"""``rescore``: every scene grasp of a written dataset scored again from the library's trials, by a named index.

Nothing is rendered again. Every library grasp is scored first (a bad index or user
function stops the run before any file is written); then each scene's annotation.json
gets the new value in ``--out-field`` (``quality``, or ``quality_<name>`` beside it) and
``quality_index[<field>] = {name, rescored_at, library}``, and is written back atomically
(temporary file, then rename); every other field and every grasp id stay as they were.
A grasp whose object or grasp id the library lacks (or whose object's mesh differs from
the one the scene was made with) is left unchanged and reported; a scene whose annotation
is broken is reported and skipped. A scene already holding the values is not written
again, so a rerun changes nothing. index.sqlite, when present, is updated scene by scene.
"""

from __future__ import annotations

import datetime
import re
import sqlite3
from dataclasses import dataclass, field
from pathlib import Path

from ..common import dataset_index, schemas
from ..common.atomic import write_json_atomic
from ..common.dataset_layout import ANNOTATION_NAME, INDEX_NAME, SCENES_DIR, DatasetError, load_annotation, scene_dirs
from ..common.library import GraspLibrary, LibraryError
from ..common.quality_indices import QualityIndex, resolve
from .reader import Dataset

OUT_FIELD = re.compile(r"^quality(_[a-z0-9_]{1,64})?$")


class RescoreError(ValueError):
    """A bad argument of the rescore (the message names it and the fix)."""


@dataclass
class LibraryScores:
    """Every library grasp scored by one index: (object_id, grasp_id) -> quality; mesh sha256 per object."""

    scores: dict = field(default_factory=dict)
    meshes: dict = field(default_factory=dict)
    unreadable: dict = field(default_factory=dict)  # object_id -> why it cannot be read


@dataclass
class RescoreResult:
    """What a rescore did; ``left`` holds (scene_id, object_id, grasp_id, reason), ``failed`` (scene_id, reason)."""

    index: str
    out_field: str
    scenes_rescored: int = 0
    scenes_current: int = 0
    grasps_rescored: int = 0
    left: list = field(default_factory=list)
    failed: list = field(default_factory=list)
    index_problem: str | None = None

    @property
    def complete(self) -> bool:
        """True when nothing was left unchanged."""
        return not self.left and not self.failed and self.index_problem is None

    def summary(self) -> str:
        return (
            f"rescore {self.index} -> {self.out_field}: scenes rescored {self.scenes_rescored} ({self.scenes_current} already current), "
            f"grasps rescored {self.grasps_rescored}, grasps left {len(self.left)}, scenes failed {len(self.failed)}"
        )


def score_library(library: GraspLibrary, index: QualityIndex) -> LibraryScores:
    """Score every grasp of every readable object; raises QualityIndexError on the first grasp the index refuses."""
    out = LibraryScores()
    for item in library.index.get("unreadable", []):
        out.unreadable[Path(str(item.get("file", ""))).stem] = str(item.get("reason", "unreadable"))
    for entry in library.entries():
        try:
            doc = library.load_object(entry.object_id)
        except LibraryError as err:
            out.unreadable[entry.object_id] = str(err)
            continue
        out.meshes[entry.object_id] = doc["mesh"]["sha256"]
        for grasp in doc["grasps"]:
            gid = str(grasp["grasp_id"])
            out.scores[(entry.object_id, gid)] = index.score(grasp, f"{entry.object_id}/{gid}")
    return out


def _missing_reason(annotation: dict, object_id, grasp_id, lib: LibraryScores) -> str | None:
    if not object_id:
        return "no object id (neither the grasp nor its instance names one)"
    if object_id in lib.unreadable:
        return f"library object cannot be read ({lib.unreadable[object_id]})"
    if object_id not in lib.meshes:
        return "object not in the library"
    drawn = ((annotation.get("library") or {}).get("objects") or {}).get(object_id)
    if isinstance(drawn, str) and drawn != lib.meshes[object_id]:
        return f"the library's mesh of the object (sha256 {lib.meshes[object_id][:12]}) is not the scene's ({drawn[:12]})"
    if (object_id, grasp_id) not in lib.scores:
        return "grasp id not in the library"
    return None


def rescore_annotation(annotation: dict, lib: LibraryScores, out_field: str, record: dict) -> tuple[bool, int, list]:
    """Put the new values into ``annotation`` (in place): (changed, grasps rescored, [(object_id, grasp_id, reason)] left)."""
    object_of = {i.get("instance_id"): i.get("object_id") for i in annotation.get("instances", [])}
    changed, rescored, left = False, 0, []
    for grasp in annotation["grasps"]:
        object_id = grasp.get("object_id") or object_of.get(grasp.get("instance_id"))
        grasp_id = grasp["grasp_id"]
        reason = _missing_reason(annotation, object_id, grasp_id, lib)
        if reason:
            left.append((object_id, grasp_id, reason))
            continue
        value = lib.scores[(object_id, grasp_id)]
        if grasp.get(out_field) != value:
            grasp[out_field] = value
            changed = True
        rescored += 1
    indices = annotation.get("quality_index")
    old = indices.get(out_field) if isinstance(indices, dict) else None
    stale = not isinstance(old, dict) or old.get("name") != record["name"] or old.get("library") != record["library"]
    if stale and (rescored or not left):  # a scene none of whose grasps could be scored keeps its old record
        changed = True
    if changed:
        annotation["quality_index"] = {**(indices if isinstance(indices, dict) else {}), out_field: dict(record)}
    return changed, rescored, left


def _library_label(root: Path, library_root: Path) -> str:
    try:
        return library_root.relative_to(root).as_posix() or "."
    except ValueError:
        return str(library_root)


def _open_index(root: Path, result: RescoreResult):
    path = root / INDEX_NAME
    if not path.is_file():
        return None
    try:
        return dataset_index.open_index(path)
    except (dataset_index.DatasetIndexError, sqlite3.Error) as err:
        result.index_problem = f"{path}: not updated ({err}); run `python -m bingrasp.dataset index {root}` after fixing it"
        return None


def rescore_dataset(
    dataset: str | Path, index_name: str, library: str | None = None, out_field: str = "quality", progress=None, now=None
) -> RescoreResult:
    """Rescore every scene of ``dataset`` with the index ``index_name`` from ``library`` (default: the dataset's).

    ``now``: the UTC ``datetime`` written as ``rescored_at`` (default: the current time).
    Raises (before writing anything) RescoreError, QualityIndexError, DatasetError or LibraryError.
    """
    if not isinstance(out_field, str) or not OUT_FIELD.match(out_field):
        raise RescoreError(
            f"--out-field {out_field!r}: use 'quality' or 'quality_<name>' (lower case, digits, _), so no other grasp field is overwritten"
        )
    index = resolve(index_name)
    ds = Dataset(Path(dataset), library_override=library)
    if ds.library is None:
        raise DatasetError(f"{ds.root}: names no grasp library; pass --library PATH")
    lib = score_library(ds.library, index)
    stamp = (now or datetime.datetime.now(datetime.UTC)).strftime("%Y-%m-%dT%H:%M:%SZ")
    record = {"name": index.name, "rescored_at": stamp, "library": _library_label(ds.root, ds.library.root)}
    result = RescoreResult(index.name, out_field)
    conn = _open_index(ds.root, result)
    dirs = [d for d in scene_dirs(ds.root) if not d.name.startswith(".")]
    try:
        for scene_dir in progress(dirs) if progress else dirs:
            _rescore_scene(ds.root, scene_dir, lib, out_field, record, result, conn)
    finally:
        if conn is not None:
            conn.close()
    return result


def _rescore_scene(root: Path, scene_dir: Path, lib: LibraryScores, out_field: str, record: dict, result: RescoreResult, conn) -> None:
    path = scene_dir / ANNOTATION_NAME
    try:
        doc = load_annotation(scene_dir)
        problems = schemas.find_errors(doc, schemas.SCENE_ANNOTATION)
        if problems:
            raise DatasetError(f"{path}: field {problems[0][0]}: {problems[0][1]}; fix it or regenerate the scene (left unchanged)")
    except DatasetError as err:
        result.failed.append((scene_dir.name, str(err)))
        return
    changed, rescored, left = rescore_annotation(doc, lib, out_field, record)
    result.left += [(scene_dir.name, *item) for item in left]
    result.grasps_rescored += rescored
    if changed:
        schemas.validate(doc, schemas.SCENE_ANNOTATION, str(path))  # never write what the readers would refuse
        write_json_atomic(path, doc)
        result.scenes_rescored += 1
    else:
        result.scenes_current += 1
    if conn is not None and result.index_problem is None:  # also for current scenes: a rerun mends a run stopped before this
        try:
            dataset_index.add_scene(conn, doc, f"{SCENES_DIR}/{scene_dir.name}/{ANNOTATION_NAME}")
        except sqlite3.Error as err:
            result.index_problem = (
                f"{root / INDEX_NAME}: not updated from {scene_dir.name} on ({err}); run `python -m bingrasp.dataset index {root}`"
            )


__all__ = ["LibraryScores", "RescoreError", "RescoreResult", "rescore_annotation", "rescore_dataset", "score_library"]

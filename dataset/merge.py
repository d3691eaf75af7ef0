"""Merging a dataset's scenes into another (``python -m bingrasp.dataset merge SRC DST``).

For extra scenes made in their own folder (a farm machine's shard, or the scenes of the
report's rebalance config, generated with ``--start`` past DST's last scene): every complete
scene folder of SRC is copied into DST/scenes (into a hidden temporary folder, then renamed, so
a scene is there whole or not at all) and added to DST's index. Refused, before anything is
copied: another grasp library (its index's sha256 differs), or a scene id DST already holds
with another annotation (the same annotation is skipped, so a rerun copies only what is left).
DST's dataset.json records each merge under ``merged`` and its scene_count covers every scene.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from ..common.atomic import write_json_atomic
from ..common.dataset_layout import ANNOTATION_NAME, DATASET_META, SCENES_DIR, DatasetError, scene_dirs
from ..scene.dataset_writer import DatasetStore


def _meta(root: Path) -> dict:
    path = root / DATASET_META
    if not path.is_file():
        raise DatasetError(f"{root}: no {DATASET_META}; is it a bingrasp dataset folder?")
    return json.loads(path.read_text(encoding="utf-8"))


def merge_datasets(src: str | Path, dst: str | Path) -> dict:
    """Copy SRC's complete scenes into DST and index them; returns {"copied", "skipped", "scene_count"}."""
    src, dst = Path(src).expanduser().resolve(), Path(dst).expanduser().resolve()
    if src == dst:
        raise DatasetError(f"{src}: merging a dataset into itself; name another destination")
    src_meta, dst_meta = _meta(src), _meta(dst)
    a, b = src_meta.get("library_sha256"), dst_meta.get("library_sha256")
    if a and b and a != b:
        raise DatasetError(
            f"{src}: its grasp library differs from {dst}'s (library_sha256 {a[:12]} vs {b[:12]}); "
            f"generate the extra scenes with --library {dst / 'library'} (the destination's library)"
        )
    todo, skipped, clashes = [], [], []
    for folder in (d for d in scene_dirs(src) if not d.name.startswith(".")):
        target = dst / SCENES_DIR / folder.name
        if not (target / ANNOTATION_NAME).is_file():
            todo.append(folder)
        elif (target / ANNOTATION_NAME).read_bytes() == (folder / ANNOTATION_NAME).read_bytes():
            skipped.append(folder.name)
        else:
            clashes.append(folder.name)
    if clashes:
        raise DatasetError(
            f"{dst}: already holds other scenes named {', '.join(clashes[:5])}{' ...' if len(clashes) > 5 else ''} "
            f"({len(clashes)} in all); generate the extra scenes with --start {int(dst_meta.get('scene_count', 0))} "
            "(past the destination's last scene); nothing was copied"
        )
    store = DatasetStore(dst)
    for folder in todo:
        tmp = dst / SCENES_DIR / f".tmp-{folder.name}-{os.getpid()}"
        shutil.rmtree(tmp, ignore_errors=True)
        shutil.copytree(folder, tmp)
        os.replace(tmp, dst / SCENES_DIR / folder.name)
    store.sync_index()
    count = max([int(dst_meta.get("scene_count", 0))] + [int(d.name.rsplit("_", 1)[-1]) + 1 for d in scene_dirs(dst)])
    record = {"from": str(src), "scenes": len(todo), "seed": src_meta.get("seed"), "config_sha256": src_meta.get("config_sha256")}
    merged = list(dst_meta.get("merged", [])) + ([record] if todo else [])
    write_json_atomic(dst / DATASET_META, {**dst_meta, "scene_count": count, "merged": merged})
    return {"copied": len(todo), "skipped": len(skipped), "scene_count": count}


__all__ = ["merge_datasets"]

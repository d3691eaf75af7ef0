"""Train/validation splits by scene and by object (held-out objects), fixed by a seed.

Image-wise: a fraction of the scenes is kept for validation. Object-wise: a fraction of
the object ids is held out: their grasps and pixels never teach the network (masked
out of the loss in training scenes) and they are evaluated in every scene they appear
in. The split is written as ``split.json`` beside the model.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..common.atomic import write_json_atomic
from ..common.seeding import derive_rng
from .data import SceneInfo

SPLIT_NAME = "split.json"


def make_split(scenes: list[SceneInfo], val_fraction: float, heldout_fraction: float, seed: int) -> dict:
    """A split of ``scenes`` and their objects; the same seed and scenes give the same split."""
    if not 0 <= val_fraction < 1 or not 0 <= heldout_fraction < 1:
        raise ValueError(f"val_fraction and heldout_fraction must be in [0, 1), got {val_fraction}, {heldout_fraction}")
    ids = sorted(s.scene_id for s in scenes)
    objects = sorted({o for s in scenes for o in s.objects})
    rng = derive_rng(seed, "split")
    order = [ids[i] for i in rng.permutation(len(ids))]
    n_val = min(max(int(round(val_fraction * len(ids))), 1 if val_fraction > 0 else 0), len(ids) - 1)
    obj_order = [objects[i] for i in rng.permutation(len(objects))]
    n_held = int(round(heldout_fraction * len(objects)))
    if heldout_fraction > 0 and len(objects) >= 2:
        n_held = min(max(n_held, 1), len(objects) - 1)
    else:
        n_held = 0
    return {
        "format": "bingrasp.ggcnn_split",
        "version": "1.0",
        "seed": int(seed),
        "val_fraction": val_fraction,
        "heldout_fraction": heldout_fraction,
        "train_scenes": sorted(order[n_val:]),
        "val_scenes": sorted(order[:n_val]),
        "train_objects": sorted(obj_order[n_held:]),
        "heldout_objects": sorted(obj_order[:n_held]),
    }


def write_split(folder: str | Path, split: dict) -> Path:
    """Write ``split.json`` into ``folder`` atomically."""
    return write_json_atomic(Path(folder) / SPLIT_NAME, split)


def read_split(folder: str | Path) -> dict:
    """The split saved beside a model."""
    path = Path(folder) / SPLIT_NAME
    try:
        split = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no split saved; train the model with `python -m bingrasp.model train` first") from None
    if split.get("format") != "bingrasp.ggcnn_split":
        raise ValueError(f"{path}: not a bingrasp GG-CNN split file")
    return split

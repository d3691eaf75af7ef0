"""Training epochs: the order of an epoch's crops, the rule that picks the best epoch, and the epoch's line in the log.

A record (model/train.py) holds ``val_top1``/``heldout_top1`` (fractions), ``val_images``/``heldout_images``,
``val_loss`` (with a room head, ``val_room_loss`` is part of it), ``train_loss``, ``train_images_per_s`` and ``epoch``
(0-based).
"""

from __future__ import annotations

import numpy as np

SELECTION_RULE = (
    "highest top-1 IoU accuracy pooled over the validation and held-out-object images, then lowest validation loss of the grasp heads"
)
FEW_SELECTION_IMAGES = 30  # fewer images than this make the chosen epoch close to a coin toss: warned


def selection_images(h: dict) -> int:
    """The images the best-epoch choice rests on: validation plus held-out-object images."""
    return (h.get("val_images") or 0) + (h.get("heldout_images") or 0)


def score(h: dict) -> tuple:
    """Best-epoch key (SELECTION_RULE): top-1 pooled over the validation images and the held-out-object images (a handful of
    validation scenes alone make the choice a coin toss), then the lower validation loss of the grasp heads (a room
    head's loss left out: the room head must not choose the grasp network)."""
    n_val, n_held = h.get("val_images") or 0, h.get("heldout_images") or 0
    hits = (h.get("val_top1") or 0.0) * n_val + (h.get("heldout_top1") or 0.0) * n_held
    return (hits / max(n_val + n_held, 1), -((h.get("val_loss") or 0.0) - (h.get("val_room_loss") or 0.0)))


def _fmt(v) -> str:
    return "  n/a" if v is None else f"{100 * v:5.1f}"


def epoch_line(r: dict, k: int) -> str:
    val = "n/a" if r["val_loss"] is None else f"{r['val_loss']:.4f}"
    return (
        f"epoch {r['epoch'] + 1:3d}: loss {r['train_loss']:.4f} val {val} | IoU acc. val top-1 {_fmt(r['val_top1'])} % top-{k} {_fmt(r['val_topk'])} % "
        f"| held-out objects top-1 {_fmt(r['heldout_top1'])} % | {r['train_images_per_s']:.1f} img/s"
    )


def epoch_order(scene_ids: list, crops: int, window: int, rng: np.random.Generator) -> list:
    """A pass over the training scenes (``[train] scene_crops``), each ``crops`` times: the scenes shuffled, cut into
    windows of ``window`` scenes (as many as the scene cache holds), each window's crops shuffled, so a scene is read
    from disk once an epoch however large the dataset."""
    scenes = rng.permutation(np.array(scene_ids, dtype=object))
    return [sid for i in range(0, len(scenes), window) for sid in rng.permutation(np.repeat(scenes[i : i + window], crops))]

"""Where a network's predicted grasps land in dataset scenes: a target, a distractor, the carrier, packaging, background.

The network runs on each scene's whole depth image as evaluation does (model/evaluate.py); its top-k peaks are
taken with no quality threshold (the best k, as the picking planner takes them). Each grasp is classed by the
instance under its centre pixel (instances.png, image pixels) and that instance's annotation ``category``:
``target`` (category ``object``, a labelled object), ``distractor`` (an unknown object without grasp labels),
``carrier``, ``packaging``, or ``background`` (instance 0: table, floor; also any other category). Targets that
are held-out objects of the split are counted apart as well. The same classes over all pixels give the chance
level (the share a grasp placed at a random pixel would get).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..common.dataset_layout import load_annotation, load_depth
from ..common.intervals import wilson_interval
from .data import read_instance_mask
from .postprocess import PostprocessConfig, decode_heads, grasps_from_maps, room_ranking

CLASSES = ("target", "distractor", "carrier", "packaging", "background")
CATEGORY_CLASS = {"object": "target", "distractor": "distractor", "carrier": "carrier", "packaging": "packaging"}


def instance_classes(annotation: dict) -> dict[int, str]:
    """{instance id: landing class} of a scene annotation (instance 0 and unknown ids are background)."""
    return {int(i["instance_id"]): CATEGORY_CLASS.get(i.get("category"), "background") for i in annotation.get("instances", [])}


def landing_classes(rects: np.ndarray, instance_mask: np.ndarray, classes: dict[int, str]) -> list[str]:
    """The class of each grasp (N, 5 rects in image pixels) by the instance under its centre pixel."""
    h, w = instance_mask.shape
    out = []
    for r in np.asarray(rects, float).reshape(-1, 5):
        u, v = min(max(int(r[0]), 0), w - 1), min(max(int(r[1]), 0), h - 1)
        out.append(classes.get(int(instance_mask[v, u]), "background"))
    return out


def pixel_shares(instance_mask: np.ndarray, classes: dict[int, str]) -> dict[str, float]:
    """Share of the image's pixels in each class (the chance level of a grasp at a random pixel)."""
    ids, counts = np.unique(instance_mask, return_counts=True)
    share = dict.fromkeys(CLASSES, 0.0)
    for i, c in zip(ids, counts):
        share[classes.get(int(i), "background")] += c / instance_mask.size
    return share


@dataclass
class Landings:
    """Counts over images: top-1 (one per image with a grasp) and top-k (every grasp), per class."""

    top_k: int
    images: int = 0
    top1: dict[str, int] = field(default_factory=lambda: dict.fromkeys(CLASSES, 0))
    topk: dict[str, int] = field(default_factory=lambda: dict.fromkeys(CLASSES, 0))
    heldout_top1: int = 0  # of top1["target"]: on a held-out object
    heldout_topk: int = 0
    not_proposed: int = 0  # top-k slots without a grasp (fewer than k peaks)
    pixels: dict[str, float] = field(default_factory=lambda: dict.fromkeys(CLASSES, 0.0))  # summed pixel shares

    def add(self, classes: list[str], heldout: list[bool], pixels: dict[str, float]) -> None:
        """One image's grasp classes (best first), whether each lies on a held-out object, and its pixel shares."""
        self.images += 1
        classes, heldout = classes[: self.top_k], heldout[: self.top_k]
        if classes:
            self.top1[classes[0]] += 1
            self.heldout_top1 += bool(heldout[0])
        for c in classes:
            self.topk[c] += 1
        self.heldout_topk += sum(map(bool, heldout))
        self.not_proposed += self.top_k - len(classes)
        for c, s in pixels.items():
            self.pixels[c] += s

    def merged(self, other: Landings) -> Landings:
        """The counts of both (images of two runs pooled)."""
        out = dataclasses.replace(self, top1=dict(self.top1), topk=dict(self.topk), pixels=dict(self.pixels))
        out.images += other.images
        out.heldout_top1 += other.heldout_top1
        out.heldout_topk += other.heldout_topk
        out.not_proposed += other.not_proposed
        for c in CLASSES:
            out.top1[c] += other.top1[c]
            out.topk[c] += other.topk[c]
            out.pixels[c] += other.pixels[c]
        return out

    def share(self, which: str, cls: str) -> tuple[int, int, float, float, float]:
        """(count, of, share, Wilson 95 % low, high) of class ``cls`` among the top-1 (``which="top1"``) or top-k grasps."""
        counts = self.top1 if which == "top1" else self.topk
        n = sum(counts.values())
        lo, hi = wilson_interval(counts[cls], n)
        return counts[cls], n, counts[cls] / n if n else float("nan"), lo, hi

    def to_dict(self) -> dict:
        return {**dataclasses.asdict(self), "pixel_share": {c: s / max(self.images, 1) for c, s in self.pixels.items()}}


def count_landings(
    predict, folders, *, normaliser, width_scale: float, post: PostprocessConfig, heldout_objects=(), top_k: int = 5
) -> Landings:
    """Counts of where ``predict`` (normalised depth (H, W) -> heads (1, 4, H, W)) puts its top-k grasps in the scene
    ``folders``; ``heldout_objects``: object ids counted apart among the targets."""
    post = room_ranking(dataclasses.replace(post, threshold=0.0, top_k=top_k), None)  # whole images, no workspace
    out = Landings(top_k=top_k)
    held = set(heldout_objects)
    for folder in folders:
        doc = load_annotation(folder)
        depth = load_depth(folder, doc)
        mask = read_instance_mask(folder, doc)
        classes = instance_classes(doc)
        held_ids = {int(i["instance_id"]) for i in doc["instances"] if i.get("object_id") in held}
        heads = predict(normaliser(depth))[0]
        rects, _ = grasps_from_maps(decode_heads(heads, width_scale, post), post)
        rects = np.asarray(rects, float).reshape(-1, 5)[:top_k]
        on_held = [int(mask[min(int(r[1]), mask.shape[0] - 1), min(int(r[0]), mask.shape[1] - 1)]) in held_ids for r in rects]
        out.add(landing_classes(rects, mask, classes), on_held, pixel_shares(mask, classes))
    return out

"""Reading a bingrasp dataset for GG-CNN: depth in metres and filtered grasp rectangles.

One :class:`Scene` per complete scene folder (common/dataset_layout.py). Grasps are
filtered by :class:`GraspFilter` (reachable only, minimum quality, objects) and carry
their target quality (1, the simulated success rate, or the annotated quality).
Bad scenes are reported and skipped, the rest of the dataset is read.
"""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..common.dataset_layout import DatasetError, load_annotation, load_depth, scene_dirs, scene_file
from ..common.rects import as_rects, from_annotation
from ..scene import labels
from ..scene.hand_room import TopDownExecution, executable_top_down
from .balance import grasp_type

log = logging.getLogger(__name__)

QUALITY_TARGETS = ("one", "success_rate", "quality")
# which annotated grasps are positives: "reachable" (the annotator's full check: approach cone, carrier walls,
# other objects), "top_down" (approach within ``max_approach_deg`` of the optical axis and not blocked by another
# object, the floor or a cover: what a top-down planner such as GG-CNN can execute; carrier walls are the
# robot's problem, not the grasp's), "executable" (the "top_down" grasps where a top-down Panda hand, executed as
# the picking benchmark does, pads ``exec_depth_m`` below the surface seen at the centre and the jaw open to the
# width plus 2 cm, at least 8 cm, touches nothing in the depth image: scene/hand_room.py), "graded" (every "top_down"
# grasp; one that fails ``graded_by``, "executable" or "clear_of_carrier", teaches ``graded_factor`` times its target:
# the object is graspable there, but the hand of the picking benchmark would meet a neighbour or a wall),
# "clear_of_carrier" (the "top_down" grasps where that hand touches none of the carrier's pixels: other objects may be
# in its way), or "all"
POSITIVES = ("reachable", "top_down", "executable", "graded", "clear_of_carrier", "all")
# distractors (instances of category "distractor": unknown objects without grasp labels): "negative" drops every grasp
# whose painted region (model/maps.py: the centre third of the rectangle) covers a distractor pixel, so no distractor
# pixel is ever a positive and the network learns quality 0 there; "ignore" keeps such grasps (few: distractors carry no
# labels, so their pixels are negatives either way); "masked" drops them as "negative" does and takes the distractors'
# pixels out of the loss like held-out objects' (model/augment.py), so the network is told nothing about distractors,
# as one trained on scenes without them
DISTRACTOR_MODES = ("negative", "ignore", "masked")
# the hand label that positives "graded" grade by
GRADED_BY = ("executable", "clear_of_carrier")
# the hand labels a room head (model/networks.py) can learn: on every positive's pixels, 1 where the grasp has the label
ROOM_LABELS = ("executable", "clear_of_carrier")
# instance categories without grasp labels that a scene shows beside its targets: box edges and unknown objects
NEGATIVE_CATEGORIES = ("carrier", "packaging", "distractor")


@dataclass(frozen=True)
class GraspFilter:
    """Which annotated grasps count as ground truth, and what quality they teach."""

    reachable_only: bool = True  # False: every annotated grasp (same as positives="all")
    min_quality: float = 0.0
    quality_target: str = "one"  # "one" (the paper), "success_rate" (simulated), or "quality"
    objects: tuple[str, ...] = ()  # keep only these object ids (empty: all)
    exclude_objects: tuple[str, ...] = ()
    positives: str = "reachable"  # see POSITIVES
    max_approach_deg: float = 45.0  # "top_down": largest angle between the approach (+z) and the camera's +z
    exec_depth_m: float = 0.025  # "executable": pad centre below the surface seen at the grasp centre (m)
    distractors: str = "negative"  # see DISTRACTOR_MODES
    graded_factor: float = 0.5  # "graded": target of a top-down grasp that fails ``graded_by``, relative to its own
    graded_by: str = "executable"  # "graded": the hand label that decides (GRADED_BY)
    room_label: str = ""  # the hand label each kept grasp carries as its room (ROOM_LABELS; "": none)

    def __post_init__(self):
        if self.distractors not in DISTRACTOR_MODES:
            raise ValueError(f"distractors must be one of {DISTRACTOR_MODES}, got {self.distractors!r}")
        if self.positives not in POSITIVES:
            raise ValueError(f"positives must be one of {POSITIVES}, got {self.positives!r}")
        if not 0 <= self.exec_depth_m <= 0.2:
            raise ValueError(f"exec_depth_m must be in [0, 0.2] m, got {self.exec_depth_m}")
        if not 0 <= self.graded_factor <= 1:
            raise ValueError(f"graded_factor must be in [0, 1], got {self.graded_factor}")
        if self.room_label and self.room_label not in ROOM_LABELS:
            raise ValueError(f"room_label must be one of {ROOM_LABELS} or empty, got {self.room_label!r}")
        if self.graded_by not in GRADED_BY:
            raise ValueError(f"graded_by must be one of {GRADED_BY}, got {self.graded_by!r}")
        if not 0 < self.max_approach_deg <= 180:
            raise ValueError(f"max_approach_deg must be in (0, 180], got {self.max_approach_deg}")
        if self.quality_target not in QUALITY_TARGETS:
            raise ValueError(f"quality_target must be one of {QUALITY_TARGETS}, got {self.quality_target!r}")
        if not 0 <= self.min_quality <= 1:
            raise ValueError(f"min_quality must be in [0, 1], got {self.min_quality}")

    def keep(self, grasp: dict, object_id: str | None) -> bool:
        """Does this annotation grasp pass the filter?"""
        if self.reachable_only and not self._positive(grasp):
            return False
        if grasp.get("quality", 0.0) < self.min_quality:
            return False
        if self.objects and object_id not in self.objects:
            return False
        return object_id not in self.exclude_objects

    def _positive(self, grasp: dict) -> bool:
        if self.positives == "all":
            return True
        if self.positives == "reachable":
            return bool(grasp.get("reachable", False))
        return labels.is_top_down(grasp, self.max_approach_deg)

    def stored_executable(self, annotation: dict) -> bool:
        """Does the annotation's own ``executable`` label follow this filter's rule (so it can be read, not recomputed)?"""
        stored = (annotation.get("labels") or {}).get("executable")
        return bool(stored) and stored == labels.rule(self.max_approach_deg, TopDownExecution(grasp_depth_m=self.exec_depth_m))

    def hand_label(self) -> str:
        """The annotation label that positives "executable", "graded" and "clear_of_carrier" read."""
        if self.positives == "graded":
            return self.graded_by
        return "clear_of_carrier" if self.positives == "clear_of_carrier" else "executable"

    def target(self, grasp: dict) -> float:
        """The quality the map is painted with for this grasp."""
        if self.quality_target == "one":
            return 1.0
        if self.quality_target == "success_rate":
            return float(grasp.get("success_rate", grasp.get("quality", 1.0)))
        return float(grasp.get("quality", 1.0))


def _executable(depth: np.ndarray, K: np.ndarray, rect: np.ndarray, grasp_filter: GraspFilter, obstacles=None) -> bool:
    """Positives "executable" (``obstacles`` None) or "clear_of_carrier" (``obstacles``: the carrier's depth alone) of a
    dataset written without the label (or with another rule): the annotator's check, here."""
    cu, cv, angle, width_px = (float(x) for x in rect[:4])
    execution = TopDownExecution(grasp_depth_m=grasp_filter.exec_depth_m)
    return executable_top_down(depth, K, cu, cv, angle, width_px, execution=execution, obstacles=obstacles)


def _label_reader(instance_mask, doc: dict, depth: np.ndarray, K: np.ndarray, grasp_filter: GraspFilter, label: str):
    """``(grasp, rect) -> bool``: the hand ``label`` ("executable" or "clear_of_carrier") of a grasp, as the annotator
    stored it where it did so under this filter's rule, else checked here (``instance_mask()``: the scene's mask)."""
    if grasp_filter.stored_executable(doc) and all(label in g for g in doc["grasps"]):
        return lambda g, r: bool(g[label])
    carrier = _carrier_depth(doc, depth, instance_mask()) if label == "clear_of_carrier" else None
    return lambda g, r: _executable(depth, K, r, grasp_filter, carrier)


def _carrier_depth(doc: dict, depth: np.ndarray, instance_mask: np.ndarray) -> np.ndarray:
    """The scene's depth on the carrier's pixels, 0 elsewhere."""
    carrier_ids = [int(i["instance_id"]) for i in doc["instances"] if i.get("category") == "carrier"]
    return np.where(np.isin(instance_mask, carrier_ids), depth, np.float32(0))


@dataclass
class Scene:
    """One scene: depth (H, W) metres, ground-truth rects (N, 5) with targets and object ids."""

    scene_id: str
    folder: Path
    depth: np.ndarray
    K: np.ndarray
    rects: np.ndarray
    targets: np.ndarray
    object_ids: np.ndarray  # per grasp (str)
    instance_ids: np.ndarray  # per grasp (int)
    instance_objects: dict[int, str] = field(default_factory=dict)
    instance_mask: np.ndarray | None = None
    cache: dict = field(default_factory=dict, repr=False)  # derived arrays (hole-filled depth, ...)
    distractor_ids: tuple = ()  # instance ids of category "distractor" (no grasp labels)
    negative_ids: tuple = ()  # instance ids the network must learn no grasp on: the carrier, packaging, distractors
    grasp_types: np.ndarray | None = None  # per grasp (str): approach class, model/balance.grasp_type
    room: np.ndarray | None = None  # per grasp (float, 1 or 0): its GraspFilter.room_label (None: no room label read)

    def distractor_mask(self) -> np.ndarray | None:
        """(H, W) bool: pixels of distractors (None without an instance mask)."""
        if self.instance_mask is None:
            return None
        return np.isin(self.instance_mask, np.asarray(self.distractor_ids, dtype=np.int64))

    @property
    def shape(self) -> tuple[int, int]:
        return self.depth.shape

    def select(self, keep: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rects, targets) of the grasps where ``keep`` is True."""
        return self.rects[keep], self.targets[keep]

    def instances_of(self, objects) -> list[int]:
        """Instance ids in this scene whose object id is in ``objects``."""
        objects = set(objects)
        return sorted(i for i, o in self.instance_objects.items() if o in objects)

    def hidden_instances(self, objects, distractors: str = "negative") -> list[int]:
        """Instance ids whose pixels leave the training loss: those of ``objects`` (held out), and with ``distractors``
        "masked" the distractors."""
        return sorted({*self.instances_of(objects), *(self.distractor_ids if distractors == "masked" else ())})


def read_instance_mask(folder: Path, annotation: dict) -> np.ndarray:
    """The scene's 16-bit instance id image (0 = background)."""
    import cv2

    path = scene_file(folder, annotation, "instance_mask")
    mask = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    cam = annotation["camera"]
    if mask is None or mask.ndim != 2 or mask.shape != (cam["height"], cam["width"]):
        raise DatasetError(
            f"{path}: not a {cam['height']}x{cam['width']} single-channel instance image; rerun the generator for this scene"
        )
    return mask


def load_scene(folder: str | Path, grasp_filter: GraspFilter = GraspFilter(), with_mask: bool = True) -> Scene:
    """Read one scene folder; raises :class:`DatasetError` naming the file when it is bad."""
    folder = Path(folder)
    doc = load_annotation(folder)
    try:
        depth = load_depth(folder, doc)
        K = np.asarray(doc["camera"]["K"], dtype=float)
        inst_obj = {
            int(i["instance_id"]): i.get("object_id") or f"{i.get('category', 'object')}_{i['instance_id']}" for i in doc["instances"]
        }
        rows, targets, objs, insts, kinds, rooms = [], [], [], [], [], []
        h, w = depth.shape
        checks_hand = grasp_filter.reachable_only and grasp_filter.positives in ("executable", "graded", "clear_of_carrier")
        instance_mask = functools.cache(lambda: read_instance_mask(folder, doc))  # read once, by whichever needs it first
        passes = _label_reader(instance_mask, doc, depth, K, grasp_filter, grasp_filter.hand_label()) if checks_hand else None
        room_of = _label_reader(instance_mask, doc, depth, K, grasp_filter, grasp_filter.room_label) if grasp_filter.room_label else None
        for g in doc["grasps"]:
            oid = g.get("object_id") or inst_obj.get(int(g["instance_id"]))
            if not grasp_filter.keep(g, oid):
                continue
            r = from_annotation(g["rect"])
            if not (0 <= r[0] < w and 0 <= r[1] < h) or r[3] <= 0:
                continue  # centre out of the image or no opening: cannot be drawn
            target = grasp_filter.target(g)
            if passes is not None and not passes(g, r):
                if grasp_filter.positives != "graded":
                    continue
                target *= grasp_filter.graded_factor
            rows.append(r)
            targets.append(target)
            objs.append(oid)
            insts.append(int(g["instance_id"]))
            kinds.append(grasp_type(g.get("T_cam_grasp")))
            if room_of is not None:
                rooms.append(float(room_of(g, r)))
    except (KeyError, TypeError, ValueError) as err:
        if isinstance(err, DatasetError):
            raise
        raise DatasetError(
            f"{folder / 'annotation.json'}: malformed ({type(err).__name__}: {err}); validate it against schemas/scene_annotation.schema.json"
        ) from None
    distractor_ids = tuple(int(i["instance_id"]) for i in doc["instances"] if i.get("category") == "distractor")
    negative_ids = tuple(int(i["instance_id"]) for i in doc["instances"] if i.get("category") in NEGATIVE_CATEGORIES)
    masking = bool(distractor_ids) and grasp_filter.distractors in ("negative", "masked")
    mask = instance_mask() if with_mask or masking else None
    if masking and rows:
        keep = ~touches_pixels(np.array(rows, dtype=float).reshape(-1, 5), np.isin(mask, np.asarray(distractor_ids)))
        rows, targets, objs, insts, kinds = ([x for x, k in zip(seq, keep) if k] for seq in (rows, targets, objs, insts, kinds))
        rooms = [x for x, k in zip(rooms, keep) if k] if room_of is not None else rooms
    mask = mask if with_mask else None
    return Scene(
        scene_id=doc["scene_id"],
        folder=folder,
        depth=depth,
        K=K,
        rects=np.array(rows, dtype=float).reshape(-1, 5),
        targets=np.array(targets, dtype=float),
        object_ids=np.array(objs, dtype=object),
        instance_ids=np.array(insts, dtype=int),
        instance_objects=inst_obj,
        instance_mask=mask,
        distractor_ids=distractor_ids,
        negative_ids=negative_ids,
        grasp_types=np.array(kinds, dtype=object),
        room=np.array(rooms, dtype=float) if room_of is not None else None,
    )


def touches_pixels(rects: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    """(N,) bool: does rectangle k (N, 5) paint (model/maps.py) any pixel where ``pixels`` (H, W bool) is True?"""
    from .maps import footprint

    out = np.zeros(len(rects), dtype=bool)
    if not pixels.any():
        return out
    for k, r in enumerate(as_rects(rects)):
        found = footprint(r, pixels.shape)
        out[k] = found is not None and bool(pixels[found[0]][found[1]].any())
    return out


@dataclass(frozen=True)
class SceneInfo:
    """What a scene holds without its images: id, folder and object ids."""

    scene_id: str
    folder: Path
    objects: tuple[str, ...]


def list_scenes(dataset: str | Path, scenes: tuple[str, ...] = ()) -> list[SceneInfo]:
    """Complete scenes of a dataset (optionally only the ids in ``scenes``), with their object ids."""
    out, wanted = [], set(scenes)
    for folder in scene_dirs(dataset):
        try:
            doc = load_annotation(folder)
        except DatasetError as err:
            log.warning("skipping scene: %s", err)
            continue
        if wanted and doc["scene_id"] not in wanted:
            continue
        objs = sorted(
            {i.get("object_id") for i in doc.get("instances", []) if i.get("category", "object") == "object" and i.get("object_id")}
        )
        out.append(SceneInfo(doc["scene_id"], folder, tuple(objs)))
    if wanted - {s.scene_id for s in out}:
        raise DatasetError(f"{dataset}: scenes not found: {sorted(wanted - {s.scene_id for s in out})}")
    if not out:
        raise DatasetError(f"{dataset}: no complete scenes (no scenes/*/annotation.json); generate some first")
    return out


class SceneCache:
    """Loads scenes on demand and keeps up to ``capacity`` in memory (a small dict, oldest out)."""

    def __init__(self, infos: list[SceneInfo], grasp_filter: GraspFilter, capacity: int = 64):
        self.infos = {s.scene_id: s for s in infos}
        self.grasp_filter = grasp_filter
        self.capacity = capacity
        self._scenes: dict[str, Scene] = {}

    def get(self, scene_id: str) -> Scene:
        """The scene ``scene_id`` (read from disk once while it stays cached)."""
        scene = self._scenes.pop(scene_id, None)
        if scene is None:
            scene = load_scene(self.infos[scene_id].folder, self.grasp_filter)
        self._scenes[scene_id] = scene
        while len(self._scenes) > self.capacity:
            self._scenes.pop(next(iter(self._scenes)))
        return scene

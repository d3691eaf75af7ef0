"""Does a planner's best grasp leave the top-down Panda hand room, in dataset scenes (no physics)?

The closed loop's commonest failure in bins is the hand meeting the carrier on the way down. This
counts it without PyBullet, on any number of rendered scenes: each planner sees a scene's exact
depth (metres, OpenCV z-depth) with the pixels of the carrier's contents (targets, distractors,
packaging) as its workspace, and its top-1 grasp is checked with the labels' own hand model
(scene/hand_room.py, the ``clear_of_carrier`` and ``executable`` rules of scene/labels.py): does the
hand, coming down the optical axis to the pad depth, touch a carrier pixel, or any seen surface? The
instance under the grasp centre says whether it lies on a target (model/landing.py's classes).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model.landing import instance_classes, landing_classes
from ..scene.hand_room import executable_top_down
from .grasps import PixelGrasp

CONTENT_CLASSES = ("target", "distractor", "packaging")  # the carrier's contents (model/landing.py's classes)


@dataclass(frozen=True)
class Room:
    """What the top-down hand meets at one grasp."""

    clear_of_carrier: bool  # touches no carrier pixel
    executable: bool  # touches no seen surface at all
    on_target: bool  # the centre pixel shows a target object


def room_at(grasp: PixelGrasp, depth: np.ndarray, K, instance_mask: np.ndarray, classes: dict[int, str]) -> Room:
    """The hand's room at ``grasp`` (image pixels) in ``depth`` (m); ``classes``: {instance id: landing class}
    (model/landing.instance_classes: target, distractor, carrier, packaging, background)."""
    depth = np.asarray(depth, dtype=np.float32)
    carrier = np.isin(instance_mask, [i for i, c in classes.items() if c == "carrier"])
    obstacles = np.where(carrier, depth, np.float32(0))
    args = (depth, K, grasp.u, grasp.v, grasp.angle_rad, grasp.width_px)
    rect = np.array([[grasp.u, grasp.v, grasp.angle_rad, grasp.width_px, 0.0]])
    return Room(
        clear_of_carrier=bool(executable_top_down(*args, obstacles=obstacles)),
        executable=bool(executable_top_down(*args)),
        on_target=landing_classes(rect, instance_mask, classes)[0] == "target",
    )


def content_workspace(instance_mask: np.ndarray, classes: dict[int, str]) -> np.ndarray:
    """(H, W) bool: the pixels of the carrier's contents, the workspace every planner gets."""
    return np.isin(instance_mask, [i for i, c in classes.items() if c in CONTENT_CLASSES])


@dataclass
class RoomCounts:
    """Top-1 grasps over scenes: how many were proposed, and of those how many left the hand room."""

    images: int = 0
    proposed: int = 0
    clear_of_carrier: int = 0
    executable: int = 0
    on_target: int = 0
    unreadable: list = field(default_factory=list)  # (scene folder, what is wrong with it): skipped, not counted

    def add(self, room: Room | None) -> None:
        self.images += 1
        if room is None:
            return
        self.proposed += 1
        self.clear_of_carrier += room.clear_of_carrier
        self.executable += room.executable
        self.on_target += room.on_target


def count_room(planner, folders, seed: int = 0) -> RoomCounts:
    """:class:`RoomCounts` of ``planner`` (``(depth, K, rng, workspace) -> [PixelGrasp, ...]``) over scene ``folders``;
    a scene that cannot be read is skipped and listed in ``unreadable`` with the reason."""
    from ..common.dataset_layout import DatasetError, load_annotation, load_depth
    from ..model.data import read_instance_mask

    counts = RoomCounts()
    for folder in folders:
        try:
            doc = load_annotation(folder)
            depth = load_depth(folder, doc).astype(np.float32)
            mask = read_instance_mask(folder, doc)
            classes = instance_classes(doc)
            K = np.asarray(doc["camera"]["K"], dtype=float)
        except (DatasetError, KeyError, TypeError, ValueError) as err:
            counts.unreadable.append((Path(folder), str(err)))
            continue
        grasps = planner(depth, K, np.random.default_rng(seed), content_workspace(mask, classes))
        counts.add(room_at(grasps[0], depth, K, mask, classes) if grasps else None)
    return counts

"""Known answers of the offline hand-room count (picking/hand_room_in_scenes.py)."""

import numpy as np

from bingrasp.common.dataset_layout import scene_dirs
from bingrasp.picking.grasps import PixelGrasp
from bingrasp.picking.hand_room_in_scenes import content_workspace, count_room, room_at
from bingrasp.picking.planners import HighestPointPlanner
from bingrasp.scene.synthetic import SyntheticConfig, make_dataset

K = np.array([[457.0, 0.0, 320.0], [0.0, 457.0, 240.0], [0.0, 0.0, 1.0]])
FLOOR = 0.9  # camera above the carrier floor (m)
CLASSES = {1: "carrier", 2: "target", 3: "packaging"}  # model/landing.py's classes of the instances


def carrier_scene():
    """Depth and instances: a 40 mm cube (id 2, 50 mm tall) under the camera on the carrier floor (id 1), a 12 cm
    carrier wall (id 1) from 70 mm beyond it in +v, a foam flake (id 3) far to the left."""
    v, u = np.mgrid[0:480, 0:640] + 0.5
    depth = np.full((480, 640), FLOOR, np.float32)
    mask = np.ones((480, 640), np.int32)
    top = FLOOR - 0.05
    x, y = (u - K[0, 2]) * top / K[0, 0], (v - K[1, 2]) * top / K[1, 1]
    cube = (np.abs(x) <= 0.02) & (np.abs(y) <= 0.02)
    depth[cube], mask[cube] = top, 2
    wall = (v - K[1, 2]) * (FLOOR - 0.12) / K[1, 1] >= 0.07
    depth[wall] = FLOOR - 0.12
    flake = (np.abs(u - 60) < 8) & (np.abs(v - 240) < 8)
    depth[flake], mask[flake] = FLOOR - 0.01, 3
    return depth, mask


def test_the_jaw_pointing_at_the_wall_meets_the_carrier_and_the_one_along_it_does_not():
    depth, mask = carrier_scene()
    at_wall = room_at(PixelGrasp(320.0, 240.0, np.pi / 2, 30.0, 1.0), depth, K, mask, CLASSES)
    along = room_at(PixelGrasp(320.0, 240.0, 0.0, 30.0, 1.0), depth, K, mask, CLASSES)
    assert (at_wall.clear_of_carrier, at_wall.executable, at_wall.on_target) == (False, False, True)
    assert (along.clear_of_carrier, along.executable, along.on_target) == (True, True, True)
    on_flake = room_at(PixelGrasp(60.0, 240.0, 0.0, 30.0, 1.0), depth, K, mask, CLASSES)
    assert not on_flake.on_target  # packaging is no target
    workspace = content_workspace(mask, CLASSES)
    assert workspace[240, 320] and workspace[240, 60] and not workspace[0, 0]  # cube and flake, not the carrier


def test_counts_over_scenes_follow_the_planner_and_the_scenes_own_check(tmp_path):
    root = make_dataset(tmp_path / "tray", SyntheticConfig(scenes=3, width=192, height=144, seed=3, objects=(6, 9)))
    folders = scene_dirs(root)
    highest = count_room(HighestPointPlanner(), folders)
    assert highest.images == 3 and highest.proposed == 3  # every tray holds objects above its floor
    assert 0 <= highest.executable <= highest.clear_of_carrier <= highest.proposed
    assert highest.on_target > 0
    calls = []

    def every_other(depth, K, rng, workspace):  # proposes nothing in the second scene
        calls.append(workspace.sum())
        return [] if len(calls) == 2 else HighestPointPlanner()(depth, K, rng, workspace)

    some = count_room(every_other, folders)
    assert (some.images, some.proposed) == (3, 2) and all(n > 0 for n in calls)
    (folders[1] / "annotation.json").write_text("{ not json")  # a broken scene is skipped and named, the rest counted
    broken = count_room(HighestPointPlanner(), folders)
    assert broken.images == 2 and [f for f, _ in broken.unreadable] == [folders[1]] and "annotation.json" in broken.unreadable[0][1]

"""Known answers of the top-down hand check behind positives "executable" (model/hand_room.py)."""

import numpy as np
import pytest

from bingrasp.common.dataset_layout import scene_dirs
from bingrasp.model.config import ConfigError, load_config
from bingrasp.model.data import GraspFilter, load_scene
from bingrasp.model.predict import FLIPS, flip_averaged_heads
from bingrasp.scene.hand_room import HandShape, TopDownExecution, executable_top_down
from bingrasp.scene.synthetic import make_dataset, top_down_plane

K = np.array([[457.0, 0.0, 320.0], [0.0, 457.0, 240.0], [0.0, 0.0, 1.0]])
FLOOR = 0.9  # camera above the floor (m)


def scene(box_half_xy, box_height, wall_y=None, wall_height=0.12):
    """Depth (480, 640) of a floor, a box centred under the camera and optionally a wall beyond ``wall_y`` (m)."""
    v, u = np.mgrid[0:480, 0:640] + 0.5
    depth = np.full((480, 640), FLOOR)
    top = FLOOR - box_height
    x, y = (u - K[0, 2]) * top / K[0, 0], (v - K[1, 2]) * top / K[1, 1]
    depth[(np.abs(x) <= box_half_xy[0]) & (np.abs(y) <= box_half_xy[1])] = top
    if wall_y is not None:
        yw = (v - K[1, 2]) * (FLOOR - wall_height) / K[1, 1]
        depth[yw >= wall_y] = FLOOR - wall_height
    return depth


def fits(depth, angle, width_px=30.0):
    return executable_top_down(depth, K, 320.0, 240.0, angle, width_px)


def test_a_box_is_executable_across_its_short_side_only():
    depth = scene((0.045, 0.02), 0.05)  # 90 x 40 mm: the 80 mm jaw spans the short side only
    assert fits(depth, np.pi / 2)  # closing along image v (the 40 mm side): fingers reach the floor
    assert not fits(depth, 0.0)  # closing along the 90 mm side: the fingertips land on the box


def test_a_wall_under_the_palm_rejects_the_grasp_that_points_at_it():
    depth = scene((0.02, 0.02), 0.05, wall_y=0.07)  # 40 mm cube, a 12 cm wall 70 mm away in +v
    assert fits(scene((0.02, 0.02), 0.05), np.pi / 2)
    assert not fits(depth, np.pi / 2)  # the 204 mm palm along the closing axis reaches over the wall
    assert fits(depth, 0.0)  # closing parallel to the wall: the 63 mm palm side stays clear


def test_an_object_too_thin_for_the_pad_depth_is_not_executable():
    thin = scene((0.02, 0.02), 0.015)  # 15 mm: pads 25 mm below its top would be under the floor
    assert not fits(thin, np.pi / 2)
    shallow = TopDownExecution(grasp_depth_m=0.0)
    assert executable_top_down(thin, K, 320.0, 240.0, np.pi / 2, 30.0, HandShape(), shallow)
    assert not executable_top_down(np.zeros((480, 640)), K, 320.0, 240.0, 0.0, 30.0)  # no depth: nothing to grasp


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return make_dataset(
        tmp_path_factory.mktemp("synth") / "ds",
        top_down_plane(scenes=3, width=192, height=144, focal_px=185.0, camera_distance_m=(0.6, 0.6), seed=5),
    )


def test_executable_positives_are_the_top_down_ones_the_hand_fits(dataset):
    kept = dropped = 0
    for folder in scene_dirs(dataset):
        top_down = load_scene(folder, GraspFilter(positives="top_down"), with_mask=False)
        executable = load_scene(folder, GraspFilter(positives="executable"), with_mask=False)
        fit = [executable_top_down(top_down.depth, top_down.K, *r[:4]) for r in top_down.rects]
        np.testing.assert_allclose(executable.rects, top_down.rects[np.array(fit, bool)].reshape(-1, 5))
        kept, dropped = kept + sum(fit), dropped + len(fit) - sum(fit)
    assert kept > 0 and dropped > 0  # the check decides something on these scenes


def test_graded_positives_keep_every_top_down_grasp_and_lower_those_the_hand_cannot_execute(dataset):
    lowered = 0
    for folder in scene_dirs(dataset):
        top_down = load_scene(folder, GraspFilter(positives="top_down", quality_target="one"), with_mask=False)
        graded = load_scene(folder, GraspFilter(positives="graded", quality_target="one", graded_factor=0.25), with_mask=False)
        np.testing.assert_allclose(graded.rects, top_down.rects)
        fit = np.array([executable_top_down(top_down.depth, top_down.K, *r[:4]) for r in top_down.rects], bool)
        np.testing.assert_allclose(graded.targets, np.where(fit, 1.0, 0.25))
        lowered += int((~fit).sum())
    assert lowered > 0
    with pytest.raises(ValueError, match="graded_factor"):
        GraspFilter(positives="graded", graded_factor=1.5)


def test_exec_depth_is_validated():
    assert load_config("quick").positives == "top_down"
    with pytest.raises(ConfigError, match="exec_depth_m"):
        load_config("quick", overrides={"exec_depth_m": -0.01})
    with pytest.raises(ValueError, match="exec_depth_m"):
        GraspFilter(positives="executable", exec_depth_m=0.5)


def test_flip_average_undoes_each_mirror_and_its_angle():
    ramp = np.outer(np.linspace(0.1, 1.0, 6), np.linspace(0.1, 1.0, 8)).astype(np.float32)  # rises along u and v

    def predictor(x):  # a mirror-consistent toy: sin 2a = +0.5 where the input rises along u and v alike, -0.5 where not
        rising = np.sign(np.gradient(x, axis=1) * np.gradient(x, axis=0)).astype(np.float32)
        return np.stack([x, np.ones_like(x), 0.5 * rising, 2 * x])[None]

    heads = flip_averaged_heads(predictor, ramp, FLIPS)
    np.testing.assert_allclose(heads[0], ramp, atol=1e-6)  # mirrored back onto the right pixels
    np.testing.assert_allclose(heads[3], 2 * ramp, atol=1e-6)
    # a single mirror turns the rise into a fall (sin -0.5), undone by the sign flip of sin 2a: the four copies agree
    np.testing.assert_allclose(heads[2], 0.5, atol=1e-6)
    np.testing.assert_allclose(flip_averaged_heads(predictor, ramp, ((),)), predictor(ramp)[0])


def test_only_the_carrier_counts_for_clear_of_carrier():
    from bingrasp.scene.labels import label_executable

    depth = scene((0.02, 0.02), 0.05, wall_y=0.07)  # the wall of test_a_wall_under_the_palm_...
    v = np.mgrid[0:480, 0:640][0] + 0.5
    wall = (v - K[1, 2]) * (FLOOR - 0.12) / K[1, 1] >= 0.07
    box = depth < FLOOR - 0.03
    neighbour = scene((0.02, 0.02), 0.05)
    neighbour[(np.abs(np.mgrid[0:480, 0:640][1] + 0.5 - 320 - 60) < 12) & ~box] = FLOOR - 0.1  # a tall neighbour 60 px to the right

    def grasp(angle):
        return {"reachable": True, "rect": {"center_px": [320.0, 240.0], "angle_rad": angle, "width_px": 30.0}}

    grasps = [grasp(np.pi / 2), grasp(0.0)]
    label_executable(grasps, depth, K, carrier_pixels=wall)
    assert [g["executable"] for g in grasps] == [False, True] and [g["clear_of_carrier"] for g in grasps] == [False, True]
    grasps = [grasp(np.pi / 2), grasp(0.0)]
    label_executable(grasps, neighbour, K, carrier_pixels=np.zeros_like(wall))  # no carrier in view: only the neighbour
    assert [g["executable"] for g in grasps] == [True, False]  # closing along u: the palm meets the neighbour
    assert [g["clear_of_carrier"] for g in grasps] == [True, True]  # ... which is not the carrier
    without = [grasp(0.0)]
    label_executable(without, depth, K)  # no carrier pixels given: no carrier label
    assert "clear_of_carrier" not in without[0]


def test_clear_of_carrier_positives_lie_between_executable_and_top_down(tmp_path):
    from bingrasp.scene.synthetic import SyntheticConfig

    root = make_dataset(tmp_path / "tray", SyntheticConfig(scenes=3, width=192, height=144, seed=3, objects=(6, 9)))
    counts = {"top_down": 0, "clear_of_carrier": 0, "executable": 0}
    for folder in scene_dirs(root):
        stored = load_scene(folder, GraspFilter(positives="clear_of_carrier"), with_mask=False)
        recomputed = load_scene(folder, GraspFilter(positives="clear_of_carrier", exec_depth_m=0.025 + 1e-12), with_mask=False)
        np.testing.assert_allclose(stored.rects, recomputed.rects)  # the annotator's label is the loader's own check
        for mode in counts:
            counts[mode] += len(load_scene(folder, GraspFilter(positives=mode), with_mask=False).rects)
    assert counts["executable"] <= counts["clear_of_carrier"] <= counts["top_down"]
    assert counts["clear_of_carrier"] < counts["top_down"]  # the tray's walls leave the hand no room for some grasps


def test_graded_by_the_carrier_lowers_exactly_the_grasps_that_are_not_clear_of_it(tmp_path):
    from bingrasp.scene.synthetic import SyntheticConfig

    root = make_dataset(tmp_path / "tray", SyntheticConfig(scenes=3, width=192, height=144, seed=3, objects=(6, 9)))
    lowered = 0
    for folder in scene_dirs(root):
        top_down = load_scene(folder, GraspFilter(positives="top_down", quality_target="one"), with_mask=False)
        clear = load_scene(folder, GraspFilter(positives="clear_of_carrier", quality_target="one"), with_mask=False)
        graded = load_scene(
            folder, GraspFilter(positives="graded", graded_by="clear_of_carrier", quality_target="one", graded_factor=0.2), with_mask=False
        )
        np.testing.assert_allclose(graded.rects, top_down.rects)  # every top-down grasp stays ...
        is_clear = np.array([any(np.allclose(r, c) for c in clear.rects) for r in top_down.rects], bool)
        np.testing.assert_allclose(graded.targets, np.where(is_clear, 1.0, 0.2))  # ... those the carrier blocks at 0.2
        lowered += int((~is_clear).sum())
    assert lowered > 0
    with pytest.raises(ValueError, match="graded_by"):
        GraspFilter(positives="graded", graded_by="reachable")
    with pytest.raises(ConfigError, match="graded_by"):
        load_config("quick", overrides={"graded_by": "walls"})

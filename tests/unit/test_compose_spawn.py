"""Packed release poses (addon/compose_spawn.py): disjoint boxes inside the carrier, low pile, orientations kept."""

import numpy as np
import pytest

from bingrasp.scene import carrier_geometry, shapes
from bingrasp.scene import spawn as compose_spawn
from bingrasp.scene.plan import InstanceSpec
from bingrasp.scene.sampling import random_rotation

SPEC = carrier_geometry.CarrierSpec("procedural", 0.3, 0.2, 0.2, 0.004, 0.005, np.radians(2.0), 0.01, 0.008, (0.1, 0.2, 0.5), 0.4)


def _bodies(rng, n=30):
    out = []
    for k in range(n):
        if k % 3 == 0:
            v, f = shapes.box((0.06, 0.04, 0.03))
            kind = "box"
        else:
            v, f = shapes.packing_flip(0.035, rng)
            kind = "flips"
        T = np.eye(4)
        T[:3, :3] = random_rotation(rng)
        out.append(InstanceSpec(k + 2, "packaging", kind, None, 0, v, f, T))
    return out


def _boxes(bodies):
    return [(b.world_vertices().min(axis=0), b.world_vertices().max(axis=0)) for b in bodies]


def test_packed_boxes_are_disjoint_inside_the_walls_and_above_the_floor():
    rng = np.random.default_rng(3)
    bodies = _bodies(rng)
    rotations = [b.T_world_obj[:3, :3].copy() for b in bodies]
    top = compose_spawn.pack_release_poses(bodies, SPEC, np.random.default_rng(4), gap_m=(0.002, 0.002))
    boxes = _boxes(bodies)
    for k, (lo, hi) in enumerate(boxes):
        assert lo[2] >= SPEC.floor_z + 0.002 - 1e-9  # every body starts above the floor by the gap
        assert np.all(np.abs(np.array([lo[:2], hi[:2]])) <= SPEC.inner_half(SPEC.floor_z) - compose_spawn.WALL_CLEARANCE_M + 1e-9)
        for lo2, hi2 in boxes[k + 1 :]:
            assert np.any(hi <= lo2 + 1e-9) or np.any(hi2 <= lo + 1e-9)  # separated along some axis: no start overlap
        np.testing.assert_array_equal(bodies[k].T_world_obj[:3, :3], rotations[k])
    assert top == pytest.approx(max(hi[2] for _, hi in boxes))


def test_packed_pile_is_lower_than_the_bodies_stacked_in_one_column():
    bodies = _bodies(np.random.default_rng(5))
    column = sum(hi[2] - lo[2] for lo, hi in _boxes(bodies))
    top = compose_spawn.pack_release_poses(bodies, SPEC, np.random.default_rng(6))
    assert top - SPEC.floor_z < 0.4 * column  # spread over the floor, not a tower


def test_box_kinds_keep_their_turned_grown_bounding_boxes_apart():
    bodies = _bodies(np.random.default_rng(7))
    pad = 0.05
    compose_spawn.pack_release_poses(bodies, SPEC, np.random.default_rng(8), box_kinds=("flips", "box"), box_padding=pad)
    boxes = []
    for b in bodies:
        v = b.vertices
        corners = np.array(
            [
                [x, y, z]
                for x in (v[:, 0].min(), v[:, 0].max())
                for y in (v[:, 1].min(), v[:, 1].max())
                for z in (v[:, 2].min(), v[:, 2].max())
            ]
        ) * (1 + pad)
        w = corners @ b.T_world_obj[:3, :3].T + b.T_world_obj[:3, 3]
        boxes.append((w.min(axis=0), w.max(axis=0)))
    for k, (lo, hi) in enumerate(boxes):
        for lo2, hi2 in boxes[k + 1 :]:
            assert np.any(hi <= lo2 + 1e-9) or np.any(hi2 <= lo + 1e-9)


def test_same_generator_state_gives_the_same_poses():
    a, b = _bodies(np.random.default_rng(9)), _bodies(np.random.default_rng(9))
    compose_spawn.pack_release_poses(a, SPEC, np.random.default_rng(10))
    compose_spawn.pack_release_poses(b, SPEC, np.random.default_rng(10))
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.T_world_obj, y.T_world_obj)

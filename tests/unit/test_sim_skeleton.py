"""Skeleton by mesh contraction and k-means centres: known shapes give known centres."""

import numpy as np
import pytest

trimesh = pytest.importorskip("trimesh")
pytest.importorskip("sklearn")

from bingrasp.sim.config import SkeletonConfig
from bingrasp.sim.skeleton import cluster_centres, farthest_points, skeletonize

FINGER = 0.021


def _skeleton(mesh):
    return skeletonize(mesh, SkeletonConfig(), FINGER, np.random.default_rng(0))


def test_ring_gives_centres_around_the_ring():
    R, r = 0.035, 0.009
    s = _skeleton(trimesh.creation.torus(R, r, 48, 16))
    c = s.centres
    assert len(c) >= 5
    radial = np.linalg.norm(c[:, :2], axis=1)
    assert np.all(np.abs(radial - R) < 0.012), radial  # on the tube's centre line, not in the hole's middle
    assert np.all(np.abs(c[:, 2]) < 0.003)
    angles = np.sort(np.arctan2(c[:, 1], c[:, 0]))
    gaps = np.diff(np.concatenate([angles, angles[:1] + 2 * np.pi]))
    assert gaps.max() < np.pi / 2  # spread all the way round
    assert 50 <= len(s.points) <= 300


def test_cube_gives_its_centre():
    s = _skeleton(trimesh.creation.box([0.05, 0.05, 0.05]))
    assert len(s.centres) == 1
    assert np.linalg.norm(s.centres[0]) < 0.004
    assert np.ptp(s.points, axis=0).max() < 0.03  # contracted well inside the 50 mm cube


def test_long_bar_gives_several_centres_along_its_axis():
    s = _skeleton(trimesh.creation.box([0.2, 0.025, 0.025]))
    c = s.centres[np.argsort(s.centres[:, 0])]
    assert len(c) >= 3
    assert np.all(np.abs(c[:, 1:]) < 0.004)
    assert c[-1, 0] - c[0, 0] > 0.1
    assert np.all(np.diff(c[:, 0]) > 0.015)


def test_cluster_count_follows_radius_and_override():
    pts = np.column_stack([np.linspace(0, 0.2, 200), np.zeros(200), np.zeros(200)])
    rng = np.random.default_rng(1)
    assert len(cluster_centres(pts, 0.021, 12, 0, rng)) == 5  # 200 mm / (2 x 21 mm) -> 5
    assert len(cluster_centres(pts, 0.06, 12, 0, rng)) == 2
    assert len(cluster_centres(pts, 0.021, 12, 3, rng)) == 3  # fixed count overrides the rule


def test_skeleton_is_reproducible_and_farthest_points_spread():
    mesh = trimesh.creation.torus(0.035, 0.009, 48, 16)
    a, b = _skeleton(mesh), _skeleton(mesh)
    np.testing.assert_allclose(a.centres, b.centres)
    pts = farthest_points(np.random.default_rng(0).uniform(size=(1000, 3)), 50)
    assert len(pts) == 50 and len(np.unique(pts, axis=0)) == 50

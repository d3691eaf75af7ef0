"""Rigid transforms as 4x4 numpy arrays, named by frame: ``T_a_c = T_a_b @ T_b_c``.

Quaternion order is an interface detail: PyBullet uses xyzw, Blender wxyz. Convert
only at those boundaries with :func:`quat_xyzw_to_wxyz` / :func:`quat_wxyz_to_xyzw`.

Camera frames: bingrasp annotations use the OpenCV camera frame (x right, y down,
z forward along the optical axis). Blender cameras look down their local -z with y up;
:data:`T_BLENDERCAM_OPENCV` maps one to the other.
"""

from __future__ import annotations

import numpy as np

T_BLENDERCAM_OPENCV = np.diag([1.0, -1.0, -1.0, 1.0])
"""Transform from the OpenCV camera frame to Blender's camera frame (a 180 deg turn about x)."""


def make_transform(rotation: np.ndarray | None = None, translation=None) -> np.ndarray:
    """A 4x4 homogeneous transform from a 3x3 rotation and a translation in metres."""
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = np.asarray(rotation, dtype=float)
    if translation is not None:
        T[:3, 3] = np.asarray(translation, dtype=float)
    return T


def invert(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform (no general matrix inverse: R^T and -R^T t)."""
    T = np.asarray(T, dtype=float)
    R, t = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ t
    return out


def transform_points(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply ``T`` to an (N, 3) array of points."""
    points = np.asarray(points, dtype=float)
    return points @ np.asarray(T)[:3, :3].T + np.asarray(T)[:3, 3]


def quat_xyzw_to_wxyz(q) -> np.ndarray:
    """PyBullet (x, y, z, w) to Blender (w, x, y, z)."""
    q = np.asarray(q, dtype=float)
    return np.array([q[3], q[0], q[1], q[2]])


def quat_wxyz_to_xyzw(q) -> np.ndarray:
    """Blender (w, x, y, z) to PyBullet (x, y, z, w)."""
    q = np.asarray(q, dtype=float)
    return np.array([q[1], q[2], q[3], q[0]])


def quat_wxyz_to_matrix(q) -> np.ndarray:
    """Rotation matrix of a unit quaternion in (w, x, y, z) order."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat_wxyz(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix, with w >= 0."""
    R = np.asarray(R, dtype=float)
    trace = np.trace(R)
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.asarray(q)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def project_points(K: np.ndarray, points_cam: np.ndarray) -> np.ndarray:
    """Pinhole projection of (N, 3) points in the OpenCV camera frame to (N, 2) pixels (u, v).

    Pixel centres are at integer coordinates + 0.5 in the convention of the
    annotation schema: pixel (0, 0) covers u in [0, 1), v in [0, 1).
    """
    points_cam = np.atleast_2d(np.asarray(points_cam, dtype=float))
    uvw = points_cam @ np.asarray(K, dtype=float).T
    return uvw[:, :2] / uvw[:, 2:3]

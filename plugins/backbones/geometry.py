"""Rotation binning and the rigid transforms of SE(3) augmentation (numpy; no torch needed).

PerAct's convention, which RVT, RVT-2 and BridgeVLA share: a quaternion is turned into
extrinsic ``xyz`` Euler angles in degrees, each angle is shifted to [0, 360) and rounded
to one of ``360 / resolution`` bins (72 bins of 5 degrees). The bin after the last one
wraps to bin 0, so 177.6 and -180 degrees fall in the same bin. Quaternions here are
(w, x, y, z), as everywhere in lexibench.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.spatial.transform import Rotation

#: Degrees per rotation bin and bins per Euler axis (PerAct / RVT defaults).
ROTATION_RESOLUTION = 5.0
NUM_ROTATION_BINS = int(round(360.0 / ROTATION_RESOLUTION))


def quat_wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    """(..., 4) wxyz -> xyzw (scipy's order)."""
    q = np.asarray(q, dtype=np.float64)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def quat_xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    """(..., 4) xyzw -> wxyz."""
    q = np.asarray(q, dtype=np.float64)
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


def normalize_quat(q: np.ndarray) -> np.ndarray:
    """Unit quaternion(s) with a non-negative w (q and -q are the same rotation)."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def quat_to_euler(q_wxyz: np.ndarray) -> np.ndarray:
    """(..., 4) wxyz -> (..., 3) extrinsic xyz Euler angles in degrees, in [-180, 180]."""
    q = np.asarray(q_wxyz, dtype=np.float64)
    flat = q.reshape(-1, 4)
    with warnings.catch_warnings():
        # at a pitch of +-90 degrees scipy warns and sets z to 0 (x absorbs it): still the same rotation
        warnings.simplefilter("ignore", UserWarning)
        e = Rotation.from_quat(quat_wxyz_to_xyzw(flat)).as_euler("xyz", degrees=True)
    return e.reshape(q.shape[:-1] + (3,))


def euler_to_quat(euler_deg: np.ndarray) -> np.ndarray:
    """(..., 3) extrinsic xyz Euler degrees -> (..., 4) unit wxyz with w >= 0."""
    e = np.asarray(euler_deg, dtype=np.float64)
    q = Rotation.from_euler("xyz", e.reshape(-1, 3), degrees=True).as_quat()
    return normalize_quat(quat_xyzw_to_wxyz(q)).reshape(e.shape[:-1] + (4,))


def euler_to_bins(euler_deg: np.ndarray, resolution: float = ROTATION_RESOLUTION) -> np.ndarray:
    """Euler degrees -> integer bins in [0, 360 / resolution); 360 degrees wraps to bin 0."""
    n = int(round(360.0 / resolution))
    e = np.asarray(euler_deg, dtype=np.float64)
    bins = np.round((e + 180.0) / resolution).astype(np.int64)
    return np.mod(bins, n)


def bins_to_euler(bins: np.ndarray, resolution: float = ROTATION_RESOLUTION) -> np.ndarray:
    """Integer bins -> the bin's Euler angle in degrees, in [-180, 180)."""
    return np.asarray(bins, dtype=np.float64) * resolution - 180.0


def quat_to_bins(q_wxyz: np.ndarray, resolution: float = ROTATION_RESOLUTION) -> np.ndarray:
    """(..., 4) wxyz -> (..., 3) rotation bins (x, y, z)."""
    return euler_to_bins(quat_to_euler(q_wxyz), resolution)


def bins_to_quat(bins: np.ndarray, resolution: float = ROTATION_RESOLUTION) -> np.ndarray:
    """(..., 3) rotation bins -> (..., 4) unit wxyz quaternion."""
    return euler_to_quat(bins_to_euler(bins, resolution))


def quat_angle_deg(a_wxyz: np.ndarray, b_wxyz: np.ndarray) -> np.ndarray:
    """Geodesic angle in degrees between two (batches of) rotations."""
    a = normalize_quat(a_wxyz)
    b = normalize_quat(b_wxyz)
    dot = np.clip(np.abs(np.sum(a * b, axis=-1)), 0.0, 1.0)
    return np.degrees(2.0 * np.arccos(dot))


def yaw_matrix(theta_rad: float) -> np.ndarray:
    """3x3 rotation about the world z axis."""
    c, s = np.cos(theta_rad), np.sin(theta_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotate_quat_world(R: np.ndarray, q_wxyz: np.ndarray) -> np.ndarray:
    """Left-multiply orientation(s) ``q`` by the world-frame rotation matrix ``R``."""
    rq = Rotation.from_matrix(R) * Rotation.from_quat(quat_wxyz_to_xyzw(np.asarray(q_wxyz).reshape(-1, 4)))
    return normalize_quat(quat_xyzw_to_wxyz(rq.as_quat())).reshape(np.shape(q_wxyz))


def apply_se3_augmentation(points_xyz: np.ndarray, positions: np.ndarray, quats: np.ndarray,
                           centre: np.ndarray, shift: np.ndarray, yaw_rad: float):
    """PerAct's augmentation: rotate about the vertical axis through ``centre`` by ``yaw_rad``,
    then translate by ``shift``; applied alike to cloud points, target/proprio positions
    and orientations so the sample stays consistent.

    Returns ``(points, positions, quats)`` transformed (inputs are not modified).
    """
    R = yaw_matrix(yaw_rad)
    c = np.asarray(centre, dtype=np.float64)
    t = np.asarray(shift, dtype=np.float64)

    def move(p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, dtype=np.float64)
        return ((p - c) @ R.T + c + t).astype(np.float32)

    return move(points_xyz), move(positions), rotate_quat_world(R, quats).astype(np.float32)

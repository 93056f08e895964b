"""Rotation binning (72 bins of 5 degrees per Euler axis) and SE(3) augmentation."""

from __future__ import annotations

import numpy as np

from lexibench_plugins.backbones import geometry as G


def test_bins_round_trip_random_rotations():
    rng = np.random.default_rng(0)
    q = G.normalize_quat(rng.normal(size=(500, 4)))
    back = G.bins_to_quat(G.quat_to_bins(q))
    # each Euler angle is off by at most 2.5 degrees, so the composed rotation by at most 7.5
    err = G.quat_angle_deg(q, back)
    assert err.max() <= 7.5 + 1e-6
    assert np.median(err) < 3.0
    bins = G.quat_to_bins(q)
    assert bins.min() >= 0 and bins.max() < G.NUM_ROTATION_BINS


def test_bin_centres_are_exact():
    # canonical Euler angles have a pitch in (-90, 90) degrees (bins 19..53): outside it
    # (x, y, z) and (x + 180, 180 - y, z + 180) are the same rotation
    bins = np.array([[0, 36, 71], [5, 20, 40], [70, 52, 1]])
    assert np.array_equal(G.quat_to_bins(G.bins_to_quat(bins)), bins)


def test_wrap_at_360_degrees():
    # 179 and -180 degrees and 180 all land in bin 0 (= -180); 177 rounds up into that bin too
    e = np.array([[180.0, 0.0, -180.0], [177.6, 0.0, 179.0], [-177.4, 0.0, 2.4]])
    b = G.euler_to_bins(e)
    assert b[0].tolist() == [0, 36, 0]
    assert b[1].tolist() == [0, 36, 0]
    assert b[2].tolist() == [1, 36, 36]
    assert G.bins_to_euler(np.array([0, 71])).tolist() == [-180.0, 175.0]
    # a rotation of 178 degrees about z and one of -178 are 4 degrees apart and share a bin
    qa, qb = G.euler_to_quat(np.array([0.0, 0.0, 178.0])), G.euler_to_quat(np.array([0.0, 0.0, -178.0]))
    assert G.quat_to_bins(qa)[2] == G.quat_to_bins(qb)[2] == 0


def test_top_down_grasp_bins():
    top_down = np.array([0.0, 1.0, 0.0, 0.0])  # 180 degrees about x (ManiSkill's Panda pointing down)
    assert G.quat_to_bins(top_down).tolist() == [0, 36, 36]


def test_augmentation_is_rigid_and_consistent():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-0.3, 0.3, (50, 3))
    pos = pts[:2].copy()
    quats = G.normalize_quat(rng.normal(size=(2, 4)))
    centre = np.array([0.0, 0.0, 0.3])
    p2, pos2, q2 = G.apply_se3_augmentation(pts, pos, quats, centre, np.array([0.1, -0.05, 0.02]), np.radians(30))
    d1 = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    d2 = np.linalg.norm(p2[:, None] - p2[None], axis=-1)
    assert np.allclose(d1, d2, atol=1e-5)
    assert np.allclose(p2[:2], pos2, atol=1e-6)  # targets move with the cloud
    # orientations are left-multiplied by the same world yaw
    rel = G.yaw_matrix(np.radians(30))
    from scipy.spatial.transform import Rotation as R
    expect = (R.from_matrix(rel) * R.from_quat(G.quat_wxyz_to_xyzw(quats))).as_quat()
    assert np.allclose(G.quat_angle_deg(G.quat_xyzw_to_wxyz(expect), q2), 0.0, atol=1e-3)

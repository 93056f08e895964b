"""The backbone pipeline on real PickCube demos: what a policy sees at evaluation matches
what it trained on, and a small RVT fits a handful of real samples with the shared training
loop (a model that cannot fit its own training set points at a pipeline defect, not at a
training budget)."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="module")
def pick_demos(tmp_path_factory):
    """Two real PickCube demos (front + wrist cameras, 64 px) and their training samples."""
    from lexibench.plugins import get_registry
    from lexibench_plugins.backbones.samples import build_samples
    from lexibench_plugins.maniskill.demos import collect_task
    from lexibench_plugins.maniskill.experts.runner import task_spec_for

    out = tmp_path_factory.mktemp("fit-demos")
    sim = get_registry().build("simulator", "maniskill", cameras=["front", "wrist"], image_size=64,
                               point_cloud=False)
    task = task_spec_for("PickCube-v1")
    try:
        res = collect_task(sim, "test/fit", task, 2, out)
    finally:
        sim.close()
    assert res.kept == 2
    samples = build_samples([out / f"{task.name}.h5"], ("front", "wrist"), 2048, None, out / "cache")
    return task, out, samples


def test_evaluation_cloud_matches_the_training_cloud(pick_demos):
    """Reset to a demo's scene: the live point cloud (simulator path) and the training
    sample's cloud (rebuilt from the stored images) are the same scene."""
    from scipy.spatial import cKDTree

    from lexibench.plugins import get_registry
    from lexibench_plugins.backbones.samples import observation_batch
    from lexibench_plugins.backbones.rvt import RVTConfig
    from lexibench_plugins.maniskill.demos import load_demos
    from lexibench_plugins.maniskill.experts.runner import task_spec_for

    task, out, samples = pick_demos
    demo = load_demos(out / f"{task.name}.h5")[0]
    sim = get_registry().build("simulator", "maniskill", cameras=["front", "wrist"], image_size=64)
    try:
        obs = sim.reset(task_spec_for("PickCube-v1"), int(demo.env_seed), demo.instruction)
    finally:
        sim.close()
    cfg = RVTConfig(num_points=2048)
    live = observation_batch([obs], cfg, np.zeros((1, 384), np.float32))
    i = int(np.where((samples.demo_id == 0) & (samples.keyframe == 0))[0][0])
    train_pts = samples.points[i, :samples.counts[i]].astype(np.float32)
    live_pts = live["points"][0, :int(live["point_mask"][0].sum())].numpy()
    assert abs(len(live_pts) - len(train_pts)) <= 0.1 * len(train_pts)
    d, j = cKDTree(train_pts[:, :3]).query(live_pts[:, :3])
    assert np.median(d) < 0.01
    assert np.median(np.abs(live_pts[:, 3:] - train_pts[j, 3:])) < 0.05  # same colours
    # the proprioception the policy gets is the one training stored
    np.testing.assert_allclose(live["proprio"][0, 3:6].numpy() * cfg.scene_half + np.asarray(cfg.scene_centre),
                               samples.tcp_position[i], atol=1e-3)


def test_small_rvt_fits_real_samples(pick_demos, tmp_path):
    import torch

    from lexibench_plugins.backbones.geometry import bins_to_quat, quat_angle_deg
    from lexibench_plugins.backbones.language import encode
    from lexibench_plugins.backbones.rvt import RVTConfig
    from lexibench_plugins.backbones.samples import make_batch
    from lexibench_plugins.backbones.training import TrainOptions, load_checkpoint, train

    _task, _out, samples = pick_demos
    cfg = RVTConfig(resolution=32, patch=4, d_model=64, heads=4, view_layers=1, cross_layers=1, feat_channels=16,
                    head_hidden=128, num_points=2048)
    lang = encode(samples.instructions)
    train("rvt", samples, cfg, tmp_path / "ckpt", TrainOptions(steps=300, batch_size=8, lr=1e-3, warmup_steps=20,
                                                               augment=False, save_every=0),
          lang=lang, progress=False, log=lambda s: None)
    model, meta = load_checkpoint(tmp_path / "ckpt")
    assert meta["train"]["finished"] and meta["train"]["step"] == 300
    idx = np.arange(len(samples))
    batch = make_batch(samples, idx, model.config, lang)
    with torch.no_grad():
        pred = model.predict(batch)
    err = (pred["position"] - batch["target_pos"]).norm(dim=-1).numpy()
    ang = quat_angle_deg(bins_to_quat(pred["rot_bins"].numpy()), batch["target_quat"].numpy())
    # one 32 px view pixel is 2.8 cm; predicting the mean target is off by ~6 cm here
    mean_err = (batch["target_pos"] - batch["target_pos"].mean(0)).norm(dim=-1).numpy()
    assert np.median(err) < 0.03 and np.median(err) < np.median(mean_err) / 2, (err, mean_err)
    assert np.median(ang) < 10.0, ang
    assert (pred["gripper_open"].long() == batch["target_grip"]).all()

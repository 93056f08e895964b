"""lexibench inspect: one real observation, written as a user can look at it."""

from __future__ import annotations

import json

import numpy as np

from ..helpers import lexibench


def test_inspect_writes_the_observation_and_the_public_context(tmp_path):
    out = tmp_path / "insp"
    r = lexibench("inspect", "--suite", "smoke", "--task", "pick_cube", "--seed", "1", "--sim-option", "image_size=64",
                  "--out", str(out), timeout=300)
    assert r.returncode == 0, r.stderr
    for name in ("front_rgb.png", "front_depth.png", "front_segmentation.png", "wrist_rgb.png", "point_cloud.png",
                 "point_cloud.ply", "observation.npz", "observation.json"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "observation.json").read_text())
    assert summary["task"] == "pick_cube" and summary["cameras"]["front"]["rgb"]["shape"] == [64, 64, 3]
    public = summary["context_of_a_learned_policy"]
    assert public["task"]["name"] == "" and "pick_cube" not in json.dumps(public)
    with np.load(out / "observation.npz") as z:
        assert z["point_cloud"].shape[1] == 6 and z["front_depth"].dtype == np.float32
        assert z["proprio_tcp_position"].shape == (3,)
    ply = (out / "point_cloud.ply").read_text().splitlines()
    assert ply[0] == "ply" and f"element vertex {summary['point_cloud']['shape'][0]}" in ply
    bad = lexibench("inspect", "--suite", "smoke", "--task", "nope")
    assert bad.returncode == 2 and "unknown task 'nope'" in bad.stderr and bad.stderr.count("\n") == 1

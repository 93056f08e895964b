"""The AtomAction dataset: normalization formulas, build (storage, index, resume, overrides),
loader (items, filters, splits, padding), stats / show / granularity, bad input.

The fast tests build a tiny dataset from constructed demos (no simulator): a min-jerk
motion per phase with a stop at each phase end, gripper closing at grasp, contact forces
while closed, and camera images whose pixel value encodes the observation index.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from lexibench.errors import LexibenchError

torch = pytest.importorskip("torch")
h5py = pytest.importorskip("h5py")

from lexibench_plugins.lexicon.dataset import normalize as N  # noqa: E402
from lexibench_plugins.lexicon.dataset import store  # noqa: E402
from lexibench_plugins.maniskill.demos import Demo, write_demos  # noqa: E402

PICK_PLACE = (["approach", "grasp", "lift", "transfer", "place"], ["cube", "cube", "cube", "cube", "plate"],
              [18, 12, 15, 22, 14])
DRAWER = (["approach", "grasp", "pull"], ["handle", "handle", "drawer"], [20, 10, 25])


# -- constructed demos ---------------------------------------------------------------
def _minjerk(n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)
    return 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5


def make_demo(task: str, env_seed: int, phases, objects, lengths, cams=("front", "wrist"), size=8,
              rng_seed=0) -> Demo:
    rng = np.random.default_rng(rng_seed)
    q, p, grip = np.zeros(7), np.array([0.1, 0.0, 0.2]), 0.0
    rows: dict[str, list] = {k: [] for k in ("tcp_position", "tcp_quaternion", "joint_positions", "joint_velocities",
                                              "joint_torques", "finger_positions", "gripper_contact_forces",
                                              "gripper_closed")}
    ends, t = [], 0
    for k, (ph, L) in enumerate(zip(phases, lengths)):
        dq, dp = rng.uniform(-0.4, 0.4, 7), rng.uniform(-0.1, 0.1, 3)
        prof = _minjerk(L)
        after = 1.0 if ph == "grasp" else (0.0 if ph == "place" else grip)
        for i in range(L):
            g = after if i >= L - 3 else grip
            vel = (prof[i] - (prof[i - 1] if i else 0.0)) * dq * 20
            yaw = 0.1 * k + 0.05 * prof[i]
            rows["tcp_position"].append(p + prof[i] * dp)
            rows["tcp_quaternion"].append([0.0, math.cos(yaw / 2), math.sin(yaw / 2), 0.0])
            rows["joint_positions"].append(q + prof[i] * dq)
            rows["joint_velocities"].append(vel)
            rows["joint_torques"].append(0.5 * vel + 3.0 * g)
            rows["finger_positions"].append([0.04 - 0.03 * g] * 2)
            rows["gripper_contact_forces"].append([0, 5.0 * g, 0, 0, -5.0 * g, 0])
            rows["gripper_closed"].append([g])
        q, p, grip = q + dq, p + dp, after
        t += L
        ends.append(t - 1)
    K = len(phases)
    obs = {}
    for c, cam in enumerate(cams):
        rgb = np.zeros((K + 1, size, size, 3), np.uint8)
        for j in range(K + 1):
            rgb[j] = 10 * j + c  # the pixel value says which observation (and camera) it is
        obs[cam] = {"rgb": rgb, "depth": np.ones((K + 1, size, size), np.float32) * np.arange(K + 1)[:, None, None],
                    "segmentation": np.tile(np.arange(K + 1, dtype=np.int32)[:, None, None], (1, size, size)),
                    "intrinsic": np.tile(np.eye(3, dtype=np.float32), (K + 1, 1, 1)),
                    "extrinsic": np.tile(np.eye(4, dtype=np.float32)[:3], (K + 1, 1, 1))}
    return Demo(task=task, sim_task=task, env_seed=env_seed, instruction="", variation=0, success=True,
                state={k: np.asarray(v, np.float32) for k, v in rows.items()}, keyframe_ends=np.asarray(ends),
                phases=list(phases), objects=list(objects), statuses=["reached"] * K,
                actions={"position": np.zeros((K, 3)), "quaternion": np.tile([1.0, 0, 0, 0], (K, 1)),
                         "gripper_open": np.ones(K, bool), "ignore_collisions": np.zeros(K, bool)},
                observations=obs, proprio={})


def write_suite(path: Path, tasks) -> Path:
    path.write_text(yaml.safe_dump({"name": "tinyatom", "simulator": "maniskill", "seeds": [0], "episodes": 1,
                                    "tasks": tasks}, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def demo_env(tmp_path_factory):
    """Demo files for two tasks (3 + 2 demos) and a suite naming them."""
    root = tmp_path_factory.mktemp("atom")
    demos = root / "demos"
    pp = [make_demo("pick_thing", 100 + i, *PICK_PLACE, rng_seed=i) for i in range(3)]
    dr = [make_demo("open_thing", 200 + i, *DRAWER, rng_seed=10 + i) for i in range(2)]
    write_demos(demos / "pick_thing.h5", pp)
    write_demos(demos / "open_thing.h5", dr)
    suite = write_suite(root / "tinyatom.yaml", [
        {"name": "pick_thing", "sim_task": "PickThing-v0", "split": "seen", "instruction": "pick up the cube"},
        {"name": "open_thing", "sim_task": "OpenThing-v0", "split": "unseen", "instruction": "open the drawer"},
    ])
    return {"root": root, "demos": demos, "suite": suite, "pp": pp, "dr": dr}


@pytest.fixture(scope="module")
def built(demo_env):
    from lexibench_plugins.lexicon.dataset.build import build_dataset

    out = demo_env["root"] / "ds"
    manifest = build_dataset(out, suite=str(demo_env["suite"]), demos_dir=demo_env["demos"], describer="templates",
                             log=lambda s: None)
    return {**demo_env, "out": out, "manifest": manifest}


# -- normalization formulas ----------------------------------------------------------
def test_quantile_normalization_hand_computed():
    s = np.arange(101, dtype=float)[:, None]  # Q01 = 1, Q99 = 99 with linear interpolation
    stats = N.compute_stats([{**_zero_state(101), "tcp_position": np.repeat(s, 3, axis=1)}])
    f = stats["fields"]["tcp_position"]
    assert f["q01"] == pytest.approx([1.0] * 3) and f["q99"] == pytest.approx([99.0] * 3)
    out = N.quantile_normalize(np.array([1.0, 50.0, 99.0, 148.0]), 1.0, 99.0)
    assert out == pytest.approx([-1.0, 0.0, 1.0, 2.0])  # unclipped beyond Q99
    # a constant dimension: the denominator is eps, so s = Q01 maps to -1 and s = Q01 + 1e-6 to +1
    assert N.quantile_normalize(np.array([2.0, 2.0 + 1e-6]), 2.0, 2.0) == pytest.approx([-1.0, 1.0])


def test_zscore_normalization_hand_computed():
    s = np.array([1.0, 2.0, 3.0])
    sigma = math.sqrt(2.0 / 3.0)  # population standard deviation
    assert N.zscore_normalize(s, 2.0, sigma) == pytest.approx([-1 / sigma, 0.0, 1 / sigma])
    state = _zero_state(3)
    state["joint_positions"] = np.repeat(s[:, None], 7, axis=1)
    st = N.compute_stats([state])["fields"]["joint_positions"]
    assert st["mean"] == pytest.approx([2.0] * 7) and st["std"] == pytest.approx([sigma] * 7)
    assert N.zscore_normalize(np.array([5.0]), 5.0, 0.0) == pytest.approx([0.0])  # sigma floored at eps


def test_quat_to_rot6d_known_rotations():
    h = math.sqrt(0.5)
    assert N.quat_to_rot6d(np.array([1.0, 0, 0, 0])) == pytest.approx([1, 0, 0, 0, 1, 0])
    # 90 degrees about z: R = [[0,-1,0],[1,0,0],[0,0,1]] -> columns (0,1,0), (-1,0,0)
    assert N.quat_to_rot6d(np.array([h, 0, 0, h])) == pytest.approx([0, 1, 0, -1, 0, 0], abs=1e-12)
    # 180 degrees about x: R = diag(1,-1,-1)
    assert N.quat_to_rot6d(np.array([0.0, 1, 0, 0])) == pytest.approx([1, 0, 0, 0, -1, 0], abs=1e-12)
    # 90 degrees about y: R = [[0,0,1],[0,1,0],[-1,0,0]]; a non-unit quaternion is normalized first
    assert N.quat_to_rot6d(np.array([2 * h, 0, 2 * h, 0])) == pytest.approx([0, 0, -1, 0, 1, 0], abs=1e-12)


def test_normalizer_layout_matches_vqaa():
    from lexibench_plugins.lexicon.vqaa import INPUT_DIM, LAYOUT

    rng = np.random.default_rng(0)
    states = [{k: rng.normal(size=(20, d)).astype(np.float32) for k, d in _dims().items()} for _ in range(3)]
    for s in states:
        s["gripper_closed"] = (rng.random((20, 1)) > 0.5).astype(np.float32)
        s["tcp_quaternion"] = np.tile([1.0, 0, 0, 0], (20, 1)).astype(np.float32)
    stats = N.compute_stats(states)
    x = N.Normalizer(stats)(states[0])
    assert x.shape == (20, INPUT_DIM) and x.dtype == np.float32
    np.testing.assert_allclose(x[:, LAYOUT["ee_rot6d"]], np.tile([1, 0, 0, 0, 1, 0], (20, 1)), atol=1e-6)
    np.testing.assert_array_equal(x[:, 38], states[0]["gripper_closed"][:, 0])
    q = stats["fields"]["joint_velocities"]
    expect = 2 * (states[0]["joint_velocities"] - np.array(q["q01"])) / (np.array(q["q99"]) - np.array(q["q01"])) - 1
    np.testing.assert_allclose(x[:, LAYOUT["joint_vel"]], expect, rtol=1e-5, atol=1e-5)
    z = stats["fields"]["finger_positions"]
    expect = (states[0]["finger_positions"] - np.array(z["mean"])) / np.array(z["std"])
    np.testing.assert_allclose(x[:, LAYOUT["gripper_qpos"]], expect, rtol=1e-5, atol=1e-5)


def _dims():
    from lexibench_plugins.maniskill.state import STATE_FIELDS

    return STATE_FIELDS


def _zero_state(T):
    return {k: np.zeros((T, d), np.float32) for k, d in _dims().items()}


def test_malformed_stats_rejected(tmp_path):
    p = tmp_path / "normalization.json"
    p.write_text("{not json")
    with pytest.raises(LexibenchError):
        N.load_stats(p)
    p.write_text(json.dumps({"fields": {"tcp_position": {"method": "zscore"}}}))
    with pytest.raises(LexibenchError):
        N.load_stats(p)


# -- padding and masks ----------------------------------------------------------------
def test_collate_pads_and_masks():
    from lexibench_plugins.lexicon.dataset.loader import collate

    items = [{"x": torch.ones(3, 39), "label": 1, "task": "a", "id": "a/v0/e0/p0", "action": "grasp",
              "descriptions": {"short": "x"}, "start_image": torch.zeros(3, 4, 4), "end_image": torch.zeros(3, 4, 4)},
             {"x": 2 * torch.ones(5, 39), "label": 2, "task": "b", "id": "b/v0/e0/p0", "action": "lift",
              "descriptions": {"short": "y"}, "start_image": torch.ones(3, 4, 4), "end_image": torch.ones(3, 4, 4)}]
    b = collate(items)
    assert b["x"].shape == (2, 5, 39) and b["mask"].shape == (2, 5)
    assert b["mask"].tolist() == [[True] * 3 + [False] * 2, [True] * 5]
    assert float(b["x"][0, 3:].abs().sum()) == 0.0 and float(b["x"][0, :3].mean()) == 1.0
    assert b["length"].tolist() == [3, 5] and b["label"].tolist() == [1, 2]
    assert b["id"] == ["a/v0/e0/p0", "b/v0/e0/p0"] and b["start_image"].shape == (2, 3, 4, 4)
    with pytest.raises(LexibenchError):
        collate([])


# -- build: storage, index, hierarchy ---------------------------------------------------
def test_index_and_hierarchy_consistent(built):
    out, m = built["out"], built["manifest"]
    df = store.read_index(out)
    assert len(df) == 3 * 5 + 2 * 3 == m["counts"]["samples"]
    assert df["id"].is_unique
    assert set(df["split"]) == {"seen", "unseen"}
    assert m["counts"]["per_action"]["approach"] == 5 and m["counts"]["per_action"]["pull"] == 2
    assert "wipe" in m["actions_missing"] and "pull" not in m["actions_missing"]
    demos = {("pick_thing", i): d for i, d in enumerate(built["pp"])}
    demos.update({("open_thing", i): d for i, d in enumerate(built["dr"])})
    for r in df.itertuples():
        assert r.shard == f"shards/{r.action}.h5"
        assert r.id == f"{r.task}/v{r.variation}/e{r.episode}/p{r.phase}"
        assert r.group == f"{r.task}/v{r.variation}/e{r.episode}_p{r.phase}"
        demo = demos[(r.task, r.episode)]
        assert r.action == demo.phases[r.phase] and r.env_seed == demo.env_seed
        assert r.prev_label == (demo.phases[r.phase - 1] if r.phase else "")
        assert r.next_label == (demo.phases[r.phase + 1] if r.phase + 1 < len(demo.phases) else "")
        with h5py.File(out / r.shard, "r") as f:
            g = f[r.group]
            assert g.attrs["id"] == r.id and g.attrs["action"] == r.action
            assert sorted(g["state"]) == sorted(_dims())
            for k, arr in demo.state.items():
                np.testing.assert_array_equal(g["state"][k][()], arr[r.start_frame:r.end_frame + 1])
            assert len(g["state"]["tcp_position"]) == r.length
            assert sorted(g["obs"]) == ["front", "wrist"]
            assert g["obs"]["front"]["rgb"].shape == (2, 8, 8, 3)
            assert set(g["obs"]["wrist"]) >= {"rgb", "depth", "segmentation"}
            # the images are the recorded nearest observations
            assert int(g["obs"]["front"]["rgb"][0][0, 0, 0]) == 10 * r.start_obs
            assert int(g["obs"]["wrist"]["rgb"][1][0, 0, 0]) == 10 * r.end_obs + 1
            assert int(g["obs"]["front"]["segmentation"][1][0, 0]) == r.end_obs
        frames = np.concatenate([[-1], demo.keyframe_ends])
        assert r.start_offset == frames[r.start_obs] - (r.start_frame - 1)
        assert r.end_offset == frames[r.end_obs] - r.end_frame
        assert all(getattr(r, f"desc_{s}") for s in m["styles"])
    assert len(m["styles"]) == 8
    seg = m["segmentation"]
    assert seg["overall"]["demos"] == 5 and set(seg["per_task"]) == {"pick_thing", "open_thing"}
    assert json.loads((out / "normalization.json").read_text())["fields"]["tcp_position"]["method"] == "quantile"
    assert yaml.safe_load((out / "mismatches.yaml").read_text()) in (None, [])
    assert not list((out / "work").glob("*.h5")) and not list(out.rglob("*.partial"))


def test_nearest_observation():
    from lexibench_plugins.lexicon.dataset.build import nearest_observation, observation_frames

    frames = observation_frames([9, 19, 29])
    assert frames.tolist() == [-1, 9, 19, 29]
    assert nearest_observation(frames, -1) == (0, 0)
    assert nearest_observation(frames, 21) == (2, -2)
    assert nearest_observation(frames, 14) == (1, -5)  # a tie goes to the earlier observation
    assert nearest_observation(frames, 40) == (3, -11)


# -- loader -------------------------------------------------------------------------------
def test_items_have_vqaa_layout(built):
    from lexibench_plugins.lexicon.dataset.loader import AtomActionDataset, label_names
    from lexibench_plugins.maniskill.atomic_actions import ATOMIC_ACTIONS

    ds = AtomActionDataset(built["out"], split="all")
    assert len(ds) == 21 and ds.label_names == list(ATOMIC_ACTIONS) == label_names
    assert ds.normalization == json.loads((built["out"] / "normalization.json").read_text())
    it = ds[0]
    assert it["x"].dtype == torch.float32 and it["x"].shape[1] == 39
    assert it["start_image"].shape == (3, 8, 8) and 0.0 <= float(it["start_image"].min()) <= 1.0
    assert float(it["end_image"].max()) <= 1.0
    assert ds.label_names[it["label"]] == it["action"] and set(it["descriptions"]) == set(ds.styles)
    raw = ds.raw_state(0)
    np.testing.assert_allclose(it["x"].numpy(), N.Normalizer(ds.normalization)(raw))
    small = AtomActionDataset(built["out"], split="all", image_size=4, camera="wrist")[0]
    assert small["start_image"].shape == (3, 4, 4)
    assert AtomActionDataset(built["out"], split="all")[0]["start_image"][0, 0, 0] * 255 == pytest.approx(
        10 * int(ds.index.iloc[0]["start_obs"]), abs=1e-3)
    assert "start_image" not in AtomActionDataset(built["out"], split="all", images=False)[0]


def test_vqaa_loads_the_dataset(built):
    from lexibench_plugins.lexicon.vqaa.data import dataset_normalization, load_segments
    from lexibench_plugins.lexicon.vqaa.synthetic import collate_segments

    ds = load_segments(built["out"], split="train")
    batch = collate_segments([ds[i] for i in range(min(4, len(ds)))])
    assert batch["x"].shape[2] == 39 and batch["start_image"].shape[1] == 3
    assert dataset_normalization(ds)["fields"]["joint_positions"]["method"] == "zscore"


def test_filters(built):
    from lexibench_plugins.lexicon.dataset.loader import AtomActionDataset

    out = built["out"]
    assert {it["action"] for it in AtomActionDataset(out, split="all", actions=["pull", "grasp"], images=False)} \
        == {"pull", "grasp"}
    assert len(AtomActionDataset(out, split="all", actions="pull", images=False)) == 2
    assert {AtomActionDataset(out, split="all", tasks=["open_thing"], images=False)[i]["task"] for i in range(6)} \
        == {"open_thing"}
    assert len(AtomActionDataset(out, split="all", task_split="unseen", images=False)) == 6
    assert len(AtomActionDataset(out, split="all", task_split=["seen", "unseen"], images=False)) == 21
    assert len(AtomActionDataset(out, split="all", task_split="extra", images=False)) == 0
    for bad in ({"actions": ["fly"]}, {"tasks": ["nope"]}, {"task_split": "test"}, {"split": "test"},
                {"camera": "left_shoulder"}, {"val_fraction": 1.5}):
        with pytest.raises(LexibenchError):
            AtomActionDataset(out, **bad)


def test_split_deterministic_by_episode(built):
    from lexibench_plugins.lexicon.dataset.loader import AtomActionDataset

    out = built["out"]
    kw = dict(images=False, val_fraction=0.4)
    train, val = AtomActionDataset(out, "train", **kw), AtomActionDataset(out, "val", **kw)
    assert train.ids == AtomActionDataset(out, "train", **kw).ids
    assert set(train.ids) | set(val.ids) == set(AtomActionDataset(out, "all", images=False).ids)
    assert not set(train.ids) & set(val.ids)
    episodes = lambda ds: {i.rsplit("/", 1)[0] for i in ds.ids}  # noqa: E731
    assert not episodes(train) & episodes(val)  # every phase of an episode on one side
    fr = [store.holdout_fraction(t, s, 0) for t, s in [("pick_thing", 100 + i) for i in range(3)] +
          [("open_thing", 200 + i) for i in range(2)]]
    assert len(val.ids) == sum(5 if t == "pick_thing" else 3 for t, f in
                               zip(["pick_thing"] * 3 + ["open_thing"] * 2, fr) if f < 0.4)
    assert store.holdout_fraction("a", 1, 0) == store.holdout_fraction("a", 1, 0) != store.holdout_fraction("a", 1, 1)


# -- resume, overrides, mismatches ------------------------------------------------------
def test_build_resume_and_overrides(demo_env, tmp_path, monkeypatch):
    from lexibench_plugins.lexicon.dataset import build as B

    out = tmp_path / "ds"
    logs: list[str] = []
    B.build_dataset(out, suite=str(demo_env["suite"]), demos_dir=demo_env["demos"], describer="templates",
                    tasks=["pick_thing"], log=logs.append)
    first = store.read_index(out)
    calls: list[str] = []
    real = B.process_task
    monkeypatch.setattr(B, "process_task", lambda job: calls.append(job.task) or real(job))
    monkeypatch.delenv("LEXIBENCH_LLM_BASE_URL", raising=False)
    # "auto" without an endpoint is the templates build: pick_thing was done before
    m = B.build_dataset(out, suite=str(demo_env["suite"]), demos_dir=demo_env["demos"], describer="auto",
                        log=logs.append)
    assert calls == ["open_thing"]
    assert any("pick_thing: done before" in s for s in logs)
    second = store.read_index(out)
    assert len(second) == len(first) + 6 == m["counts"]["samples"]
    keep = second[second["task"] == "pick_thing"].reset_index(drop=True)
    assert keep[["id", "start_frame", "end_frame", "desc_short"]].equals(first[["id", "start_frame", "end_frame",
                                                                                 "desc_short"]])
    with h5py.File(out / "shards" / "approach.h5", "r") as f:  # old and new samples side by side
        assert "pick_thing/v0/e0_p0" in f and "open_thing/v0/e1_p0" in f

    # an override with the wrong count leaves that demo out and lists it in mismatches.yaml
    d = demo_env["dr"][0]
    ov = tmp_path / "ov.yaml"
    ov.write_text(yaml.safe_dump([{"task": "open_thing", "env_seed": int(d.env_seed), "boundaries": [20]}]))
    calls.clear()
    m = B.build_dataset(out, suite=str(demo_env["suite"]), demos_dir=demo_env["demos"], describer="templates",
                        overrides_path=ov, log=logs.append)
    assert calls == ["open_thing"]  # the override changed that task's inputs only
    assert m["counts"]["mismatched_demos"] == 1 and m["counts"]["samples"] == len(second) - 3
    listed = yaml.safe_load((out / "mismatches.yaml").read_text())
    assert listed[0]["task"] == "open_thing" and listed[0]["env_seed"] == d.env_seed
    # fixing it (the ground-truth boundaries) brings the demo back, marked as an override
    listed[0]["boundaries"] = [int(x) for x in d.phase_starts[1:]]
    ov.write_text(yaml.safe_dump(listed))
    B.build_dataset(out, suite=str(demo_env["suite"]), demos_dir=demo_env["demos"], describer="templates",
                    overrides_path=ov, log=logs.append)
    df = store.read_index(out)
    assert len(df) == len(second)
    assert set(df[(df["task"] == "open_thing") & (df["episode"] == 0)]["segment_source"]) == {"override"}


# -- stats, show, granularity -------------------------------------------------------------
def test_stats_and_show(built, tmp_path):
    from lexibench_plugins.lexicon.dataset.stats import counts, plot, render_tables, show_sample

    c = counts(built["out"])
    assert c["per_action"]["transfer"] == 3 and c["per_task"] == {"pick_thing": 15, "open_thing": 6}
    text = render_tables(c)
    assert "pick_thing" in text and "missing action types:" in text and "wipe" in text
    png = plot(c, tmp_path / "stats.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out, written = show_sample(built["out"], "pick_thing/v0/e1/p2", tmp_path / "show")
    assert "lift" in out and "pick up the cube" in out and "observation" in out
    assert (tmp_path / "show" / "front_start_rgb.png").is_file() and (tmp_path / "show" / "wrist_end_depth.png").is_file()
    assert len(written) == 2 * 2 * 3
    with pytest.raises(LexibenchError):
        show_sample(built["out"], "pick_thing/v0/e9/p9", tmp_path / "x")


def test_cluster_metrics_separated_clusters():
    from lexibench_plugins.lexicon.dataset.granularity import cluster_metrics

    X = np.array([[0.0, 0], [0, 1], [10, 0], [10, 1]])
    m = cluster_metrics(X, ["a", "a", "b", "b"])
    # centroids (0, .5) and (10, .5): intra distance 0.5, inter 10
    assert m["intra_distance"] == pytest.approx(0.5) and m["inter_intra_ratio"] == pytest.approx(20.0)
    assert m["silhouette"] > 0.9 and m["davies_bouldin"] < 0.2
    with pytest.raises(LexibenchError):
        cluster_metrics(X, ["a"] * 4)


def test_granularity(built):
    from lexibench_plugins.lexicon.dataset.granularity import FAMILY_OF, compare, relative_sequence, render
    from lexibench_plugins.maniskill.atomic_actions import ATOMIC_ACTIONS

    assert set(FAMILY_OF) <= set(ATOMIC_ACTIONS) and set(FAMILY_OF.values()) == {"pick", "place", "open", "close",
                                                                                   "turn"}
    seq = relative_sequence(built["pp"][0].state)
    assert seq.shape == (32, 7) and np.allclose(seq[0, :6], 0.0)
    r = compare(built["out"], ["pick", "place", "open"])
    assert r["segments"] == 21 and r["per_family"]["open"] == ["pull"]
    for view in ("descriptor-52", "sequence-224"):
        assert r["views"][view]["fine"]["classes"] == 6 and r["views"][view]["coarse"]["classes"] == 3
    assert "Calinski-Harabasz" in render(r)
    with pytest.raises(LexibenchError):
        compare(built["out"], ["spin"])


# -- bad input ------------------------------------------------------------------------------
def test_bad_dataset_dirs(tmp_path, built):
    from lexibench_plugins.lexicon.dataset.loader import AtomActionDataset

    with pytest.raises(LexibenchError, match="does not exist"):
        AtomActionDataset(tmp_path / "nope")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(LexibenchError, match="not a built AtomAction dataset"):
        AtomActionDataset(empty)
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(built["out"], bad)
    (bad / "index.parquet").write_bytes(b"garbage")
    with pytest.raises(LexibenchError, match="corrupt dataset index"):
        AtomActionDataset(bad)
    bad2 = tmp_path / "bad2"
    shutil.copytree(built["out"], bad2)
    (bad2 / "manifest.json").write_text("{")
    with pytest.raises(LexibenchError, match="corrupt dataset manifest"):
        AtomActionDataset(bad2)
    bad3 = tmp_path / "bad3"
    shutil.copytree(built["out"], bad3)
    (bad3 / "shards" / "pull.h5").write_bytes(b"not hdf5")
    ds = AtomActionDataset(bad3, split="all", actions=["pull"])
    with pytest.raises(LexibenchError, match="cannot open dataset shard"):
        ds[0]


def test_override_past_the_end_names_the_demo(demo_env, tmp_path):
    from lexibench_plugins.lexicon.dataset.build import build_dataset

    d = demo_env["dr"][1]
    ov = tmp_path / "ov.yaml"
    ov.write_text(yaml.safe_dump([{"task": "open_thing", "env_seed": int(d.env_seed), "boundaries": [20, 5000]}]))
    with pytest.raises(LexibenchError, match=f"open_thing env_seed {d.env_seed}"):
        build_dataset(tmp_path / "ds", suite=str(demo_env["suite"]), demos_dir=demo_env["demos"],
                      describer="templates", tasks=["open_thing"], overrides_path=ov, log=lambda s: None)


def test_cli_bad_input_is_one_line(built, tmp_path, capsys, demo_env):
    from lexibench.cli import main

    cases = [["dataset", "stats", str(tmp_path / "missing")],
             ["dataset", "show", "nope/v0/e0/p0", "--dir", str(built["out"])],
             ["dataset", "granularity", str(tmp_path / "missing")],
             ["dataset", "build", "--suite", str(demo_env["suite"]), "--demos", str(tmp_path / "nodemos"),
              "--out", str(tmp_path / "o")],
             ["dataset", "build", "--suite", str(demo_env["suite"]), "--demos", str(demo_env["demos"]),
              "--out", str(tmp_path / "o"), "--task", "no_such_task"],
             ["dataset", "build", "--suite", str(demo_env["suite"]), "--demos", str(demo_env["demos"]),
              "--out", str(tmp_path / "o"), "--overrides", str(tmp_path / "none.yaml")]]
    for args in cases:
        with pytest.raises(SystemExit) as exc:
            main(args)
        assert exc.value.code == 2, args
        err = capsys.readouterr().err.strip()
        assert err.startswith("Error: ") and "\n" not in err and "Traceback" not in err, (args, err)


def _exit_code(args) -> int:
    from lexibench.cli import main

    try:
        main(args)
    except SystemExit as exc:
        return int(exc.code or 0)
    return 0


def test_cli_stats_show(built, tmp_path, capsys):
    assert _exit_code(["dataset", "stats", str(built["out"])]) == 0
    assert "open_thing" in capsys.readouterr().out and (built["out"] / "stats.png").is_file()
    assert _exit_code(["dataset", "show", "open_thing/v0/e0/p2", "--dir", str(built["out"]),
                       "--out", str(tmp_path / "im")]) == 0
    assert (tmp_path / "im" / "front_end_rgb.png").is_file()


@pytest.mark.slow
def test_train_codebook_on_the_dataset(built, tmp_path):
    """VQAA's `train codebook --dataset DIR` runs on a built dataset (2 steps)."""
    assert _exit_code(["train", "codebook", "--dataset", str(built["out"]), "--steps", "2", "--quiet",
                       "--threads", "1", "--out", str(tmp_path / "ckpt")]) == 0
    assert (tmp_path / "ckpt" / "checkpoint.json").is_file()


@pytest.fixture(scope="module")
def real_demos_dir(tmp_path_factory):
    from ..helpers import real_demos

    return real_demos(tmp_path_factory)


@pytest.mark.slow
def test_build_from_real_demos(tmp_path, real_demos_dir):
    """Two real demos of one task go through the whole build (real segmenter, images, stats)."""
    import shutil

    from lexibench_plugins.lexicon.dataset.build import build_dataset
    from lexibench_plugins.lexicon.dataset.loader import AtomActionDataset

    demos = tmp_path / "demos"
    demos.mkdir()
    shutil.copy(real_demos_dir / "close_drawer.h5", demos)
    shutil.copy(real_demos_dir / "close_drawer.json", demos)
    m = build_dataset(tmp_path / "ds", suite="atomaction", demos_dir=demos, per_task=2, describer="templates",
                      log=lambda s: None)
    assert m["counts"]["demos"] == 2 and m["counts"]["samples"] > 0
    ds = AtomActionDataset(tmp_path / "ds", split="all", image_size=64)
    assert ds[0]["start_image"].shape == (3, 64, 64) and len(m["cameras"]) == 5


@pytest.mark.slow
def test_train_codebook_without_v3a_reads_no_images(built, tmp_path, monkeypatch):
    """The no-v3a variant trains on trajectories alone: the loader never opens an image."""
    from lexibench_plugins.lexicon.dataset.loader import AtomActionDataset

    def no_images(self, *a, **k):
        raise AssertionError("an image was read for a model without V3A")

    monkeypatch.setattr(AtomActionDataset, "_image", no_images)
    assert _exit_code(["train", "codebook", "--dataset", str(built["out"]), "--variant", "no-v3a", "--steps", "2",
                       "--quiet", "--threads", "1", "--out", str(tmp_path / "ckpt")]) == 0
    assert (tmp_path / "ckpt" / "checkpoint.json").is_file()

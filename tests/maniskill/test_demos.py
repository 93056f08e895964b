"""Demonstration files: they round-trip, and ``lexibench demos collect`` writes them from
real expert runs (dense state, keyframe ends, phases, observations, JSON sidecar)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from lexibench_plugins.maniskill.demos import Demo, demo_env_seed, demo_set_digest, load_demos, write_demos


def _demo(seed: int, k: int = 3, t: int = 30) -> Demo:
    rng = np.random.default_rng(seed)
    ends = np.sort(rng.choice(np.arange(1, t - 1), size=k - 1, replace=False)).tolist() + [t - 1]
    return Demo(
        task="pick_cube", sim_task="PickCube-v1", env_seed=seed, instruction="pick up the cube", variation=1,
        success=True,
        state={"joint_positions": rng.normal(size=(t, 7)).astype(np.float32),
               "gripper_closed": (rng.random((t, 1)) > 0.5).astype(np.float32)},
        keyframe_ends=np.array(ends), phases=["approach", "grasp", "lift"][:k], objects=["cube"] * k,
        statuses=["reached"] * k,
        actions={"position": rng.normal(size=(k, 3)), "quaternion": rng.normal(size=(k, 4)),
                 "gripper_open": np.array([True, False, False][:k]), "ignore_collisions": np.zeros(k, bool)},
        observations={"front": {"rgb": rng.integers(0, 255, (k + 1, 8, 8, 3), dtype=np.uint8),
                                "depth": rng.random((k + 1, 8, 8)).astype(np.float32)}},
    )


def _env_trajectory(t: int, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    return {"actions": rng.normal(size=(t, 8)).astype(np.float32), "terminated": np.arange(t) == t - 1,
            "truncated": np.zeros(t, bool), "success": np.arange(t) == t - 1,
            "env_states": {"actors": {"cube": rng.normal(size=(t + 1, 13)).astype(np.float32)},
                           "articulations": {"panda": rng.normal(size=(t + 1, 31)).astype(np.float32)}}}


def test_demo_files_round_trip(tmp_path):
    demos = [_demo(1), _demo(2)]
    demos[1].env_trajectory = _env_trajectory(30)
    path = write_demos(tmp_path / "pick_cube.h5", demos, env_info={"env_id": "LexiPickCube-v1"})
    for source in (path, path.with_suffix(".json"), tmp_path):
        back = load_demos(source, env_trajectory=True)
        assert len(back) == 2
        for a, b in zip(demos, back):
            assert (a.task, a.sim_task, a.env_seed, a.instruction, a.variation, a.success) == \
                   (b.task, b.sim_task, b.env_seed, b.instruction, b.variation, b.success)
            assert a.phases == b.phases and a.objects == b.objects and a.statuses == b.statuses
            np.testing.assert_array_equal(a.keyframe_ends, b.keyframe_ends)
            np.testing.assert_array_equal(a.phase_starts, b.phase_starts)
            for k in a.state:
                np.testing.assert_array_equal(a.state[k], b.state[k])
            for k in a.actions:
                np.testing.assert_array_equal(a.actions[k], b.actions[k])
            np.testing.assert_array_equal(a.observations["front"]["rgb"], b.observations["front"]["rgb"])
        assert back[0].env_trajectory is None
        t, u = demos[1].env_trajectory, back[1].env_trajectory
        for k in ("actions", "terminated", "truncated", "success"):
            np.testing.assert_array_equal(t[k], u[k])
        np.testing.assert_array_equal(t["env_states"]["actors"]["cube"], u["env_states"]["actors"]["cube"])
        np.testing.assert_array_equal(t["env_states"]["articulations"]["panda"],
                                      u["env_states"]["articulations"]["panda"])
    side = json.loads(path.with_suffix(".json").read_text())
    assert side["env_info"]["env_id"] == "LexiPickCube-v1"
    assert [e["traj"] for e in side["episodes"]] == ["traj_0", "traj_1"]
    assert side["episodes"][0]["env_seed"] == 1 and side["episodes"][0]["elapsed_steps"] == 30


def test_the_digest_follows_content_not_files(tmp_path):
    import os

    first = write_demos(tmp_path / "a" / "pick_cube.h5", [_demo(1), _demo(2)])
    again = write_demos(tmp_path / "b" / "pick_cube.h5", [_demo(1), _demo(2)], env_info={"note": "sidecar only"})
    os.utime(again, (0, 0))
    assert demo_set_digest(tmp_path / "a") == demo_set_digest(tmp_path / "b") == demo_set_digest([first])
    changed = _demo(2)
    changed.state["joint_positions"][5, 3] += 1e-3
    other = write_demos(tmp_path / "c" / "pick_cube.h5", [_demo(1), changed])
    assert demo_set_digest(other) != demo_set_digest(first)
    renamed = _demo(2)
    renamed.instruction = "lift the cube"
    assert demo_set_digest(write_demos(tmp_path / "d" / "pick_cube.h5", [_demo(1), renamed])) != demo_set_digest(first)


def test_phase_boundaries_tile_the_demo():
    d = _demo(3)
    assert d.phase_starts[0] == 0
    np.testing.assert_array_equal(d.phase_starts[1:], d.phase_ends[:-1] + 1)
    assert d.phase_ends[-1] == d.num_steps - 1


def test_demo_seeds_are_stable_and_differ_from_evaluation_seeds():
    from lexibench.protocol import derive_env_seed

    assert demo_env_seed("smoke", "pick_cube", 0) == demo_env_seed("smoke", "pick_cube", 0)
    assert demo_env_seed("smoke", "pick_cube", 0) != demo_env_seed("smoke", "pick_cube", 1)
    assert demo_env_seed("smoke", "pick_cube", 0) != derive_env_seed("smoke", "pick_cube", 0, 0)


def test_collect_writes_real_demos(tmp_path):
    """``lexibench demos collect`` end to end on PickCube (two demos)."""
    from click.testing import CliRunner

    from lexibench.cli import cli

    suite = tmp_path / "mini.yaml"
    suite.write_text(yaml.safe_dump({
        "name": "mini", "simulator": "maniskill",
        "simulator_options": {"cameras": ["front", "wrist"], "image_size": 64, "point_cloud": False},
        "tasks": [{"name": "pick_cube", "sim_task": "PickCube-v1", "split": "seen",
                   "instruction": "pick up the red cube", "variations": ["lift the red cube"]}],
    }))
    out = tmp_path / "demos"
    result = CliRunner().invoke(cli, ["demos", "collect", "--suite", str(suite), "--per-task", "2",
                                      "--out", str(out)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert "pick_cube" in result.output
    demos = load_demos(out / "pick_cube.h5", env_trajectory=True)
    assert len(demos) == 2
    side = json.loads((out / "pick_cube.json").read_text())
    # failed attempts (if any) are retried on further seeds; only successes are kept
    assert side["successes"] == 2 and side["attempts"] >= 2
    for d, e in zip(demos, side["episodes"]):
        k = len(d.keyframe_ends)
        assert d.success and d.phases == ["approach", "grasp", "lift", "transfer"][:k]
        assert d.keyframe_ends[-1] == d.num_steps - 1 and np.all(np.diff(d.keyframe_ends) > 0)
        assert d.state["joint_velocities"].shape == (d.num_steps, 7)
        assert d.observations["front"]["rgb"].shape == (k + 1, 64, 64, 3)
        assert d.observations["wrist"]["depth"].shape == (k + 1, 64, 64)
        assert d.instruction in ("pick up the red cube", "lift the red cube")
        assert e["env_seed"] == d.env_seed
        assert e["elapsed_steps"] == d.num_steps
        # ManiSkill's trajectory fields: one pd_joint_pos action per control step, states around them
        t = d.env_trajectory
        assert t["actions"].shape == (d.num_steps, 8) and t["success"].shape == (d.num_steps,)
        assert t["success"][-1] and not t["truncated"].any()
        states = t["env_states"]["articulations"]
        assert all(len(v) == d.num_steps + 1 for v in states.values())
        assert e["reset_kwargs"] == {"seed": d.env_seed, "options": {"reconfigure": True}}
        assert e["control_mode"] == "pd_joint_pos"
    _maniskill_tools_read(out / "pick_cube.h5", demos)


def _maniskill_tools_read(path, demos):
    """ManiSkill's own replay reproduces every demo's success from its actions alone, and its
    trajectory dataset loads the file."""
    import subprocess
    import sys

    for extra in ([], ["--use-env-states"]):
        r = subprocess.run([sys.executable, "-m", "lexibench_plugins.maniskill.replay", "--traj-path", str(path),
                            *extra], capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr[-3000:]
        n = len(demos)
        assert f"Replayed {n} episodes, {n}/{n}=100.00% demos saved" in r.stdout, (r.stdout, r.stderr[-3000:])
    import lexibench_plugins.maniskill.replay  # noqa: F401  (registers the tasks for gym.make)
    from mani_skill.trajectory.dataset import ManiSkillTrajectoryDataset

    data = ManiSkillTrajectoryDataset(str(path))
    assert len(data) == sum(d.num_steps for d in demos)
    np.testing.assert_array_equal(data[0]["action"], demos[0].env_trajectory["actions"][0])


def test_demo_files_written_before_the_maniskill_fields_still_load(tmp_path):
    """Older files kept the keyframe data in actions/ and obs/ (names ManiSkill now has)."""
    import h5py

    path = write_demos(tmp_path / "pick_cube.h5", [_demo(1)])
    with h5py.File(path, "a") as f:
        f.move("traj_0/keyframe_actions", "traj_0/actions")
        f.move("traj_0/keyframe_obs", "traj_0/obs")
    (back,) = load_demos(path, env_trajectory=True)
    np.testing.assert_array_equal(back.actions["position"], _demo(1).actions["position"])
    np.testing.assert_array_equal(back.observations["front"]["rgb"], _demo(1).observations["front"]["rgb"])
    assert back.env_trajectory is None


def _mini_suite(tmp_path):
    suite = tmp_path / "mini.yaml"
    suite.write_text(yaml.safe_dump({
        "name": "mini", "simulator": "maniskill",
        "simulator_options": {"cameras": ["front"], "image_size": 32, "point_cloud": False},
        "tasks": [{"name": "pick_cube", "sim_task": "PickCube-v1", "split": "seen",
                   "instruction": "pick up the red cube"}],
    }))
    return str(suite)


def test_collection_resumes_extends_and_truncates_to_what_one_run_writes(tmp_path, monkeypatch):
    """Jobs of CHUNK attempts, an interruption, a larger and a smaller --per-task: the files
    always hold what one uninterrupted run with that --per-task writes."""
    from lexibench_plugins.maniskill import demos as mod

    suite = _mini_suite(tmp_path)
    monkeypatch.setattr(mod, "CHUNK", 1)
    (three,) = mod.collect(suite, 3, tmp_path / "three")
    assert (three.kept, three.reused) == (3, 0) and not (tmp_path / "three" / mod.PARTS_DIR).exists()
    one_shot_3 = demo_set_digest(tmp_path / "three")
    mod.collect(suite, 2, tmp_path / "two")
    one_shot_2 = demo_set_digest(tmp_path / "two")

    # an interruption after two finished jobs leaves their parts; the rerun takes them over
    real, calls = mod._attempt, []

    def dies_on_the_third(sim, suite_name, task, index, observations):
        calls.append(index)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(sim, suite_name, task, index, observations)

    monkeypatch.setattr(mod, "_attempt", dies_on_the_third)
    out = tmp_path / "resumed"
    with pytest.raises(KeyboardInterrupt):
        mod.collect(suite, 3, out)
    assert not (out / "pick_cube.h5").exists() and len(list((out / mod.PARTS_DIR / "pick_cube").glob("*.h5"))) == 2
    monkeypatch.setattr(mod, "_attempt", real)
    (resumed,) = mod.collect(suite, 3, out)
    assert resumed.reused == 2 and resumed.kept == 3
    assert demo_set_digest(out) == one_shot_3

    # a smaller --per-task keeps the first demos; a larger one extends the file again
    (two,) = mod.collect(suite, 2, out)
    assert (two.kept, two.reused) == (2, 2) and demo_set_digest(out) == one_shot_2
    assert json.loads((out / "pick_cube.json").read_text())["attempts"] == json.loads(
        (tmp_path / "two" / "pick_cube.json").read_text())["attempts"]
    (back,) = mod.collect(suite, 3, out)
    assert back.reused == 2 and demo_set_digest(out) == one_shot_3

    # other settings (here: no observations) never reuse these files
    (bare,) = mod.collect(suite, 3, out, observations=False)
    assert bare.reused == 0 and not load_demos(out / "pick_cube.h5")[0].observations


def test_an_attempt_that_raises_is_a_failed_attempt_and_a_task_that_always_raises_is_an_error(tmp_path,
                                                                                             monkeypatch):
    from lexibench_plugins.maniskill import demos as mod

    suite = _mini_suite(tmp_path)
    real = mod._attempt

    def second_scene_cannot_be_built(sim, suite_name, task, index, observations):
        if index == 1:
            raise RuntimeError("could not place 3 objects 0.13 m apart")
        return real(sim, suite_name, task, index, observations)

    monkeypatch.setattr(mod, "_attempt", second_scene_cannot_be_built)
    (res,) = mod.collect(suite, 2, tmp_path / "a")
    assert (res.kept, res.attempts, res.error) == (2, 3, None)
    assert res.failures[0]["index"] == 1 and res.failures[0]["error"].startswith("RuntimeError: could not place")

    def never(sim, suite_name, task, index, observations):
        raise RuntimeError("task unavailable")

    monkeypatch.setattr(mod, "_attempt", never)
    (broken,) = mod.collect(suite, 2, tmp_path / "b")
    assert broken.kept == 0 and broken.error == "RuntimeError: task unavailable"


@pytest.mark.slow
def test_parallel_collection_matches_one_process(tmp_path, monkeypatch):
    from lexibench_plugins.maniskill import demos as mod

    suite = _mini_suite(tmp_path)
    monkeypatch.setattr(mod, "CHUNK", 1)
    seen = []
    mod.collect(suite, 3, tmp_path / "one")
    (par,) = mod.collect(suite, 3, tmp_path / "two", workers=2, progress=seen.append)
    assert par.kept == 3 and len(seen) == par.attempts
    assert demo_set_digest(tmp_path / "one") == demo_set_digest(tmp_path / "two")

"""The diagnostic probe: handoff verification, strict scoring, prefix replay determinism, end to end."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from lexibench_plugins.lexicon.probe import (check_handoff, demo_is_complete, quaternion_angle_deg,
                                               reference_state, strict_success)

DOWN = (0.0, 1.0, 0.0, 0.0)  # wxyz: gripper pointing down


def _rot_about_z(q, deg):
    """q (wxyz) rotated further about the world z axis by ``deg``."""
    h = math.radians(deg) / 2
    w1, z1 = math.cos(h), math.sin(h)
    w2, x2, y2, z2 = q
    return (w1 * w2 - z1 * z2, w1 * x2 - z1 * y2, w1 * y2 + z1 * x2, w1 * z2 + z1 * w2)


def test_quaternion_angle():
    assert quaternion_angle_deg(DOWN, DOWN) == pytest.approx(0.0, abs=1e-6)
    assert quaternion_angle_deg(DOWN, tuple(-v for v in DOWN)) == pytest.approx(0.0, abs=1e-6)  # same rotation
    assert quaternion_angle_deg(DOWN, _rot_about_z(DOWN, 30)) == pytest.approx(30.0, abs=1e-4)


def test_handoff_accepts_within_tolerance():
    h = check_handoff([0.1, 0.0, 0.2], _rot_about_z(DOWN, 4.0), True, [0.1, 0.015, 0.2], DOWN, True)
    assert h.valid and h.position_error_m == pytest.approx(0.015) and h.orientation_error_deg == pytest.approx(4, abs=1e-3)


@pytest.mark.parametrize("pos, rot, grip, why", [
    ([0.1, 0.021, 0.2], 0.0, True, "position"),
    ([0.1, 0.0, 0.2], 5.5, True, "orientation"),
    ([0.1, 0.0, 0.2], 0.0, False, "gripper"),
])
def test_handoff_rejects(pos, rot, grip, why):
    h = check_handoff(pos, _rot_about_z(DOWN, rot), grip, [0.1, 0.0, 0.2], DOWN, True)
    assert not h.valid, why


def test_strict_scoring_needs_the_phase_and_the_gripper_endpoint():
    assert strict_success(True, False, False)
    assert not strict_success(True, True, False)  # e.g. a grasp predicate without the closed gripper
    assert not strict_success(False, False, False)


def _demo(**kw):
    base = dict(success=True, keyframe_ends=np.array([9, 19, 29]), phases=["approach", "grasp", "lift"],
                objects=["cube"] * 3, statuses=["reached"] * 3,
                actions={"position": np.zeros((3, 3)), "quaternion": np.tile(DOWN, (3, 1)),
                         "gripper_open": np.array([True, False, False]), "ignore_collisions": np.zeros(3, bool)},
                state={"tcp_position": np.arange(90, dtype=float).reshape(30, 3),
                       "tcp_quaternion": np.tile(DOWN, (30, 1))})
    base.update(kw)
    return SimpleNamespace(**base)


def test_complete_keyframe_coverage():
    assert demo_is_complete(_demo())
    assert not demo_is_complete(_demo(success=False))
    assert not demo_is_complete(_demo(statuses=["reached", "unreachable", "reached"]))
    assert not demo_is_complete(_demo(phases=["approach", "grasp"]))


def test_reference_state_is_the_previous_keyframe_end():
    d = _demo()
    pos, _, open_ = reference_state(d, 0)
    assert list(pos) == [0, 1, 2] and open_
    pos, _, open_ = reference_state(d, 2)
    assert list(pos) == list(d.state["tcp_position"][19]) and not open_


@pytest.fixture(scope="module")
def stack_demo(tmp_path_factory):
    """One PickUpCup demo (cheap sim settings) and the simulator that made it."""
    from lexibench.plugins import get_registry
    from lexibench_plugins.maniskill.demos import collect_task, load_demos
    from lexibench_plugins.maniskill.experts.runner import task_spec_for

    sim = get_registry().build("simulator", "maniskill", cameras=["front", "wrist"], image_size=32, point_cloud=False)
    task = task_spec_for("PickUpCup-v1")
    out = tmp_path_factory.mktemp("probe-demos")
    collect_task(sim, "test/probe", task, 1, out, observations=False)
    demo = load_demos(out / f"{task.name}.h5")[0]
    yield sim, task, demo
    sim.close()


@pytest.mark.slow
def test_prefix_replay_is_deterministic_and_valid(stack_demo):
    from lexibench_plugins.lexicon.probe import _tcp, demo_action

    sim, task, demo = stack_demo
    seg = len(demo.phases) - 1
    poses = []
    for _ in range(2):
        sim.reset(task, int(demo.env_seed), demo.instruction)
        for i in range(seg):
            sim.executor.execute(demo_action(demo, i))
        poses.append(np.concatenate(_tcp(sim)))
    # Not bit-exact (PhysX keeps solver state across resets; RRTConnect, used where the screw
    # planner fails, is random), but far inside the handoff tolerance: 1 mm and 0.5 degrees.
    assert np.linalg.norm(poses[0][:3] - poses[1][:3]) < 1e-3
    assert quaternion_angle_deg(poses[0][3:], poses[1][3:]) < 0.5
    ref_pos, ref_quat, ref_open = reference_state(demo, seg)
    h = check_handoff(poses[0][:3], poses[0][3:], sim.executor.gripper_open, ref_pos, ref_quat, ref_open)
    assert h.valid, h


@pytest.mark.slow
def test_oracle_solves_every_atom_and_holding_still_fails(stack_demo):
    """The probe's own check: replaying the demo's keyframe passes each atom; the floor does not."""
    from lexibench_plugins.lexicon.probe import DemoReplayOracle, run_atomic

    sim, task, demo = stack_demo
    oracle = DemoReplayOracle()
    results = [run_atomic(sim, oracle, task, demo, s, f"do {p}", 2, oracle=True) for s, p in enumerate(demo.phases)]
    assert all(r["handoff"]["valid"] for r in results)
    assert all(r["success"] for r in results), [(r["label"], r["reason"]) for r in results]
    still = DemoReplayOracle()  # with nothing loaded it holds the current pose
    idle = [run_atomic(sim, still, task, demo, s, "hold", 1, oracle=False) for s, p in enumerate(demo.phases)
            if p in ("grasp", "lift", "place")]
    assert idle and not any(r["success"] for r in idle)


@pytest.mark.slow
def test_probe_command_end_to_end_and_resume(tmp_path):
    """`lexibench probe` with the oracle on one task: every valid atom passes, records resume, the
    table and picture are written; `random` on the same demos solves (almost) nothing."""
    import json

    from ..helpers import lexibench

    def probe_args(backbone, out):
        return ["probe", "--backbone", backbone, "--tasks", "close_drawer", "--demos", "1", "--out", str(out),
                "--sim-option", "cameras=[front,wrist]", "--sim-option", "image_size=32"]

    out = tmp_path / "probe-expert"
    args = probe_args("expert", out)
    r = lexibench(*args)
    assert r.returncode == 0, r.stderr
    records = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    atoms = [x for x in records if x["kind"] == "atomic"]
    assert [x["label"] for x in atoms] == ["approach", "approach", "push"]
    assert all(x["handoff"]["valid"] and x["success"] for x in atoms)
    assert [x["kind"] for x in records].count("full") == 1
    assert "close_drawer" in r.stdout and "100.0 / 100.0" in r.stdout
    assert (out / "probe.png").stat().st_size > 0
    r2 = lexibench(*args)  # resume: nothing left to run, the same records
    assert r2.returncode == 0 and len((out / "episodes.jsonl").read_text().splitlines()) == len(records)
    rnd = tmp_path / "probe-random"
    r3 = lexibench(*probe_args("random", rnd))
    assert r3.returncode == 0, r3.stderr
    # the validation demos are the same (same derived seeds); random solves no push
    rnd_atoms = [json.loads(x) for x in (rnd / "episodes.jsonl").read_text().splitlines()]
    assert [x["env_seed"] for x in rnd_atoms] == [x["env_seed"] for x in records]
    assert not any(x["success"] for x in rnd_atoms if x.get("label") == "push")
    table = lexibench("probe-table", str(out), str(rnd))
    assert table.returncode == 0 and "expert" in table.stdout and "random" in table.stdout

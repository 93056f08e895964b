"""The AtomAction segmenter (plugins/lexicon/dataset/segment.py, overrides.py, commands_segment.py).

Stages are tested on hand-built dense-state trajectories (no simulator): joint positions
integrate a per-frame speed profile, the tool-centre point follows the first three joints
and rotates with the seventh, gripper and contact signals are set per frame.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lexibench.errors import LexibenchError
from lexibench_plugins.lexicon.dataset.overrides import load_overrides, write_mismatch_list
from lexibench_plugins.lexicon.dataset.segment import (
    SegmenterConfig,
    boundary_scores,
    candidate_boundaries,
    interaction_merge,
    intervals_from_boundaries,
    merge_close,
    prune_static,
    segment,
    segment_with_prior,
)

from ..helpers import lexibench

CFG = SegmenterConfig()


class Traj:
    """Build a trajectory motion by motion; ``build()`` returns the state dict."""

    def __init__(self) -> None:
        self.speed: list[float] = []
        self.axis: list[int] = []
        self.sign: list[float] = []

    def move(self, n: int, peak: float = 0.02, axis: int = 0, sign: float = 1.0) -> "Traj":
        """A bell-shaped motion of ``n`` frames (speed ~0 at both ends, ``peak`` rad/frame)."""
        k = np.arange(n)
        self.speed += list(peak * np.sin(np.pi * (k + 0.5) / n) ** 2)
        self.axis += [axis] * n
        self.sign += [sign] * n
        return self

    def dwell(self, n: int) -> "Traj":
        """The arm at rest for ``n`` frames."""
        self.speed += [0.0] * n
        self.axis += [0] * n
        self.sign += [1.0] * n
        return self

    @property
    def n(self) -> int:
        return len(self.speed)

    def build(self, gripper=None, contact=None, speed_floor=None) -> dict[str, np.ndarray]:
        n = self.n
        s = np.array(self.speed)
        if speed_floor is not None:  # (start, end, value): the arm never slows below value there
            a, b, v = speed_floor
            s[a:b] = np.maximum(s[a:b], v)
        dq = np.zeros((n, 7))
        dq[np.arange(n), self.axis] = s * np.array(self.sign)
        dq[0] = 0.0
        q = np.cumsum(dq, axis=0)
        ang = q[:, 6]
        quat = np.stack([np.cos(ang / 2), np.zeros(n), np.zeros(n), np.sin(ang / 2)], axis=1)
        g = np.zeros(n) if gripper is None else np.asarray(gripper, dtype=float)
        fingers = np.full((n, 2), 0.04)
        for t in range(1, n):  # fingers close / open over ~3 frames after the command
            target = 0.0 if g[t] > 0.5 else 0.04
            fingers[t] = fingers[t - 1] + np.clip(target - fingers[t - 1], -0.015, 0.015)
        forces = np.zeros((n, 6))
        if contact is not None:
            forces[:, 1] = np.asarray(contact, dtype=float)
            forces[:, 4] = -np.asarray(contact, dtype=float)
        return {
            "tcp_position": (0.3 * q[:, :3]).astype(np.float32),
            "tcp_quaternion": quat.astype(np.float32),
            "joint_positions": q.astype(np.float32),
            "joint_velocities": (20 * dq).astype(np.float32),
            "joint_torques": np.zeros((n, 7), np.float32),
            "finger_positions": fingers.astype(np.float32),
            "gripper_contact_forces": forces.astype(np.float32),
            "gripper_closed": g.reshape(n, 1).astype(np.float32),
        }


def starts(intervals):
    return [a for a, _ in intervals[1:]]


def assert_cover(intervals, n):
    assert intervals[0][0] == 0 and intervals[-1][1] == n - 1
    for (a, b), (c, _) in zip(intervals, intervals[1:]):
        assert a <= b and c == b + 1


# -- stage 1 --------------------------------------------------------------------------
def test_stop_start_event_creates_a_boundary():
    t = Traj().move(30).move(25, axis=1)
    st = t.build()
    cands = candidate_boundaries(st, CFG)
    assert any(abs(c - 30) <= 1 for c in cands), cands
    ivs = segment(st)
    assert len(ivs) == 2 and abs(starts(ivs)[0] - 30) <= 1
    assert_cover(ivs, t.n)


def test_continuous_motion_has_no_velocity_candidate():
    st = Traj().move(60).build()
    # only the stop at the very end of the motion is a candidate; its tail holds no motion
    assert all(c >= 50 for c in candidate_boundaries(st, CFG))
    assert segment(st) == [(0, 59)]


def test_gripper_change_creates_a_candidate():
    t = Traj().move(60)
    g = np.zeros(t.n)
    g[33:] = 1  # closing while the arm moves
    cands = candidate_boundaries(t.build(gripper=g), CFG)
    assert 33 in cands


def test_contact_change_creates_a_candidate_and_chatter_does_not():
    t = Traj().move(60)
    c = np.zeros(t.n)
    c[20:45] = 5.0
    c[50] = 5.0  # one-frame chatter: below contact_hold
    cands = list(candidate_boundaries(t.build(contact=c), CFG))
    assert 20 in cands and 45 in cands and 50 not in cands and 51 not in cands


# -- stage 2 --------------------------------------------------------------------------
def test_merge_close_keeps_the_later_candidate():
    assert list(merge_close([10, 13, 40], CFG)) == [13, 40]
    assert list(merge_close([10, 15, 40], CFG)) == [10, 15, 40]  # 5 apart is not "fewer than 5"
    assert list(merge_close([10, 13, 16, 19], CFG)) == [19]  # chains merge transitively
    assert list(merge_close([40, 10, 13, 13], CFG)) == [13, 40]  # unsorted and duplicates


# -- stage 3 --------------------------------------------------------------------------
def test_contact_change_within_one_motion_is_merged():
    t = Traj().move(30).move(40, axis=1)  # the second motion makes contact half-way (a push)
    c = np.zeros(t.n)
    c[50:] = 8.0
    st = t.build(contact=c)
    ivs = intervals_from_boundaries([30, 50], t.n)
    merged = interaction_merge(ivs, st, CFG)
    assert merged == [(0, 29), (30, t.n - 1)]


def test_stop_boundaries_are_kept_by_interaction_merge():
    t = Traj().move(30).move(30, axis=1).move(30, axis=2)
    ivs = intervals_from_boundaries([30, 60], t.n)
    assert interaction_merge(ivs, t.build(), CFG) == ivs


def test_gripper_actuation_interval_joins_the_interaction_it_completes():
    # descend, close the gripper at rest (8 frames, contact), lift: grasp = descend + closing
    t = Traj().move(30, axis=2, sign=-1).dwell(8).move(30, axis=2)
    g = np.zeros(t.n)
    g[30:] = 1
    c = np.zeros(t.n)
    c[31:] = 20.0
    st = t.build(gripper=g, contact=c)
    cands = merge_close(candidate_boundaries(st, CFG), CFG)
    assert any(abs(b - 31) <= 1 for b in cands) and any(abs(b - 38) <= 1 for b in cands), cands
    ivs = segment(st)
    assert len(ivs) == 2 and abs(starts(ivs)[0] - 38) <= 1, ivs


def test_final_reset_motion_is_dropped():
    # descend, grasp, lift, release (open, contact ends), then retreat away: the reset
    t = Traj().move(30, axis=2, sign=-1).dwell(6).move(30, axis=2).dwell(6).move(30, axis=0)
    g = np.zeros(t.n)
    g[30:66] = 1
    c = np.zeros(t.n)
    c[31:67] = 20.0
    st = t.build(gripper=g, contact=c)
    with_reset = segment(st, SegmenterConfig(drop_reset=False))
    assert len(with_reset) == 3 and abs(starts(with_reset)[1] - 72) <= 1, with_reset
    dropped = segment(st)
    assert len(dropped) == 2 and dropped[-1][1] == t.n - 1
    # a free-space motion before any interaction is an approach, never a reset
    approach = Traj().move(30).move(30, axis=1)
    assert len(segment(approach.build())) == 2


# -- stage 4 --------------------------------------------------------------------------
def test_static_interval_is_pruned_and_motion_is_kept():
    t = Traj().move(30).dwell(12).move(30, axis=1)
    st = t.build()
    ivs = [(0, 29), (30, 41), (42, t.n - 1)]
    assert prune_static(ivs, st, CFG) == [(0, 41), (42, t.n - 1)]
    # the same stationary run inside an interval that also moves ~3 cm is kept
    ivs2 = [(0, 19), (20, 41), (42, t.n - 1)]
    assert prune_static(ivs2, st, CFG) == ivs2
    # 7 stationary frames are not a run of 8
    t7 = Traj().move(30).dwell(7).move(30, axis=1)
    ivs7 = [(0, 29), (30, 36), (37, t7.n - 1)]
    assert prune_static(ivs7, t7.build(), CFG) == ivs7


def test_slow_rotation_counts_as_meaningful_motion():
    t = Traj().move(30).dwell(10).move(60, peak=0.003, axis=6).move(30, axis=1)  # ~5 deg wrist turn
    st = t.build()
    ivs = [(0, 29), (30, 99), (100, t.n - 1)]
    assert prune_static(ivs, st, CFG) == ivs


def test_last_interval_extends_to_the_end():
    t = Traj().move(30).move(30, axis=1).dwell(20)
    st = t.build()
    out = prune_static([(0, 29), (30, 59), (60, 79)], st, CFG)
    assert out == [(0, 29), (30, 79)]
    out = prune_static([(0, 29), (30, 59)], st, CFG)  # intervals that stop short of the end
    assert out[-1] == (30, 79)
    ivs = segment(st)
    assert_cover(ivs, t.n)
    assert len(ivs) == 2


def test_segment_covers_every_frame():
    rng = np.random.default_rng(0)
    for _ in range(5):
        t = Traj()
        for _ in range(rng.integers(2, 6)):
            t.move(int(rng.integers(12, 40)), peak=float(rng.uniform(0.006, 0.04)), axis=int(rng.integers(0, 3)))
            if rng.random() < 0.5:
                t.dwell(int(rng.integers(1, 12)))
        ivs = segment(t.build())
        assert_cover(ivs, t.n)


# -- phase-count prior ----------------------------------------------------------------
def test_retry_adds_the_missing_boundary():
    t = Traj().move(30).move(30, axis=1).move(30, axis=2)
    # the arm slows to 0.003 rad/frame between the last two motions but never stops
    st = t.build(speed_floor=(55, 65, 0.003))
    assert len(segment(st)) == 2
    res = segment_with_prior(st, 3)
    assert res.matched and res.attempts > 1 and res.source == "rules"
    assert res.config.scale > 1
    assert boundary_scores(res.intervals, [(0, 29), (30, 59), (60, t.n - 1)])["f1"] == 1.0


def test_retry_removes_a_spurious_boundary():
    # a pause in the middle of one motion: the rules see two phases, the prior says one
    t = Traj().move(20, peak=0.006).move(20, peak=0.006)
    st = t.build()
    assert len(segment(st)) == 2
    res = segment_with_prior(st, 1)
    assert res.matched and res.intervals == [(0, t.n - 1)] and res.config.scale < 1


def test_unmatched_prior_returns_the_closest_attempt():
    st = Traj().move(30).move(30, axis=1).build()
    res = segment_with_prior(st, 9, max_retries=3)
    assert not res.matched and res.attempts == 4 and res.expected == 9
    assert_cover(res.intervals, 60)
    with pytest.raises(LexibenchError):
        segment_with_prior(st, 0)


def test_scaled_moves_thresholds_toward_more_boundaries():
    more, fewer = CFG.scaled(2.0), CFG.scaled(0.5)
    assert more.stop_speed > CFG.stop_speed > fewer.stop_speed
    assert more.move_speed < CFG.move_speed < fewer.move_speed
    assert more.stationary_run > CFG.stationary_run > fewer.stationary_run
    assert more.min_gap < CFG.min_gap == fewer.min_gap == 5
    assert more.scale == 2.0
    with pytest.raises(LexibenchError):
        CFG.scaled(0)


def test_override_wins():
    st = Traj().move(30).move(30, axis=1).build()
    res = segment_with_prior(st, 3, override=[10, 40])
    assert res.source == "override" and res.intervals == [(0, 9), (10, 39), (40, 59)]
    assert res.matched and res.attempts == 0
    for bad in ([0, 40], [40, 10], [10, 60]):
        with pytest.raises(LexibenchError):
            segment_with_prior(st, 3, override=bad)


def test_missing_state_field_is_a_clear_error():
    st = Traj().move(30).build()
    del st["joint_positions"]
    with pytest.raises(LexibenchError, match="joint_positions"):
        segment(st)


# -- override file --------------------------------------------------------------------
def test_override_file_roundtrip(tmp_path):
    p = tmp_path / "ov.yaml"
    p.write_text("- {task: open_drawer, env_seed: 123, boundaries: [40, 95]}\n"
                 "- {task: close_jar, env_seed: 7, boundaries: [5], expected: 2, detected: 3, note: checked}\n")
    assert load_overrides(p) == {("open_drawer", 123): [40, 95], ("close_jar", 7): [5]}
    out = tmp_path / "mm.yaml"
    rows = [{"task": "a", "env_seed": np.int64(4), "boundaries": [np.int64(3), 9], "expected": 3, "detected": 3,
             "episode": 2, "other": "dropped"}]
    write_mismatch_list(out, rows)
    assert load_overrides(out) == {("a", 4): [3, 9]}
    write_mismatch_list(out, [])
    assert load_overrides(out) == {}
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    assert load_overrides(empty) == {}


@pytest.mark.parametrize("text, needle", [
    ("- {task: a, env_seed: 1, boundaries: [3, 9]\n", "invalid YAML"),
    ("task: a\n", "expected a list"),
    ("- {task: a, env_seed: 1, boundaries: [3]}\n- {task: b, boundaries: [3]}\n", "entry 1: env_seed"),
    ("- {task: a, env_seed: 1, boundaries: [9, 3]}\n", "entry 0: boundaries must be strictly increasing"),
    ("- {task: a, env_seed: 1, boundaries: [3, x]}\n", "entry 0: boundaries must be a list"),
    ("- {task: a, env_seed: 1, boundaries: [3], boundary: [4]}\n", "entry 0: unknown key(s) boundary"),
    ("- {task: a, env_seed: 1, boundaries: [3]}\n- {task: a, env_seed: 1, boundaries: [4]}\n", "listed twice"),
    ("- 5\n", "entry 0: expected a mapping"),
])
def test_malformed_override_file(tmp_path, text, needle):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(LexibenchError) as exc:
        load_overrides(p)
    msg = str(exc.value)
    assert str(p) in msg and needle in msg and "\n" not in msg


def test_missing_override_file(tmp_path):
    with pytest.raises(LexibenchError, match="cannot read"):
        load_overrides(tmp_path / "nope.yaml")


# -- boundary scores ------------------------------------------------------------------
def ivs_from_starts(ss, n=100):
    return intervals_from_boundaries(ss, n)


def test_boundary_scores_hand_computed():
    # predicted 10, 30, 52 vs true 11, 33, 70 at +-3: 10-11 and 30-33 match; 52 and 70 do not
    sc = boundary_scores(ivs_from_starts([10, 30, 52]), ivs_from_starts([11, 33, 70]), tol=3)
    assert (sc["tp"], sc["fp"], sc["fn"]) == (2, 1, 1)
    assert sc["precision"] == pytest.approx(2 / 3) and sc["recall"] == pytest.approx(2 / 3)
    assert sc["f1"] == pytest.approx(2 / 3)
    # one-to-one: two predictions next to one true boundary count once
    sc = boundary_scores(ivs_from_starts([10, 11]), ivs_from_starts([10]), tol=3)
    assert (sc["tp"], sc["fp"], sc["fn"]) == (1, 1, 0) and sc["precision"] == 0.5 and sc["recall"] == 1.0
    # tolerance edge: 4 frames off misses at +-3, hits at +-4
    assert boundary_scores(ivs_from_starts([14]), ivs_from_starts([10]), tol=3)["tp"] == 0
    assert boundary_scores(ivs_from_starts([14]), ivs_from_starts([10]), tol=4)["tp"] == 1
    # greedy must not steal: 8 and 12 against 10 and 14 pair as (8,10), (12,14)
    sc = boundary_scores(ivs_from_starts([8, 12]), ivs_from_starts([10, 14]), tol=2)
    assert sc["tp"] == 2
    # nothing predicted, something true
    sc = boundary_scores([(0, 99)], ivs_from_starts([50]))
    assert (sc["precision"], sc["recall"], sc["f1"]) == (1.0, 0.0, 0.0)
    # single-phase truth and prediction: nothing to find, nothing wrong
    assert boundary_scores([(0, 99)], [(0, 99)])["f1"] == 1.0


# -- the command ----------------------------------------------------------------------
def _write_demo_file(path: Path, trajs: list[tuple[dict, list[int], list[str], int]]) -> None:
    from lexibench_plugins.maniskill.demos import Demo, write_demos

    demos = []
    for state, ends, phases, seed in trajs:
        demos.append(Demo(task=path.stem, sim_task="Fake-v1", env_seed=seed, instruction="do it", variation=0,
                          success=True, state=state, keyframe_ends=np.array(ends), phases=phases,
                          objects=[""] * len(phases), statuses=["reached"] * len(phases),
                          actions={"position": np.zeros((len(phases), 3))}))
    write_demos(path, demos)


def test_segment_eval_command(tmp_path):
    t1 = Traj().move(30).move(30, axis=1).move(30, axis=2)
    t2 = Traj().move(30).move(30, axis=1)
    demo_dir = tmp_path / "demos"
    _write_demo_file(demo_dir / "toy.h5", [(t1.build(), [29, 59, 89], ["approach", "grasp", "lift"], 11),
                                           (t2.build(), [29, 59], ["approach", "push"], 12)])
    # a demo whose expert phases the rules cannot see (the prior expects 3, motion shows 2)
    _write_demo_file(demo_dir / "hard.h5", [(t2.build(), [14, 29, 59], ["approach", "grasp", "lift"], 5)])
    out = tmp_path / "eval.json"
    mm = tmp_path / "mm.yaml"
    r = lexibench("dataset", "segment-eval", "--demos", str(demo_dir), "--json", str(out), "--mismatches", str(mm))
    assert r.returncode == 0, r.stderr
    assert "toy" in r.stdout and "hard" in r.stdout and "OVERALL" in r.stdout
    res = json.loads(out.read_text())
    assert res["tasks"]["toy"]["count_rules"] == 1.0 and res["tasks"]["toy"]["f1"] == 1.0
    assert res["tasks"]["hard"]["count_prior"] == 0.0
    assert res["overall"]["demos"] == 3
    assert load_overrides(mm).keys() == {("hard", 5)}
    # the manual refinement: the override file fixes the remaining demo
    mm.write_text("- {task: hard, env_seed: 5, boundaries: [15, 30]}\n")
    r = lexibench("dataset", "segment-eval", "--demos", str(demo_dir), "--overrides", str(mm), "--json", str(out))
    assert r.returncode == 0, r.stderr
    res = json.loads(out.read_text())
    assert res["tasks"]["hard"]["count_final"] == 1.0 and res["tasks"]["hard"]["overrides"] == 1
    assert res["tasks"]["hard"]["f1"] == 1.0
    # bad input: one line, non-zero exit
    mm.write_text("- {task: hard, env_seed: five, boundaries: [15, 30]}\n")
    r = lexibench("dataset", "segment-eval", "--demos", str(demo_dir), "--overrides", str(mm))
    assert r.returncode != 0 and "entry 0: env_seed" in r.stderr and "Traceback" not in r.stderr
    r = lexibench("dataset", "segment-eval", "--demos", str(tmp_path / "missing"))
    assert r.returncode != 0 and "no such demo file" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.slow
def test_segment_eval_on_real_demos(tmp_path, tmp_path_factory):
    from ..helpers import real_demos

    files = sorted(real_demos(tmp_path_factory).glob("*.h5"))[:2]
    assert files
    for f in files:
        out = tmp_path / f"{f.stem}.json"
        r = lexibench("dataset", "segment-eval", "--demos", str(f), "--json", str(out), timeout=300)
        assert r.returncode == 0, r.stderr
        res = json.loads(out.read_text())["overall"]
        assert res["demos"] > 0
        assert res["count_prior"] >= 0.9 and res["f1"] >= 0.9, res

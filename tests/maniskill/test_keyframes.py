"""PerAct's keyframe discovery heuristic: its rules on synthetic signals, and recovery of
the expert's own keyframes on real expert demos."""

from __future__ import annotations

import numpy as np
import pytest

from lexibench_plugins.maniskill.keyframes import discover_keyframes, match_keyframes

MOVING = 0.5  # rad/s, well above PerAct's 0.1 stopping delta


def _signals(segments):
    """Velocities and gripper from (n_frames, moving, gripper_open) segments."""
    vel, grip = [], []
    for n, moving, open_ in segments:
        vel += [[MOVING if moving else 0.0] * 7] * n
        grip += [open_] * n
    return np.array(vel), np.array(grip)


def test_gripper_change_and_last_frame_are_keyframes():
    vel, grip = _signals([(10, True, True), (10, True, False)])
    assert discover_keyframes(vel, grip) == [10, 19]


def test_a_stop_is_one_keyframe_thanks_to_the_buffer():
    # 10 moving, 8 stopped, 10 moving: the stop is detected once, at its first frame,
    # then suppressed by the 4-frame buffer (PerAct re-arms after the buffer runs out)
    vel, grip = _signals([(10, True, True), (3, False, True), (10, True, True)])
    assert discover_keyframes(vel, grip) == [10, 22]


def test_stop_needs_a_steady_gripper():
    # the gripper changed one frame before the arm stops: no stop keyframe there
    vel, grip = _signals([(9, True, True), (1, True, False), (3, False, False), (10, True, False)])
    kf = discover_keyframes(vel, grip)
    assert kf[0] == 9 and 10 not in kf


def test_stop_right_before_the_end_merges_into_the_last_frame():
    vel, grip = _signals([(10, True, True), (2, False, True)])
    assert discover_keyframes(vel, grip) == [11]


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError):
        discover_keyframes(np.zeros((5, 7)), np.zeros(4))


def test_match_keyframes():
    m = match_keyframes([2, 20, 41, 80], [20, 40, 78], tolerance=3)
    assert (m.matched, m.reference, m.discovered, m.max_offset) == (3, 3, 4, 2)
    assert m.recall == 1.0 and m.precision == 0.75


@pytest.fixture(scope="module")
def sim():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    s = ManiSkillSimulator(cameras=("front",), image_size=64, point_cloud=False)
    yield s
    s.close()


#: Frames a discovered keyframe may sit from the expert's: a gripper change is detected at
#: the first of the executor's 6 gripper steps, 5 frames before the keyframe's end.
TOLERANCE = 6


@pytest.mark.parametrize("task,seed", [("PickCube-v1", 0)])
def test_recovers_expert_keyframes(sim, task, seed):
    _check_recovery(sim, task, seed)


@pytest.mark.slow
@pytest.mark.parametrize("task,seed", [("StackCube-v1", 1), ("PushCube-v1", 0), ("LiftPegUpright-v1", 2)])
def test_recovers_expert_keyframes_more_tasks(sim, task, seed):
    _check_recovery(sim, task, seed)


def _check_recovery(sim, task, seed):
    from lexibench_plugins.maniskill.experts.runner import concat_trajectories, run_expert_episode, task_spec_for
    from lexibench_plugins.maniskill.keyframes import discover_from_trajectory

    ep = run_expert_episode(sim, task_spec_for(task), seed)
    assert ep.success
    dense, ends = concat_trajectories(ep.results)
    found = discover_from_trajectory(dense)
    m = match_keyframes(found, ends.tolist(), TOLERANCE)
    # every executed keyframe is recovered; the heuristic also fires where a planned
    # motion starts from rest (its velocity ramps up through the 0.1 rad/s band), which is
    # PerAct's behaviour and is not asserted away here
    assert m.recall == 1.0, (found, ends.tolist())
    assert found[-1] == ends[-1]

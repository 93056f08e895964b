"""The "cups" family (place_cups): the expert succeeds and its phase predicates
hold after each keyframe, doing nothing fails, a dropped cup fails its lift/transfer
predicate and the success predicate, and the task's objects render in the front camera."""

from __future__ import annotations

import pytest

from tests.maniskill import family_helpers as fh

NAME = "PlaceCups-v1"
#: seed 6: one cup (fast); slow: seed 1 (two cups) and seed 8 (three cups)
FAST_SEED = 6
SLOW_SEEDS = (1, 8)
FAM = fh.Family({NAME: "place_cups"}, registry=True)

sim = fh.sim_fixture(**fh.SMALL_FRONT)


def test_task_is_well_formed():
    t = FAM.task(NAME)
    fh.assert_well_formed(t, FAM.module(NAME), NAME, entry="truthy", phases=None)
    fh.assert_phases_atomic(t.phases(type("E", (), {"n": 3})()), t.phase_objects)  # the longest: three cups


def test_expert_succeeds_and_phase_predicates_hold(sim):
    fh.assert_succeeded(fh.run_expert(sim, FAM.task(NAME), NAME, FAST_SEED, strict=True))


@pytest.mark.slow
@pytest.mark.parametrize("seed", SLOW_SEEDS)
def test_expert_succeeds_on_more_seeds(sim, seed):
    fh.assert_succeeded(fh.run_expert(sim, FAM.task(NAME), NAME, seed, strict=True))


def test_doing_nothing_fails(sim):
    fh.assert_doing_nothing_fails(sim, FAM.task(NAME), NAME, (0.0, 0.01, 0.0), seed=FAST_SEED,
                                  ignore_collisions=True, every_step=False)


def test_dropping_the_cup_fails(sim):
    ms = FAM.task(NAME)
    env = fh.reset(sim, NAME, FAST_SEED, ms.instruction)
    checks = ms.phase_checks(env)
    fh.play_expert(sim, ms, "transfer")
    fh.assert_drop_fails(sim, env, checks[3](env), checks, (2, 3), (0.01,), ignore_collisions=True)


def test_task_renders_its_objects():
    with fh.simulator(image_size=128, point_cloud=False) as s:  # the default cameras
        obs = s.reset(fh.spec(NAME), 0, FAM.task(NAME).instruction)
        fh.assert_camera_sees(obs, "front", {"cups": s.env.cups[:s.env.n], "holder": s.env.holder}, 128)


def test_a_placement_with_no_room_left_starts_over_and_others_are_unchanged(monkeypatch):
    """Three cups 0.13 m apart: one greedy pass leaves no room in ~3% of scenes (RandomState
    4 is one); the restart places them, and scenes placed on the first pass stay as they were."""
    import numpy as np

    from lexibench_plugins.maniskill.tasks import parts_transport as pt
    from lexibench_plugins.maniskill.tasks.place_cups import PlaceCupsEnv as E

    box = (E.CUP_X[0], E.CUP_ABS_Y[0]), (E.CUP_X[1], E.CUP_ABS_Y[1])
    placed = pt.sample_positions(np.random.RandomState(4), 3, *box, E.MIN_DIST)
    d = np.linalg.norm(placed[:, None] - placed[None], axis=-1)
    assert (d[np.triu_indices(3, 1)] >= E.MIN_DIST).all()
    first_pass = pt.sample_positions(np.random.RandomState(6), 3, *box, E.MIN_DIST)
    monkeypatch.setattr(pt, "RESTARTS", 0)
    with pytest.raises(RuntimeError, match="could not place 3 objects"):
        pt.sample_positions(np.random.RandomState(4), 3, *box, E.MIN_DIST)
    np.testing.assert_array_equal(pt.sample_positions(np.random.RandomState(6), 3, *box, E.MIN_DIST), first_pass)

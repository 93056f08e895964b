"""StackCups-v1 (issue 4, part 2): the expert succeeds and agrees with its phase
predicates, doing nothing fails, dropping the held cup fails its lift and transfer
predicates, and the cups render on CPU."""

from __future__ import annotations

import pytest

from tests.maniskill import family_helpers as fh

NAME = "StackCups-v1"
FAM = fh.Family({NAME: "stack_cups"}, registry=True)

sim = fh.sim_fixture(**fh.SMALL_FRONT, record_state=False)


def test_task_is_well_formed():
    fh.assert_well_formed(FAM.task(NAME), FAM.module(NAME), None)


def _run(sim, seed: int, stop_after: int | None = None) -> fh.Run:
    return fh.run_expert(sim, FAM.task(NAME), NAME, seed, stop_after=stop_after, stop_on_success=False)


def _check(sim, seed):
    run = _run(sim, seed)
    fh.assert_succeeded(run)
    for text in (FAM.task(NAME).instruction, *FAM.task(NAME).variations):
        assert run.env.colors[0] in text.format(**run.env.instruction_fields()) or "{color}" not in text


def test_expert_succeeds_and_phases_hold(sim):
    _check(sim, 0)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
def test_expert_succeeds_and_phases_hold_more_seeds(sim, seed):
    _check(sim, seed)


def test_doing_nothing_fails(sim):
    fh.assert_doing_nothing_fails(sim, FAM.task(NAME), NAME, fh.UP_AND_BACK, from_start=True,
                                  predicates="past_first", checks_at_reset=True)


def test_dropping_the_cup_fails(sim):
    """Open the gripper right after the first transfer: lift, transfer and success fail."""
    run = _run(sim, 0, stop_after=3)
    fh.assert_drop_fails(sim, run.env, run.done[3][1], run.checks, (2, 3), (0.005, 0.05))


def test_task_renders_and_its_cups_are_visible():
    with fh.simulator(point_cloud=False, record_state=False) as s:  # default cameras and size
        obs = s.reset(fh.spec(NAME), 0, FAM.task(NAME).instruction)
        fh.assert_front_shows(obs, [(cup.name, cup) for cup in s.env.cups])

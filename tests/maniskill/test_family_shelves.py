"""The "shelves" family (pick and place onto shelves: cupboard, safe): experts succeed and
their phase predicates hold after each keyframe, doing nothing fails, a dropped object
fails the lift/transfer predicate (and, after the lift, success), every task renders."""

from __future__ import annotations

import pytest

from tests.maniskill import family_helpers as fh

#: sim_task -> (module, split, {camera: env attributes of the objects that camera must see})
#: (the safe hides the money lying in front of it from the front camera; the wrist sees it)
TASKS = {
    "PutGroceriesInCupboard-v1": ("put_groceries_in_cupboard", "seen", {"front": ("cupboard", "items")}),
    "PutMoneyInSafe-v1": ("put_money_in_safe", "seen", {"front": ("safe",), "wrist": ("safe", "money")}),
}
NAMES = list(TASKS)
HELD = {
    "PutGroceriesInCupboard-v1": lambda env: env.item(),
    "PutMoneyInSafe-v1": lambda env: env.money,
}
FAM = fh.Family({name: module for name, (module, _, _) in TASKS.items()}, registry=True)
#: how the experts run: to their end, every keyframe reached and its predicate holding
RUN = {"stop_on_success": False, "strict": True}

sim = fh.sim_fixture(**fh.SMALL_FRONT)


def test_tasks_are_well_formed():
    for name in NAMES:
        fh.assert_well_formed(FAM.task(name), FAM.module(name), name, entry="truthy")


def test_variations_fill_the_instruction(sim):
    seen = {name: set() for name in NAMES}
    for name in NAMES:
        ms = FAM.task(name)
        for seed in range(6):
            fields = fh.reset(sim, name, seed, ms.instruction).instruction_fields()
            assert ms.instruction.format(**fields) != ms.instruction
            seen[name].add(tuple(sorted(fields.items())))
        assert len(seen[name]) >= 2, (name, seen[name])


test_expert_succeeds_and_phase_predicates_hold = fh.expert_test(FAM, **RUN)
test_expert_succeeds_on_more_seeds = pytest.mark.slow(fh.expert_test(FAM, seeds=[1, 2], **RUN))
test_doing_nothing_fails = fh.doing_nothing_test(FAM, fh.UP_DOWN, ignore_collisions=True)
test_dropping_the_object_fails = fh.grasp_drop_test(FAM, HELD)

render_sim = fh.sim_fixture(image_size=128, point_cloud=False)  # the default cameras
test_task_renders_its_objects = fh.cameras_test(FAM, {name: views for name, (_, _, views) in TASKS.items()}, 128)

"""The "surface" task family (sliding, pushing, dragging, sweeping, wiping; lids on
horizontal hinges): experts succeed and agree with their phase predicates, doing nothing
fails, dropping a held tool fails, and every task renders on CPU."""

from __future__ import annotations

import pytest

from tests.maniskill import family_helpers as fh

#: sim_task -> (module, names of the env attributes holding its objects)
FAMILY = {
    "SlideBlockToColorTarget-v1": ("slide_block_to_color_target", ["block"]),
    "ReachAndDrag-v1": ("reach_and_drag", ["stick", "cube"]),
    "SweepToDustpanOfSize-v1": ("sweep_to_dustpan_of_size", ["broom", "dirt"]),
    "WipeDesk-v1": ("wipe_desk", ["sponge", "dirt"]),
    "PushBlockToTarget-v1": ("push_block_to_target", ["block", "target"]),
    "CloseBox-v1": ("close_box", ["box"]),
    "CloseLaptopLid-v1": ("close_laptop_lid", ["laptop"]),
}
#: tasks with a held tool: (the phase index after which the tool is dropped, the phases
#: whose predicates must then fail)
DROP = {
    "ReachAndDrag-v1": (3, [2, 3]),  # after the first transfer: lift and transfer fail
    "SweepToDustpanOfSize-v1": (3, [2, 3]),
    "WipeDesk-v1": (2, [2]),  # right after the lift
}
NAMES = list(FAMILY)
FAM = fh.Family({name: module for name, (module, _) in FAMILY.items()}, registry=True)
#: how the experts run: to their end, one atomic phase and one object per keyframe
RUN = {"stop_on_success": False, "objects": True, "atomic": True}

sim = fh.sim_fixture(**fh.SMALL_FRONT, record_state=False)
test_task_is_well_formed = fh.well_formed_test(FAM, unique_variations=True, phases=None)
test_expert_succeeds_and_phases_hold = fh.expert_test(FAM, fills_instruction=True, **RUN)
test_expert_succeeds_and_phases_hold_more_seeds = pytest.mark.slow(
    fh.expert_test(FAM, seeds=[1, 2], seed_first=True, fills_instruction=True, **RUN))
# the start pose, alternately raised by 1 cm: the executor cannot plan a zero-length
# motion (an empty path raises IndexError in KeyframeExecutor._execute)
test_doing_nothing_fails = fh.doing_nothing_test(FAM, fh.UP_AND_BACK, from_start=True)


@pytest.mark.parametrize("name", list(DROP))
def test_dropping_the_tool_fails(sim, name):
    after, failing = DROP[name]
    run = fh.run_expert(sim, FAM.task(name), name, 0, stop_after=after, **RUN)
    checks = FAM.task(name).phase_checks(run.env)
    fh.assert_drop_fails(sim, run.env, run.done[after][1], checks, failing, (0.005, 0.05))


render_sim = fh.sim_fixture(point_cloud=False, record_state=False)  # default cameras and size


@pytest.mark.parametrize("name", NAMES)
def test_task_renders_and_its_objects_are_visible(render_sim, name):
    obs = render_sim.reset(fh.spec(name), 0, FAM.task(name).instruction)
    fh.assert_front_shows(obs, [(f"{name}: {attr}", getattr(render_sim.env, attr)) for attr in FAMILY[name][1]])

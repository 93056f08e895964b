"""The "transport" family (pick, carry, place, stack): experts succeed and their phase
predicates hold after each keyframe, doing nothing fails, a dropped object fails the
phase it belongs to and the success predicate, and every task renders its objects."""

from __future__ import annotations

import numpy as np
import pytest

from lexibench.interfaces import KeyframeAction
from lexibench_plugins.maniskill.atomic_actions import ATOMIC_ACTIONS
from tests.maniskill import family_helpers as fh

#: sim_task -> (module, split, the env attributes of the objects the cameras must see)
TASKS = {
    "PickUpCup-v1": ("pick_up_cup", "unseen", ("cup", "distractor")),
    "StackBlocks-v1": ("stack_blocks", "seen", ("platform", "blocks", "distractors")),
    "PhoneOnBase-v1": ("phone_on_base", "unseen", ("phone", "base")),
    "PutKnifeOnChoppingBoard-v1": ("put_knife_on_chopping_board", "unseen", ("knife", "holder", "board")),
    "MeatOffGrill-v1": ("meat_off_grill", "seen", ("grill", "chicken", "steak", "plate")),
    "PickAndLift-v1": ("pick_and_lift", "extra", ("block", "distractors", "goal")),
    "HangMugOnRack-v1": ("hang_mug_on_rack", "extra", ("mug", "rack")),
}
NAMES = list(TASKS)
#: The seed of the fast expert test per task (0 unless said): StackBlocks' seed 0 asks for
#: a 4-block tower, which toppled in 2 of 5 runs of that seed (the planner's paths vary
#: from run to run) although 50/50 CLI episodes succeeded; seed 2 (2 blocks) is fast and
#: stable, the slow test covers 3- and 4-block towers.
FAST_SEED = {"StackBlocks-v1": 2}
SLOW_SEEDS = {"StackBlocks-v1": (1, 4)}
#: The held object of each task (for the drop test), read from the env after reset.
HELD = {
    "PickUpCup-v1": lambda env: env.cup,
    "StackBlocks-v1": lambda env: env.blocks[_first_block(env)],
    "PhoneOnBase-v1": lambda env: env.phone,
    "PutKnifeOnChoppingBoard-v1": lambda env: env.knife,
    "MeatOffGrill-v1": lambda env: env.target(),
    "PickAndLift-v1": lambda env: env.block,
    "HangMugOnRack-v1": lambda env: env.mug,
}
FAM = fh.Family({name: module for name, (module, _, _) in TASKS.items()}, registry=True)
#: how the experts run: to their first success, every keyframe reached and its predicate holding
RUN = {"strict": True}


def _first_block(env) -> int:
    from lexibench_plugins.maniskill.experts.stack_blocks import stack_order

    return int(stack_order(env)[0])


sim = fh.sim_fixture(**fh.SMALL_FRONT)


def test_tasks_are_well_formed():
    for name in NAMES:
        t = FAM.task(name)
        fh.assert_well_formed(t, FAM.module(name), name, entry="truthy", phases="if_static")
        assert len(t.phase_objects) >= 1


def test_unseen_tasks_use_only_actions_of_seen_tasks(sim):
    seen: set[str] = set()
    unseen: dict[str, set[str]] = {}
    for name, (_, split, _) in TASKS.items():
        ms = FAM.task(name)
        phases = set(ms.phases_for(fh.reset(sim, name, 0, ms.instruction)))
        assert phases <= set(ATOMIC_ACTIONS)
        if split == "seen":
            seen.update(phases)
        elif split == "unseen":
            unseen[name] = phases
    for name, phases in unseen.items():
        assert phases <= seen, (name, phases - seen)


test_expert_succeeds_and_phase_predicates_hold = fh.expert_test(FAM, seed=FAST_SEED, **RUN)


@pytest.mark.slow
@pytest.mark.parametrize("k", [0, 1])
@pytest.mark.parametrize("name", NAMES)
def test_expert_succeeds_on_more_seeds(sim, name, k):
    fh.assert_succeeded(fh.run_expert(sim, FAM.task(name), name, SLOW_SEEDS.get(name, (1, 2))[k], **RUN))


def test_the_hung_mug_stays_on_the_peg(sim):
    """The hang is judged right after the release: the mug must still hang a moment later."""
    ms = FAM.task("HangMugOnRack-v1")
    env = fh.reset(sim, "HangMugOnRack-v1", 0, ms.instruction)
    for kf in ms.expert(sim):
        sim.step(kf.action)
    assert env.hung()
    for k in range(2):  # the open hand backs off along the peg; the mug keeps hanging
        p, q = fh.tcp(env)
        sim.step(KeyframeAction(position=p + np.array([0.03, 0.0, 0.0]), quaternion=q, gripper_open=True,
                                ignore_collisions=True))
    assert env.hung()


test_doing_nothing_fails = fh.doing_nothing_test(FAM, fh.UP_DOWN, ignore_collisions=True)
# after the transfer the object hangs a few centimetres over its target, so a drop there
# may legitimately land it on the target (a phone falling into its cradle): only the
# transfer predicate is required to fail
test_dropping_the_object_fails = fh.grasp_drop_test(FAM, HELD, skip_missing=True)

render_sim = fh.sim_fixture(image_size=128, point_cloud=False)  # the default cameras
test_task_renders_its_objects = fh.cameras_test(FAM, {n: {"front": attrs} for n, (_, _, attrs) in TASKS.items()}, 128)

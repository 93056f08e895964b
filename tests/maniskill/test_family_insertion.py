"""The insertion family (docs/tasks/insertion.md): pegs, rings, holes, slots and hoops.

For each task: its expert succeeds and, after each of its keyframes, the predicate of
that phase holds; doing nothing fails; dropping the held object right after the lift
(or the transfer) fails both the success predicate and that phase's predicate; a reset
renders the task's objects on CPU. The multi-seed runs are marked slow.
"""

from __future__ import annotations

import pytest

from tests.maniskill import family_helpers as fh

#: task id -> module (tasks/<module>.py, experts/<module>.py)
FAMILY = {
    "InsertOntoSquarePeg-v1": "insert_onto_square_peg",
    "PlaceShapeInShapeSorter-v1": "place_shape_in_shape_sorter",
    "PlaceWineAtRackLocation-v1": "place_wine_at_rack_location",
    "BasketballInHoop-v1": "basketball_in_hoop",
    "InsertPegInHole-v1": "insert_peg_in_hole",
    "PlaceBlockOnTarget-v1": "place_block_on_target",
    "InsertUsbInComputer-v1": "insert_usb_in_computer",
    "ReorientObject-v1": "reorient_object",
}
#: the actors a camera must see, per task (attribute names on the env)
ACTORS = {
    "InsertOntoSquarePeg-v1": ("ring", "base"),
    "PlaceShapeInShapeSorter-v1": ("shape", "sorter"),
    "PlaceWineAtRackLocation-v1": ("bottle", "rack"),
    "BasketballInHoop-v1": ("ball", "hoop"),
    "InsertPegInHole-v1": ("peg", "block"),
    "PlaceBlockOnTarget-v1": ("block", "target_marker"),
    "InsertUsbInComputer-v1": ("usb", "computer"),
    "ReorientObject-v1": ("block", "pad"),
}
#: the phases after which the held object is dropped. After the lift, the drop must fail
#: the task; after the transfer the object hangs right over its target (the ring over its
#: peg, the ball over the hoop), where a drop may legitimately succeed, so there only the
#: transfer predicate (the object is held) must fail.
DROP_AFTER = ("lift", "transfer")

NAMES = list(FAMILY)
FAM = fh.Family(FAMILY)

sim = fh.sim_fixture(**fh.SMALL_FRONT, record_state=False)
test_task_is_well_formed = fh.well_formed_test(FAM, sim_task=True, unique_variations=True, phases="static_or_none")

#: Experts whose quarter turn falls back on RRTConnect, whose path depends on the planner's
#: random state (so on what ran before in the process): measured 49/50 with 4 of 50
#: rotate predicates failing (docs/tasks/insertion.md). Their tests take the first
#: good run of a few seeds.
RRT_DEPENDENT = {"ReorientObject-v1"}


def _first_good(sim, name: str, seeds: tuple[int, ...], *, succeeded: bool = True, **options) -> fh.Run:
    """The first run of the seeds (those after the first only for an RRT-dependent expert)
    whose predicates all hold (and that succeeded), else the last run."""
    for seed in seeds if name in RRT_DEPENDENT else seeds[:1]:
        run = fh.run_expert(sim, FAM.task(name), name, seed, objects=True, **options)
        if (run.success or not succeeded) and all(ok for _, ok in run.done):
            break
    return run


@pytest.mark.parametrize("name", NAMES)
def test_expert_succeeds_and_every_phase_predicate_holds(sim, name):
    fh.assert_succeeded(_first_good(sim, name, (0, 1, 2)))


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("name", NAMES)
def test_expert_succeeds_on_more_seeds(sim, name, seed):
    fh.assert_succeeded(_first_good(sim, name, (seed, seed + 10)), complete=False)


test_doing_nothing_fails = fh.doing_nothing_test(FAM, fh.UP_DOWN, ignore_collisions=True, every_step=False)


@pytest.mark.parametrize("name", NAMES)
def test_dropping_the_object_fails_its_phase(sim, name):
    task = FAM.task(name)
    for phase in DROP_AFTER:
        run = _first_good(sim, name, (0, 1, 2), succeeded=False, stop_after=phase)
        assert not run.success and run.done[-1] == (phase, True), run.done
        dropped = fh.hover(sim, fh.UP_DOWN[:2], ignore_collisions=True)[-1]  # open the gripper where it is
        checks = task.phase_checks(run.env)
        assert not checks[task.phases.index(phase)](run.env), f"{phase} still holds after the drop"
        if phase == "lift":
            assert not dropped.success and not run.env._success()


@pytest.mark.parametrize("name", NAMES)
def test_instruction_names_the_variation_and_follows_the_seed(sim, name):
    task = FAM.task(name)
    seen = set()
    for seed in range(4):
        env = fh.reset(sim, name, seed, task.instruction)
        fields = env.instruction_fields()
        for template in (task.instruction, *task.variations):
            template.format(**fields)  # every template's placeholders are provided
        seen.add(tuple(sorted(fields.items())))
        fh.reset(sim, name, seed, task.instruction)
        assert env.instruction_fields() == fields  # the seed determines the variation
    if "{" in task.instruction:
        assert len(seen) >= 2, seen


test_renders_on_cpu_with_the_objects_in_view = fh.render_test(FAM, ACTORS, point_cloud=False)  # default cameras

"""The "hinges" task family (doors on vertical hinges, a lid flipped open by its tab):
experts succeed and agree with their phase predicates, doing nothing fails, letting go of
the handle / tab before the swing fails, and every task renders on CPU."""

from __future__ import annotations

import pytest

from tests.maniskill import family_helpers as fh

#: sim_task -> (module, the env attribute holding its articulation, the atomic action it covers)
FAMILY = {
    "OpenDoor-v1": ("open_door", "cabinet", "revolve-out"),
    "OpenMicrowave-v1": ("open_microwave", "cabinet", "revolve-out"),
    "CloseDoor-v1": ("close_door", "cabinet", "revolve-in"),
    "CloseMicrowave-v1": ("close_microwave", "cabinet", "revolve-in"),
    "OpenBox-v1": ("open_box", "box", "flip-open"),
    "OpenLaptopLid-v1": ("open_laptop_lid", "box", "flip-open"),
}
#: tasks that grasp a handle / tab: the index of the grasp phase
GRASPED = {"OpenDoor-v1": 1, "OpenMicrowave-v1": 1, "OpenBox-v1": 1, "OpenLaptopLid-v1": 1}
NAMES = list(FAMILY)
FAM = fh.Family({name: module for name, (module, _, _) in FAMILY.items()}, registry=True)
#: how the experts run: to their end, whether or not an earlier keyframe succeeds
RUN = {"stop_on_success": False}

sim = fh.sim_fixture(**fh.SMALL_FRONT, record_state=False)


@pytest.mark.parametrize("name", NAMES)
def test_task_is_well_formed(name):
    task = FAM.task(name)
    fh.assert_well_formed(task, FAM.module(name), name, unique_variations=True)
    assert FAMILY[name][2] in task.phases


test_expert_succeeds_and_phases_hold = fh.expert_test(FAM, fills_instruction=True, **RUN)
test_expert_succeeds_and_phases_hold_more_seeds = pytest.mark.slow(
    fh.expert_test(FAM, seeds=[1, 2], seed_first=True, fills_instruction=True, **RUN))
test_doing_nothing_fails = fh.doing_nothing_test(FAM, fh.UP_AND_BACK, from_start=True, predicates="past_first")


@pytest.mark.parametrize("name", list(GRASPED))
def test_letting_go_before_the_swing_fails(sim, name):
    """Release the handle / tab right after the grasp, then make the expert's swing with
    the gripper open: the part does not follow, and the grasp and swing predicates fail."""
    g = GRASPED[name]
    t = FAM.task(name)
    env = fh.reset(sim, name, 0, t.instruction)
    checks = t.phase_checks(env)
    it = t.expert(sim)
    for k in range(g + 1):
        sim.step(next(it).action)
    assert checks[g](env), "the grasp should hold before the release"
    # open in place, then back off 4 cm up: the fingers are clear of the handle / tab
    fh.hover(sim, (0.002, 0.04), from_start=True)
    assert not checks[g](env)
    swing = next(it).action
    swing.gripper_open = True
    res = sim.step(swing)
    assert not res.success and not env._success()
    assert not checks[-1](env)


render_sim = fh.sim_fixture(point_cloud=False, record_state=False)  # default cameras and size


@pytest.mark.parametrize("name", NAMES)
def test_task_renders_and_its_parts_are_visible(render_sim, name):
    obs = render_sim.reset(fh.spec(name), 0, FAM.task(name).instruction)
    art = getattr(render_sim.env, FAMILY[name][1])
    moving = [lk for lk in art.get_links() if lk.name in ("door", "lid")]
    assert moving, f"{name}: no door / lid link"
    fh.assert_front_shows(obs, [(f"{name}: its {lk.name}", lk) for lk in moving])


# ---------------------------------------------------------------------------------------
# Phase predicates of the wrapped ManiSkill built-ins (plugins/maniskill/tasks/parts_builtins.py),
# written with this family (issue 4, part 3): the same agreement checks as above.
BUILTINS = ["PickCube-v1", "StackCube-v1", "PushCube-v1", "PullCube-v1", "PlaceSphere-v1", "LiftPegUpright-v1",
            "PokeCube-v1", "StackPyramid-v1"]
BUILTIN_FAM = fh.Family(dict.fromkeys(BUILTINS, "parts_builtins"), registry=True)


def test_builtins_have_phase_checks():
    for name in BUILTINS:
        assert callable(BUILTIN_FAM.task(name).phase_checks), name


def test_builtin_expert_agrees_with_its_phase_checks(sim):
    fh.assert_succeeded(fh.run_expert(sim, BUILTIN_FAM.task("PickCube-v1"), "PickCube-v1", 0, **RUN))


test_builtin_expert_agrees_with_its_phase_checks_slow = pytest.mark.slow(
    fh.expert_test(BUILTIN_FAM, names=BUILTINS[1:], **RUN))


@pytest.mark.parametrize("name", BUILTINS)
def test_builtin_phase_checks_fail_at_the_start(sim, name):
    """Right after reset nothing is grasped, lifted, moved or placed: every predicate
    past the first approach is false."""
    t = BUILTIN_FAM.task(name)
    env = fh.reset(sim, name, 0, t.instruction)
    checks = t.phase_checks(env)
    assert len(checks) == len(t.phases_for(env))
    # one small motion first: right after a reset, ManiSkill's contact forces (which
    # is_grasping reads) can still be those of the previous episode's last step
    fh.hover(sim, (0.01,))
    assert not any(c(env) for c in checks[1:]), [c(env) for c in checks]


def test_builtin_dropping_the_cube_fails_lift_and_transfer(sim):
    """PickCube: open the gripper right after the lift: lift and transfer predicates fail."""
    name = "PickCube-v1"
    run = fh.run_expert(sim, BUILTIN_FAM.task(name), name, 0, stop_after=2, **RUN)
    fh.assert_drop_fails(sim, run.env, run.checks[2](run.env), run.checks, (2, 3), (0.01,), success_fails=False)

"""The mechanisms family (docs/tasks/mechanisms.md): buttons, switches, jar lids, taps.

For each task: its expert succeeds and, after each of its keyframes, the predicate of
that phase holds; doing nothing fails; for tasks with a held object, dropping it right
after the lift (or the transfer) fails both the success predicate and that phase's
predicate; a reset renders the task's objects on CPU. The multi-seed runs are marked slow.
"""

from __future__ import annotations

import pytest

from tests.maniskill import family_helpers as fh

#: task id -> module (tasks/<module>.py, experts/<module>.py)
FAMILY = {
    "PushButtons-v1": "push_buttons",
    "PressSwitch-v1": "press_switch",
    "LampOn-v1": "lamp_on",
    "CloseJar-v1": "close_jar",
    "OpenJar-v1": "open_jar",
    "TurnTap-v1": "turn_tap",
}
#: what a camera must see, per task: env attribute -> an actor, articulation or list of them
VISIBLE = {
    "PushButtons-v1": ("buttons",),
    "PressSwitch-v1": ("switch",),
    "LampOn-v1": ("lamp",),
    "CloseJar-v1": ("jars", "lid"),
    "OpenJar-v1": ("jars", "lids"),
    "TurnTap-v1": ("tap",),
}
#: the phases after which the held object is dropped, per task with a held object
DROP_AFTER = {"CloseJar-v1": ("lift", "transfer"), "OpenJar-v1": ("lift",)}

FAM = fh.Family(FAMILY)

sim = fh.sim_fixture(**fh.SMALL_FRONT, record_state=False)
test_task_is_well_formed = fh.well_formed_test(FAM, sim_task=True, entry="phase_checks", phases="if_static")
test_expert_succeeds_and_phase_predicates_hold = fh.expert_test(FAM)
test_expert_succeeds_on_more_seeds = pytest.mark.slow(fh.expert_test(FAM, seed=(1, 2), complete=False,
                                                                     atomic_done=True))
test_doing_nothing_fails = fh.doing_nothing_test(FAM, fh.NUDGES, ignore_collisions=True, every_step=False)
test_dropping_the_object_fails = fh.drop_test(FAM, DROP_AFTER, fh.NUDGES[:2], ignore_collisions=True)


def test_push_buttons_order_matters(sim):
    """Pressing the named buttons in the wrong order (or a distractor) fails."""
    from lexibench_plugins.maniskill.experts.parts_mechanisms import press_down
    from lexibench_plugins.maniskill.experts.push_buttons import PRESS_DEPTH

    name = "PushButtons-v1"
    for seed in range(20):
        sim.reset(fh.spec(name), seed, "")
        if len(sim.env.targets) >= 2:
            break
    env = sim.env
    wrong = [env.targets[1], env.targets[0]]
    for i in wrong:
        for kf in press_down(env, env.cap_top(i), PRESS_DEPTH, "button"):
            res = sim.step(kf.action)
    assert env.press_order[:2] == wrong
    assert not env._success() and not res.success


def test_push_buttons_instruction_names_the_colours(sim):
    name = "PushButtons-v1"
    env = fh.reset(sim, name, 5, FAM.task(name).instruction)
    text = sim._instruction
    for i in env.targets:
        assert env.colors[i] in text
    assert text.count("button") == len(env.targets)


test_renders_on_cpu = pytest.mark.slow(fh.render_test(FAM, VISIBLE, point_cloud=False, record_state=False))

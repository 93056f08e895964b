"""light_bulb_in (the bulbs-doors family, docs/tasks/bulbs-doors.md).

It is checked as those of test_family_mechanisms.py are (expert and phase
predicates, doing nothing, drops after the lift and the transfer, rendering on CPU),
and screwing in the wrong bulb fails. The multi-seed runs and the render are slow.
"""

from __future__ import annotations

import pytest

from tests.maniskill import family_helpers as fh

#: task id -> module (tasks/<module>.py, experts/<module>.py)
FAMILY = {"LightBulbIn-v1": "light_bulb_in"}
#: what a camera must see, per task: env attribute -> an actor, articulation or list of them
VISIBLE = {"LightBulbIn-v1": ("holders", "bulbs", "socket")}
#: the phases after which the held object is dropped, per task with a held object
DROP_AFTER = {"LightBulbIn-v1": ("lift", "transfer")}

FAM = fh.Family(FAMILY)

sim = fh.sim_fixture(**fh.SMALL_FRONT, record_state=False)
test_task_is_well_formed = fh.well_formed_test(FAM, sim_task=True, entry="phase_checks", phases="if_static")
test_expert_succeeds_and_phase_predicates_hold = fh.expert_test(FAM)
test_expert_succeeds_on_more_seeds = pytest.mark.slow(fh.expert_test(FAM, seed=(1, 2), complete=False))
test_doing_nothing_fails = fh.doing_nothing_test(FAM, fh.NUDGES, ignore_collisions=True, every_step=False)
test_dropping_the_object_fails = fh.drop_test(FAM, DROP_AFTER, fh.NUDGES[:2], ignore_collisions=True)


def test_light_bulb_wrong_bulb_fails(sim):
    """Screwing the other holder's bulb into the socket does not count."""
    name = "LightBulbIn-v1"
    task = FAM.task(name)
    env = fh.reset(sim, name, 0, task.instruction)
    assert env.colors[env.target] in sim._instruction
    env.target = 1 - env.target  # the expert follows env.target: it now fetches the distractor
    for kf in task.expert(sim):
        sim.step(kf.action)
    env.target = 1 - env.target
    assert not env._success()


test_renders_on_cpu = pytest.mark.slow(fh.render_test(FAM, VISIBLE, point_cloud=False, record_state=False))

"""The mechanisms2 family (docs/tasks/mechanisms2.md): so far light_bulb_in.

For each task: its expert succeeds and, after each of its keyframes, the predicate of
that phase holds; doing nothing fails; for tasks with a held object, dropping it right
after the lift (or the transfer) fails both the success predicate and that phase's
predicate; a reset renders the task's objects on CPU. The multi-seed runs are marked slow.
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from lexibench.interfaces import KeyframeAction
from lexibench_plugins.maniskill.experts.common import ATOMIC_ACTIONS

#: task id -> module (tasks/<module>.py, experts/<module>.py)
FAMILY = {
    "LightBulbIn-v1": "light_bulb_in",
}
#: what a camera must see, per task: env attribute -> an actor, articulation or list of them
VISIBLE = {
    "LightBulbIn-v1": ("holders", "bulbs", "socket"),
}
#: the phases after which the held object is dropped, per task with a held object
DROP_AFTER = {"LightBulbIn-v1": ("lift", "transfer")}

NAMES = list(FAMILY)


def _task(name):
    return importlib.import_module(f"lexibench_plugins.maniskill.tasks.{FAMILY[name]}").TASK


@pytest.fixture(scope="module")
def sim():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    s = ManiSkillSimulator(cameras=("front",), image_size=32, point_cloud=False, record_state=False)
    yield s
    s.close()


def _spec(name):
    from lexibench_plugins.maniskill.experts.runner import task_spec_for

    return task_spec_for(name)


def _run_expert(sim, name, seed, stop_after=None):
    """Run the expert; returns (success, [(phase, predicate held)], env)."""
    task = _task(name)
    sim.reset(_spec(name), seed, task.instruction)
    env = sim.env
    checks = task.phase_checks(env)
    phases = task.phases_for(env)
    assert len(checks) == len(phases)
    done, success = [], False
    for k, kf in enumerate(task.expert(sim)):
        assert kf.phase == phases[k], (name, seed, k)
        res = sim.step(kf.action)
        done.append((kf.phase, bool(checks[k](env))))
        success = res.success
        if res.success or (stop_after is not None and kf.phase == stop_after):
            break
    return success, done, env


@pytest.mark.parametrize("name", NAMES)
def test_task_is_well_formed(name):
    task = _task(name)
    mod = importlib.import_module(f"lexibench_plugins.maniskill.tasks.{FAMILY[name]}")
    for part in ("Task Description", "Randomizations", "Success Conditions", "Atomic-Action Sequence"):
        assert part in (mod.__doc__ or ""), part
    assert task.sim_task == task.env_id == name
    assert len(task.variations) >= 2 and task.phase_checks is not None
    if not callable(task.phases):
        assert all(p in ATOMIC_ACTIONS for p in task.phases)
        assert len(task.phase_objects) == len(task.phases)


@pytest.mark.parametrize("name", NAMES)
def test_expert_succeeds_and_phase_predicates_hold(sim, name):
    success, done, env = _run_expert(sim, name, 0)
    assert success, (name, done)
    assert all(ok for _, ok in done), (name, done)
    assert [p for p, _ in done] == list(_task(name).phases_for(env))


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_expert_succeeds_on_more_seeds(sim, name):
    for seed in (1, 2):
        success, done, env = _run_expert(sim, name, seed)
        assert success and all(ok for _, ok in done), (name, seed, done)


@pytest.mark.parametrize("name", NAMES)
def test_doing_nothing_fails(sim, name):
    task = _task(name)
    sim.reset(_spec(name), 0, task.instruction)
    assert not _hold(sim, gripper_open=True, n=3)
    assert not sim.env._success()


@pytest.mark.parametrize("name,phase", [(n, p) for n, ps in DROP_AFTER.items() for p in ps])
def test_dropping_the_object_fails(sim, name, phase):
    task = _task(name)
    success, done, env = _run_expert(sim, name, 0, stop_after=phase)
    assert done[-1] == (phase, True), done
    check = task.phase_checks(env)[len(done) - 1]
    # open the gripper where it is, then wait there for the object to land
    assert not _hold(sim, gripper_open=True, n=2)
    assert not env._success()
    assert not check(env), (name, phase)


def test_light_bulb_wrong_bulb_fails(sim):
    """Screwing the other holder's bulb into the socket does not count."""
    name = "LightBulbIn-v1"
    task = _task(name)
    sim.reset(_spec(name), 0, task.instruction)
    env = sim.env
    assert env.colors[env.target] in sim._instruction
    env.target = 1 - env.target  # the expert follows env.target: it now fetches the distractor
    for kf in task.expert(sim):
        sim.step(kf.action)
    env.target = 1 - env.target
    assert not env._success()


def _hold(sim, gripper_open=True, n=3):
    """Hold (about) the current TCP pose ``n`` keyframes with the gripper set; the last success."""
    env = sim.env
    success = None
    for _ in range(n):
        tcp = env.agent.tcp.pose.sp
        success = sim.step(KeyframeAction(position=np.asarray(tcp.p, dtype=np.float64) + [0.0, 0.0, 0.002],
                                          quaternion=np.asarray(tcp.q, dtype=np.float64),
                                          gripper_open=gripper_open, ignore_collisions=True)).success
    return success


def _ids(obj):
    if isinstance(obj, (list, tuple)):
        return [i for o in obj for i in _ids(o)]
    if hasattr(obj, "get_links"):  # an articulation: every link
        return [int(link.per_scene_id[0]) for link in obj.get_links()]
    return [int(obj.per_scene_id[0])]


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_renders_on_cpu(name):
    """One reset with the default cameras: RGB is not blank and the objects are in view."""
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    s = ManiSkillSimulator(point_cloud=False, record_state=False)
    try:
        obs = s.reset(_spec(name), 0, _task(name).instruction)
        rgb, seg = obs.cameras["front"]["rgb"], obs.cameras["front"]["segmentation"]
        assert rgb.std() > 5
        for attr in VISIBLE[name]:
            ids = _ids(getattr(s.env, attr))
            assert np.isin(seg, ids).sum() > 0, (name, attr)
    finally:
        s.close()

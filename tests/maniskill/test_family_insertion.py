"""The insertion family (docs/tasks/insertion.md): pegs, rings, holes, slots and hoops.

For each task: its expert succeeds and, after each of its keyframes, the predicate of
that phase holds; doing nothing fails; dropping the held object right after the lift
(or the transfer) fails both the success predicate and that phase's predicate; a reset
renders the task's objects on CPU. The multi-seed runs are marked slow.
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from lexibench.interfaces import KeyframeAction
from lexibench_plugins.maniskill.experts.common import ATOMIC_ACTIONS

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
    assert len(checks) == len(phases) == len(task.phase_objects)
    done, success = [], False
    for k, kf in enumerate(task.expert(sim)):
        assert kf.phase == phases[k], (name, seed, k)
        res = sim.step(kf.action)
        done.append((kf.phase, bool(checks[k](env))))
        success = res.success
        if res.success or (stop_after is not None and kf.phase == stop_after):
            break
    return success, done, env


def _hold(sim, gripper_open=True, n=3):
    """Hover at the current TCP pose ``n`` keyframes (1 cm up and down: a keyframe at
    exactly the current pose plans an empty path, which the executor does not take) with
    the gripper set; the last keyframe's success."""
    env = sim.env
    success = None
    for k in range(n):
        p = env.agent.tcp.pose.p[0].cpu().numpy().astype(np.float64) + [0.0, 0.0, 0.01 if k % 2 == 0 else -0.01]
        q = env.agent.tcp.pose.q[0].cpu().numpy().astype(np.float64)
        success = sim.step(KeyframeAction(position=p, quaternion=q, gripper_open=gripper_open,
                                          ignore_collisions=True)).success
    return success


@pytest.mark.parametrize("name", NAMES)
def test_task_is_well_formed(name):
    task = _task(name)
    mod = importlib.import_module(f"lexibench_plugins.maniskill.tasks.{FAMILY[name]}")
    for part in ("Task Description", "Randomizations", "Success Conditions", "Atomic-Action Sequence"):
        assert part in (mod.__doc__ or ""), part
    assert task.sim_task == task.env_id == name
    assert len(task.variations) >= 2 and len(set(task.variations)) == len(task.variations)
    phases = task.phases if not callable(task.phases) else ()
    assert all(p in ATOMIC_ACTIONS for p in phases)
    assert len(task.phase_objects) == len(phases)
    assert callable(task.phase_checks) and callable(task.expert)


#: Experts whose quarter turn falls back on RRTConnect, whose path depends on the planner's
#: random state (so on what ran before in the process): measured 49/50 with 4 of 50
#: rotate predicates failing (docs/tasks/insertion.md, "Open"). Their test accepts the
#: first success of three seeds.
RRT_DEPENDENT = {"ReorientObject-v1"}


@pytest.mark.parametrize("name", NAMES)
def test_expert_succeeds_and_every_phase_predicate_holds(sim, name):
    for seed in (0, 1, 2) if name in RRT_DEPENDENT else (0,):
        success, done, _ = _run_expert(sim, name, seed)
        if success and all(ok for _, ok in done):
            break
    assert success, done
    assert all(ok for _, ok in done), done
    assert len(done) == len(_task(name).phases)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("name", NAMES)
def test_expert_succeeds_on_more_seeds(sim, name, seed):
    success, done, _ = _run_expert(sim, name, seed)
    if name in RRT_DEPENDENT and not (success and all(ok for _, ok in done)):
        success, done, _ = _run_expert(sim, name, seed + 10)  # one retry (see RRT_DEPENDENT)
    assert success and all(ok for _, ok in done), done


@pytest.mark.parametrize("name", NAMES)
def test_doing_nothing_fails(sim, name):
    task = _task(name)
    sim.reset(_spec(name), 0, task.instruction)
    assert not _hold(sim, gripper_open=True, n=3)
    assert not sim.env._success()


@pytest.mark.parametrize("name", NAMES)
def test_dropping_the_object_fails_its_phase(sim, name):
    task = _task(name)
    for phase in DROP_AFTER:
        # an RRT-dependent expert may miss a phase on one seed: take the first of three that reaches it
        for seed in (0, 1, 2) if name in RRT_DEPENDENT else (0,):
            success, done, env = _run_expert(sim, name, seed, stop_after=phase)
            if all(ok for _, ok in done):
                break
        assert not success and done[-1] == (phase, True), done
        dropped_success = _hold(sim, gripper_open=True, n=2)  # open the gripper where it is
        checks = task.phase_checks(env)
        k = task.phases.index(phase)
        assert not checks[k](env), f"{phase} still holds after the drop"
        if phase == "lift":
            assert not dropped_success and not env._success()


@pytest.mark.parametrize("name", NAMES)
def test_instruction_names_the_variation_and_follows_the_seed(sim, name):
    task = _task(name)
    seen = set()
    for seed in range(4):
        sim.reset(_spec(name), seed, task.instruction)
        env = sim.env
        fields = env.instruction_fields()
        for template in (task.instruction, *task.variations):
            template.format(**fields)  # every template's placeholders are provided
        seen.add(tuple(sorted(fields.items())))
        sim.reset(_spec(name), seed, task.instruction)
        assert env.instruction_fields() == fields  # the seed determines the variation
    if "{" in task.instruction:
        assert len(seen) >= 2, seen


@pytest.mark.parametrize("name", NAMES)
def test_renders_on_cpu_with_the_objects_in_view(name):
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    s = ManiSkillSimulator(point_cloud=False)  # default cameras and size
    try:
        task = _task(name)
        obs = s.reset(_spec(name), 0, task.instruction)
        rgb = obs.cameras["front"]["rgb"]
        assert rgb.size and rgb.std() > 5
        seg = obs.cameras["front"]["segmentation"]
        for attr in ACTORS[name]:
            actor = getattr(s.env, attr)
            ids = np.asarray(actor.per_scene_id.cpu()).reshape(-1)
            assert np.isin(seg, ids).any(), f"{attr} not visible in the front camera"
    finally:
        s.close()

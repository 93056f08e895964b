"""The "shelves" family (pick and place onto shelves: cupboard, safe): experts succeed and
their phase predicates hold after each keyframe, doing nothing fails, a dropped object
fails the lift/transfer predicate (and, after the lift, success), every task renders."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from lexibench.interfaces import KeyframeAction
from lexibench_plugins.maniskill.experts.common import ATOMIC_ACTIONS
from lexibench_plugins.maniskill.tasks import get_task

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


@pytest.fixture(scope="module")
def sim():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    s = ManiSkillSimulator(cameras=("front",), image_size=32, point_cloud=False)
    yield s
    s.close()


def _reset(sim, name: str, seed: int):
    from lexibench_plugins.maniskill.experts.runner import task_spec_for

    ms = get_task(name)
    sim.reset(task_spec_for(name), seed, ms.instruction)
    return ms, sim.env


def _hold(env, gripper_open: bool, dz: float = 0.01) -> KeyframeAction:
    p = env.agent.tcp.pose.p[0].numpy().astype(np.float64) + np.array([0.0, 0.0, dz])
    q = env.agent.tcp.pose.q[0].numpy().astype(np.float64)
    return KeyframeAction(position=p, quaternion=q, gripper_open=gripper_open, ignore_collisions=True)


def _run_expert(sim, name: str, seed: int):
    ms, env = _reset(sim, name, seed)
    phases = ms.phases_for(env)
    checks = ms.phase_checks(env)
    assert len(checks) == len(phases)
    done, success = [], False
    for i, kf in enumerate(ms.expert(sim)):
        assert kf.phase == phases[i], (i, kf.phase, phases)
        res = sim.step(kf.action)
        assert res.status.value in ("reached", "timed_out"), (i, kf.phase, res.status)
        assert checks[i](env), f"{name} seed {seed}: phase {i} ({kf.phase}) predicate fails after its keyframe"
        done.append(kf.phase)
        success = res.success
    assert success, f"{name} seed {seed}: expert failed after {done}"
    assert tuple(done) == phases


def test_tasks_are_well_formed():
    for name, (module, _, _) in TASKS.items():
        t = get_task(name)
        assert t.env_id == name and t.expert and t.phase_checks and len(t.variations) >= 2
        doc = importlib.import_module(f"lexibench_plugins.maniskill.tasks.{module}").__doc__ or ""
        for part in ("Task Description", "Randomizations", "Success Conditions", "Atomic-Action Sequence"):
            assert part in doc, (module, part)
        assert all(p in ATOMIC_ACTIONS for p in t.phases)
        assert len(t.phase_objects) == len(t.phases)


def test_variations_fill_the_instruction(sim):
    seen = {name: set() for name in NAMES}
    for name in NAMES:
        for seed in range(6):
            ms, env = _reset(sim, name, seed)
            fields = env.instruction_fields()
            assert ms.instruction.format(**fields) != ms.instruction
            seen[name].add(tuple(sorted(fields.items())))
        assert len(seen[name]) >= 2, (name, seen[name])


@pytest.mark.parametrize("name", NAMES)
def test_expert_succeeds_and_phase_predicates_hold(sim, name):
    _run_expert(sim, name, 0)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("name", NAMES)
def test_expert_succeeds_on_more_seeds(sim, name, seed):
    _run_expert(sim, name, seed)


@pytest.mark.parametrize("name", NAMES)
def test_doing_nothing_fails(sim, name):
    ms, env = _reset(sim, name, 0)
    for k in range(3):
        res = sim.step(_hold(env, True, 0.01 if k % 2 == 0 else -0.01))
        assert not res.success
    assert not env._success()


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("after", ["lift", "transfer"])
def test_dropping_the_object_fails(sim, name, after):
    ms, env = _reset(sim, name, 0)
    phases = ms.phases_for(env)
    idx = phases.index(after)
    checks = ms.phase_checks(env)
    obj = HELD[name](env)
    for i, kf in enumerate(ms.expert(sim)):
        sim.step(kf.action)
        if i == idx:
            break
    assert checks[idx](env) and env.agent.is_grasping(obj)[0]
    res = sim.step(_hold(env, True))  # open the gripper where it is: the object drops
    for k in range(2):
        res = sim.step(_hold(env, True, -0.01 if k % 2 == 0 else 0.01))
    assert not checks[idx](env), f"{name}: {after} predicate still holds after the drop"
    if after == "lift":
        assert not res.success and not env._success()


@pytest.fixture(scope="module")
def render_sim():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    s = ManiSkillSimulator(image_size=128, point_cloud=False)  # the default cameras
    yield s
    s.close()


@pytest.mark.parametrize("name", NAMES)
def test_task_renders_its_objects(render_sim, name):
    from lexibench_plugins.maniskill.experts.runner import task_spec_for

    obs = render_sim.reset(task_spec_for(name), 0, get_task(name).instruction)
    env = render_sim.env
    for cam, attrs in TASKS[name][2].items():
        rgb = obs.cameras[cam]["rgb"]
        assert rgb.shape == (128, 128, 3) and rgb.std() > 5
        seg = np.asarray(obs.cameras[cam]["segmentation"]).reshape(128, 128, -1)[..., 0]
        ids = set(np.unique(seg).tolist())
        for attr in attrs:
            actors = getattr(env, attr)
            for actor in actors if isinstance(actors, (list, tuple)) else [actors]:
                assert actor.per_scene_id[0].item() in ids, f"{name}: {attr} not visible in the {cam} camera"

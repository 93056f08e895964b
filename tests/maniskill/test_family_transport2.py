"""The "transport2" family (place_cups): the expert succeeds and its phase predicates
hold after each keyframe, doing nothing fails, a dropped cup fails its lift/transfer
predicate and the success predicate, and the task's objects render in the front camera."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from lexibench.interfaces import KeyframeAction
from lexibench_plugins.maniskill.experts.common import ATOMIC_ACTIONS
from lexibench_plugins.maniskill.tasks import get_task

NAME = "PlaceCups-v1"
#: seed 6: one cup (fast); slow: seed 1 (two cups) and seed 8 (three cups)
FAST_SEED = 6
SLOW_SEEDS = (1, 8)


@pytest.fixture(scope="module")
def sim():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    s = ManiSkillSimulator(cameras=("front",), image_size=32, point_cloud=False)
    yield s
    s.close()


def _reset(sim, seed: int):
    from lexibench_plugins.maniskill.experts.runner import task_spec_for

    ms = get_task(NAME)
    sim.reset(task_spec_for(NAME), seed, ms.instruction)
    return ms, sim.env


def _hold(env, gripper_open: bool, dz: float = 0.01) -> KeyframeAction:
    p = env.agent.tcp.pose.p[0].numpy().astype(np.float64) + np.array([0.0, 0.0, dz])
    q = env.agent.tcp.pose.q[0].numpy().astype(np.float64)
    return KeyframeAction(position=p, quaternion=q, gripper_open=gripper_open, ignore_collisions=True)


def _run_expert(sim, seed: int):
    ms, env = _reset(sim, seed)
    phases = ms.phases_for(env)
    checks = ms.phase_checks(env)
    assert len(checks) == len(phases)
    done, success = [], False
    for i, kf in enumerate(ms.expert(sim)):
        assert kf.phase == phases[i], (i, kf.phase, phases)
        res = sim.step(kf.action)
        assert res.status.value in ("reached", "timed_out"), (i, kf.phase, res.status)
        assert checks[i](env), f"seed {seed}: phase {i} ({kf.phase}) predicate fails after its keyframe"
        done.append(kf.phase)
        success = res.success
        if success:
            break
    assert success, f"seed {seed}: expert failed after {done}"
    assert tuple(done) == phases


def test_task_is_well_formed():
    t = get_task(NAME)
    assert t.env_id == NAME and t.expert and t.phase_checks and len(t.variations) >= 2
    doc = importlib.import_module("lexibench_plugins.maniskill.tasks.place_cups").__doc__ or ""
    for part in ("Task Description", "Randomizations", "Success Conditions", "Atomic-Action Sequence"):
        assert part in doc, part
    longest = t.phases(type("E", (), {"n": 3})())
    assert all(p in ATOMIC_ACTIONS for p in longest) and len(t.phase_objects) == len(longest)


def test_expert_succeeds_and_phase_predicates_hold(sim):
    _run_expert(sim, FAST_SEED)


@pytest.mark.slow
@pytest.mark.parametrize("seed", SLOW_SEEDS)
def test_expert_succeeds_on_more_seeds(sim, seed):
    _run_expert(sim, seed)


def test_doing_nothing_fails(sim):
    ms, env = _reset(sim, FAST_SEED)
    for i in range(3):
        res = sim.step(_hold(env, True, 0.01 * (i % 2)))
    assert not res.success and not env._success()


def test_dropping_the_cup_fails(sim):
    ms, env = _reset(sim, FAST_SEED)
    checks = ms.phase_checks(env)
    for i, kf in enumerate(ms.expert(sim)):
        sim.step(kf.action)
        if kf.phase == "transfer":
            break
    assert checks[3](env)
    res = sim.step(_hold(env, True))
    assert not checks[2](env) and not checks[3](env)
    assert not res.success and not env._success()


def test_task_renders_its_objects():
    from lexibench_plugins.maniskill.experts.runner import task_spec_for
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    s = ManiSkillSimulator(image_size=128, point_cloud=False)  # the default cameras
    try:
        obs = s.reset(task_spec_for(NAME), 0, get_task(NAME).instruction)
        env = s.env
        rgb = obs.cameras["front"]["rgb"]
        assert rgb.shape == (128, 128, 3) and rgb.std() > 5
        seg = np.asarray(obs.cameras["front"]["segmentation"]).reshape(128, 128, -1)[..., 0]
        ids = set(np.unique(seg).tolist())
        for actor in env.cups[:env.n] + [env.holder]:
            assert actor.per_scene_id[0].item() in ids, "not visible in the front camera"
    finally:
        s.close()

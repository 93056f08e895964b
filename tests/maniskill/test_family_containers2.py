"""StackCups-v1 (issue 4, part 2): the expert succeeds and agrees with its phase
predicates, doing nothing fails, dropping the held cup fails its lift and transfer
predicates, and the cups render on CPU."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from lexibench.interfaces import KeyframeAction
from lexibench_plugins.maniskill.experts.common import ATOMIC_ACTIONS
from lexibench_plugins.maniskill.tasks import TASKS, load_all

load_all()

NAME = "StackCups-v1"


def _spec():
    from lexibench_plugins.maniskill.experts.runner import task_spec_for

    return task_spec_for(NAME)


@pytest.fixture(scope="module")
def sim():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    s = ManiSkillSimulator(cameras=("front",), image_size=32, point_cloud=False, record_state=False)
    yield s
    s.close()


def test_task_is_well_formed():
    t = TASKS[NAME]
    mod = importlib.import_module("lexibench_plugins.maniskill.tasks.stack_cups")
    for part in ("Task Description", "Randomizations", "Success Conditions", "Atomic-Action Sequence"):
        assert part in (mod.__doc__ or "")
    assert callable(t.expert) and callable(t.phase_checks) and len(t.variations) >= 2
    assert all(p in ATOMIC_ACTIONS for p in t.phases) and len(t.phases) == len(t.phase_objects)


def _run(sim, seed, stop_after=None):
    t = TASKS[NAME]
    sim.reset(_spec(), seed, t.instruction)
    env = sim.env
    phases = t.phases_for(env)
    checks = t.phase_checks(env)
    assert len(checks) == len(phases)
    held, success = [], False
    for k, kf in enumerate(t.expert(sim)):
        assert kf.phase == phases[k]
        res = sim.step(kf.action)
        held.append(bool(checks[k](env)))
        success = res.success
        if stop_after is not None and k == stop_after:
            break
    return env, phases, checks, held, success


def _check(sim, seed):
    env, phases, _, held, success = _run(sim, seed)
    assert success, f"seed {seed}: expert failed"
    assert len(held) == len(phases) and all(held), list(zip(phases, held))
    for text in (TASKS[NAME].instruction, *TASKS[NAME].variations):
        assert env.colors[0] in text.format(**env.instruction_fields()) or "{color}" not in text


def test_expert_succeeds_and_phases_hold(sim):
    _check(sim, 0)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
def test_expert_succeeds_and_phases_hold_more_seeds(sim, seed):
    _check(sim, seed)


def test_doing_nothing_fails(sim):
    sim.reset(_spec(), 0, TASKS[NAME].instruction)
    env = sim.env
    checks = TASKS[NAME].phase_checks(env)
    tcp = env.agent.tcp.pose.sp
    for k in range(4):
        res = sim.step(KeyframeAction(position=np.asarray(tcp.p, dtype=np.float64) + [0.0, 0.0, 0.01 * (k % 2 == 0)],
                                      quaternion=np.asarray(tcp.q, dtype=np.float64), gripper_open=True))
        assert not res.success
    assert not env._success()
    assert not any(c(env) for c in checks[1:]), [c(env) for c in checks]


def test_dropping_the_cup_fails(sim):
    """Open the gripper right after the first transfer: lift, transfer and success fail."""
    env, phases, checks, held, _ = _run(sim, 0, stop_after=3)
    assert held[3]
    tcp = env.agent.tcp.pose.sp
    sim.step(KeyframeAction(position=np.asarray(tcp.p, dtype=np.float64) + [0.0, 0.0, 0.005],
                            quaternion=np.asarray(tcp.q, dtype=np.float64), gripper_open=True))
    res = sim.step(KeyframeAction(position=np.asarray(tcp.p, dtype=np.float64) + [0.0, 0.0, 0.05],
                                  quaternion=np.asarray(tcp.q, dtype=np.float64), gripper_open=True))
    assert not res.success and not env._success()
    assert not checks[2](env) and not checks[3](env)


def test_task_renders_and_its_cups_are_visible():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    s = ManiSkillSimulator(point_cloud=False, record_state=False)  # default cameras and size
    try:
        obs = s.reset(_spec(), 0, TASKS[NAME].instruction)
        front = obs.cameras["front"]
        assert front["rgb"].shape[-1] == 3 and front["rgb"].max() > 0
        seg = np.asarray(front["segmentation"])
        for cup in s.env.cups:
            assert np.any(seg == int(cup.per_scene_id[0])), f"{cup.name} is not visible in the front camera"
    finally:
        s.close()

"""The "surface" task family (sliding, pushing, dragging, sweeping, wiping; lids on
horizontal hinges): experts succeed and agree with their phase predicates, doing nothing
fails, dropping a held tool fails, and every task renders on CPU."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from lexibench.interfaces import KeyframeAction
from lexibench_plugins.maniskill.experts.common import ATOMIC_ACTIONS
from lexibench_plugins.maniskill.tasks import TASKS, load_all

load_all()

#: sim_task -> (module, names of the env attributes holding its objects)
FAMILY = {
    "SlideBlockToColorTarget-v1": ("slide_block_to_color_target", ["block"]),
    "ReachAndDrag-v1": ("reach_and_drag", ["stick", "cube"]),
    "SweepToDustpanOfSize-v1": ("sweep_to_dustpan_of_size", ["broom", "dirt"]),
    "WipeDesk-v1": ("wipe_desk", ["sponge", "dirt"]),
    "PushBlockToTarget-v1": ("push_block_to_target", ["block", "target"]),
    "CloseBox-v1": ("close_box", ["box"]),
    "CloseLaptopLid-v1": ("close_laptop_lid", ["laptop"]),
}
#: tasks with a held tool: (the phase index after which the tool is dropped, the phases
#: whose predicates must then fail)
DROP = {
    "ReachAndDrag-v1": (3, [2, 3]),  # after the first transfer: lift and transfer fail
    "SweepToDustpanOfSize-v1": (3, [2, 3]),
    "WipeDesk-v1": (2, [2]),  # right after the lift
}
NAMES = list(FAMILY)


def _spec(name):
    from lexibench_plugins.maniskill.experts.runner import task_spec_for

    return task_spec_for(name)


@pytest.fixture(scope="module")
def sim():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    s = ManiSkillSimulator(cameras=("front",), image_size=32, point_cloud=False, record_state=False)
    yield s
    s.close()


@pytest.mark.parametrize("name", NAMES)
def test_task_is_well_formed(name):
    t = TASKS[name]
    mod = importlib.import_module(f"lexibench_plugins.maniskill.tasks.{FAMILY[name][0]}")
    for part in ("Task Description", "Randomizations", "Success Conditions", "Atomic-Action Sequence"):
        assert part in (mod.__doc__ or ""), f"{name}: docstring lacks {part!r}"
    assert t.env_id == name and callable(t.expert) and callable(t.phase_checks)
    assert len(t.variations) >= 2 and len(set(t.variations)) == len(t.variations)


def _run_expert(sim, name, seed, stop_after=None):
    """Run the expert; returns (env, phases, per-keyframe predicate results, success)."""
    t = TASKS[name]
    sim.reset(_spec(name), seed, t.instruction)
    env = sim.env
    phases = t.phases_for(env)
    checks = t.phase_checks(env)
    assert len(checks) == len(phases) == len(t.phase_objects)
    assert all(p in ATOMIC_ACTIONS for p in phases)
    held, success = [], False
    for k, kf in enumerate(t.expert(sim)):
        assert kf.phase == phases[k], (k, kf.phase, phases)
        res = sim.step(kf.action)
        held.append(bool(checks[k](env)))
        success = res.success
        if stop_after is not None and k == stop_after:
            break
    return env, phases, held, success


def _check_expert(sim, name, seed):
    env, phases, held, success = _run_expert(sim, name, seed)
    assert success, f"{name} seed {seed}: expert failed"
    assert len(held) == len(phases), f"{name} seed {seed}: {len(held)} keyframes for {len(phases)} phases"
    assert all(held), f"{name} seed {seed}: phase predicates {list(zip(phases, held))}"
    # the instruction's placeholders are filled from the scene
    for text in (TASKS[name].instruction, *TASKS[name].variations):
        text.format(**env.instruction_fields())


@pytest.mark.parametrize("name", NAMES)
def test_expert_succeeds_and_phases_hold(sim, name):
    _check_expert(sim, name, 0)


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("seed", [1, 2])
def test_expert_succeeds_and_phases_hold_more_seeds(sim, name, seed):
    _check_expert(sim, name, seed)


@pytest.mark.parametrize("name", NAMES)
def test_doing_nothing_fails(sim, name):
    t = TASKS[name]
    sim.reset(_spec(name), 0, t.instruction)
    env = sim.env
    tcp = env.agent.tcp.pose.sp
    # the start pose, alternately raised by 1 cm: the executor cannot plan a zero-length
    # motion (an empty path raises IndexError in KeyframeExecutor._execute)
    for k in range(4):
        res = sim.step(KeyframeAction(position=np.asarray(tcp.p, dtype=np.float64) + [0.0, 0.0, 0.01 * (k % 2 == 0)],
                                      quaternion=np.asarray(tcp.q, dtype=np.float64), gripper_open=True))
        assert not res.success
    assert not env._success()


@pytest.mark.parametrize("name", list(DROP))
def test_dropping_the_tool_fails(sim, name):
    after, failing = DROP[name]
    env, phases, held, _ = _run_expert(sim, name, 0, stop_after=after)
    assert held[after], "the phase before the drop should hold"
    checks = TASKS[name].phase_checks(env)
    tcp = env.agent.tcp.pose.sp
    res = sim.step(KeyframeAction(position=np.asarray(tcp.p, dtype=np.float64) + [0.0, 0.0, 0.005],
                                  quaternion=np.asarray(tcp.q, dtype=np.float64), gripper_open=True))
    res = sim.step(KeyframeAction(position=np.asarray(tcp.p, dtype=np.float64) + [0.0, 0.0, 0.05],
                                  quaternion=np.asarray(tcp.q, dtype=np.float64), gripper_open=True))
    assert not res.success and not env._success()
    for k in failing:
        assert not checks[k](env), f"{name}: phase {k} ({phases[k]}) still holds after the drop"


@pytest.fixture(scope="module")
def render_sim():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    s = ManiSkillSimulator(point_cloud=False, record_state=False)  # default cameras and size
    yield s
    s.close()


def _seg_ids(obj) -> list[int]:
    if isinstance(obj, list):
        return [i for o in obj for i in _seg_ids(o)]
    if hasattr(obj, "get_links"):  # an articulation: its links
        return [int(lk.per_scene_id[0]) for lk in obj.get_links()]
    return [int(obj.per_scene_id[0])]


@pytest.mark.parametrize("name", NAMES)
def test_task_renders_and_its_objects_are_visible(render_sim, name):
    obs = render_sim.reset(_spec(name), 0, TASKS[name].instruction)
    env = render_sim.env
    front = obs.cameras["front"]
    assert front["rgb"].shape[-1] == 3 and front["rgb"].max() > 0
    seg = np.asarray(front["segmentation"])
    for attr in FAMILY[name][1]:
        ids = _seg_ids(getattr(env, attr))
        assert any(np.any(seg == i) for i in ids), f"{name}: {attr} is not visible in the front camera"

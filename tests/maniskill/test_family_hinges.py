"""The "hinges" task family (doors on vertical hinges, a lid flipped open by its tab):
experts succeed and agree with their phase predicates, doing nothing fails, letting go of
the handle / tab before the swing fails, and every task renders on CPU."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from lexibench.interfaces import KeyframeAction
from lexibench_plugins.maniskill.experts.common import ATOMIC_ACTIONS
from lexibench_plugins.maniskill.tasks import TASKS, load_all

load_all()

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


def _spec(name):
    from lexibench_plugins.maniskill.experts.runner import task_spec_for

    return task_spec_for(name)


def _art(env, name):
    return getattr(env, FAMILY[name][1])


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
    assert FAMILY[name][2] in t.phases and all(p in ATOMIC_ACTIONS for p in t.phases)
    assert len(t.phases) == len(t.phase_objects)


def _run_expert(sim, name, seed, stop_after=None):
    """Run the expert; returns (env, phases, per-keyframe predicate results, success)."""
    t = TASKS[name]
    sim.reset(_spec(name), seed, t.instruction)
    env = sim.env
    phases = t.phases_for(env)
    checks = t.phase_checks(env)
    assert len(checks) == len(phases)
    held, success = [], False
    for k, kf in enumerate(t.expert(sim)):
        assert kf.phase == phases[k], (k, kf.phase, phases)
        res = sim.step(kf.action)
        held.append(bool(checks[k](env)))
        success = res.success
        if stop_after is not None and k == stop_after:
            break
    _run_expert.checks = checks  # built at reset (lift predicates read the rest heights then)
    return env, phases, held, success


def _check_expert(sim, name, seed):
    env, phases, held, success = _run_expert(sim, name, seed)
    assert success, f"{name} seed {seed}: expert failed"
    assert len(held) == len(phases), f"{name} seed {seed}: {len(held)} keyframes for {len(phases)} phases"
    assert all(held), f"{name} seed {seed}: phase predicates {list(zip(phases, held))}"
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
    # the start pose, alternately raised by 1 cm (the executor cannot plan a zero-length motion)
    for k in range(4):
        res = sim.step(KeyframeAction(position=np.asarray(tcp.p, dtype=np.float64) + [0.0, 0.0, 0.01 * (k % 2 == 0)],
                                      quaternion=np.asarray(tcp.q, dtype=np.float64), gripper_open=True))
        assert not res.success
    assert not env._success()
    # and every phase predicate past the first approach is false at the start
    checks = t.phase_checks(env)
    assert not any(c(env) for c in checks[1:]), [c(env) for c in checks]


@pytest.mark.parametrize("name", list(GRASPED))
def test_letting_go_before_the_swing_fails(sim, name):
    """Release the handle / tab right after the grasp, then make the expert's swing with
    the gripper open: the part does not follow, and the grasp and swing predicates fail."""
    g = GRASPED[name]
    t = TASKS[name]
    sim.reset(_spec(name), 0, t.instruction)
    env = sim.env
    checks = t.phase_checks(env)
    it = t.expert(sim)
    for k in range(g + 1):
        sim.step(next(it).action)
    assert checks[g](env), "the grasp should hold before the release"
    tcp = env.agent.tcp.pose.sp
    # open in place, then back off 3 cm up: the fingers are clear of the handle / tab
    sim.step(KeyframeAction(position=np.asarray(tcp.p, dtype=np.float64) + [0.0, 0.0, 0.002],
                            quaternion=np.asarray(tcp.q, dtype=np.float64), gripper_open=True))
    sim.step(KeyframeAction(position=np.asarray(tcp.p, dtype=np.float64) + [0.0, 0.0, 0.04],
                            quaternion=np.asarray(tcp.q, dtype=np.float64), gripper_open=True))
    assert not checks[g](env)
    swing = next(it).action
    swing.gripper_open = True
    res = sim.step(swing)
    assert not res.success and not env._success()
    assert not checks[-1](env)


@pytest.fixture(scope="module")
def render_sim():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    s = ManiSkillSimulator(point_cloud=False, record_state=False)  # default cameras and size
    yield s
    s.close()


@pytest.mark.parametrize("name", NAMES)
def test_task_renders_and_its_parts_are_visible(render_sim, name):
    obs = render_sim.reset(_spec(name), 0, TASKS[name].instruction)
    env = render_sim.env
    front = obs.cameras["front"]
    assert front["rgb"].shape[-1] == 3 and front["rgb"].max() > 0
    seg = np.asarray(front["segmentation"])
    art = _art(env, name)
    moving = [lk for lk in art.get_links() if lk.name in ("door", "lid")]
    assert moving, f"{name}: no door / lid link"
    for lk in moving:
        assert np.any(seg == int(lk.per_scene_id[0])), f"{name}: its {lk.name} is not visible in the front camera"


# ---------------------------------------------------------------------------------------
# Phase predicates of the wrapped ManiSkill built-ins (plugins/maniskill/tasks/parts_builtins.py),
# written with this family (issue 4, part 3): the same agreement checks as above.
BUILTINS = ["PickCube-v1", "StackCube-v1", "PushCube-v1", "PullCube-v1", "PlaceSphere-v1", "LiftPegUpright-v1",
            "PokeCube-v1", "StackPyramid-v1"]


def test_builtins_have_phase_checks():
    for name in BUILTINS:
        assert callable(TASKS[name].phase_checks), name


def _check_builtin(sim, name, seed):
    env, phases, held, success = _run_expert(sim, name, seed)
    assert success, f"{name} seed {seed}: expert failed"
    assert len(held) == len(phases) and all(held), f"{name} seed {seed}: {list(zip(phases, held))}"


def test_builtin_expert_agrees_with_its_phase_checks(sim):
    _check_builtin(sim, "PickCube-v1", 0)


@pytest.mark.slow
@pytest.mark.parametrize("name", BUILTINS[1:])
def test_builtin_expert_agrees_with_its_phase_checks_slow(sim, name):
    _check_builtin(sim, name, 0)


@pytest.mark.parametrize("name", BUILTINS)
def test_builtin_phase_checks_fail_at_the_start(sim, name):
    """Right after reset nothing is grasped, lifted, moved or placed: every predicate
    past the first approach is false."""
    t = TASKS[name]
    sim.reset(_spec(name), 0, t.instruction)
    env = sim.env
    checks = t.phase_checks(env)
    assert len(checks) == len(t.phases_for(env))
    # one small motion first: right after a reset, ManiSkill's contact forces (which
    # is_grasping reads) can still be those of the previous episode's last step
    tcp = env.agent.tcp.pose.sp
    sim.step(KeyframeAction(position=np.asarray(tcp.p, dtype=np.float64) + [0.0, 0.0, 0.01],
                            quaternion=np.asarray(tcp.q, dtype=np.float64), gripper_open=True))
    assert not any(c(env) for c in checks[1:]), [c(env) for c in checks]


def test_builtin_dropping_the_cube_fails_lift_and_transfer(sim):
    """PickCube: open the gripper right after the lift: lift and transfer predicates fail."""
    name = "PickCube-v1"
    env, phases, held, _ = _run_expert(sim, name, 0, stop_after=2)
    checks = _run_expert.checks
    assert checks[2](env)
    tcp = env.agent.tcp.pose.sp
    sim.step(KeyframeAction(position=np.asarray(tcp.p, dtype=np.float64) + [0.0, 0.0, 0.01],
                            quaternion=np.asarray(tcp.q, dtype=np.float64), gripper_open=True))
    assert not checks[2](env) and not checks[3](env)

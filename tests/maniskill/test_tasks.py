"""The ManiSkill task library: every task is well formed, builds, and is refused clearly
when it cannot run here."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from lexibench_plugins.maniskill.atomic_actions import ATOMIC_ACTIONS
from lexibench_plugins.maniskill.tasks import TASKS, load_all

RUNNABLE = ["PickCube-v1", "StackCube-v1", "PushCube-v1", "PullCube-v1", "LiftPegUpright-v1", "PullCubeTool-v1",
            "PlaceSphere-v1", "StackPyramid-v1", "PokeCube-v1"]
#: registered but refused: expert below the 90% bar, no keyframe expert, or assets needed
REFUSED = ["RollBall-v1", "PlugCharger-v1", "PegInsertionSide-v1", "OpenCabinetDrawer-v1", "TurnFaucet-v1",
           "PickSingleYCB-v1", "PickClutterYCB-v1", "AssemblingKits-v1"]
#: The modules of the wrapped ManiSkill built-ins (other modules hold lexibench's own tasks).
MODULES = ["pick_cube", "stack_cube", "push_cube", "lift_peg_upright", "pull_cube_tool", "place_sphere",
           "stack_pyramid", "poke_cube", "peg_insertion_side", "plug_charger", "roll_ball", "needs_assets"]

load_all()


def test_the_library_holds_the_expected_tasks():
    for name in RUNNABLE:
        assert TASKS[name].unavailable is None, name
    for name in REFUSED:
        assert TASKS[name].unavailable, name


@pytest.mark.parametrize("name", RUNNABLE + REFUSED)
def test_task_is_well_formed(name):
    t = TASKS[name]
    assert t.sim_task == name and t.env_id and t.instruction
    assert len(t.variations) >= 1 and len(set(t.variations)) == len(t.variations)
    assert t.phases and all(p in ATOMIC_ACTIONS for p in t.phases)
    if t.unavailable is None:
        assert callable(t.expert) and len(t.variations) >= 2
    else:
        assert len(t.unavailable) > 20  # a reason a reader can act on


def test_atomic_actions_are_the_papers_18():
    assert len(ATOMIC_ACTIONS) == 18 == len(set(ATOMIC_ACTIONS))


def test_task_modules_document_the_four_parts():
    for name in MODULES:
        doc = importlib.import_module(f"lexibench_plugins.maniskill.tasks.{name}").__doc__ or ""
        for part in ("Task Description", "Randomizations", "Success Conditions", "Atomic-Action Sequence"):
            assert part in doc, f"{name}: docstring lacks {part!r}"


def test_env_ids_are_registered_with_maniskill():
    import mani_skill.envs  # noqa: F401
    from mani_skill.utils.registration import REGISTERED_ENVS

    for name in RUNNABLE + REFUSED:
        assert TASKS[name].env_id in REGISTERED_ENVS, name


@pytest.mark.parametrize("name", REFUSED)
def test_simulator_refuses_unavailable_tasks(name):
    from lexibench.errors import LexibenchError
    from lexibench.interfaces import TaskSpec
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    sim = ManiSkillSimulator()
    with pytest.raises(LexibenchError, match="unavailable"):
        sim.validate_task(TaskSpec(name=name, sim_task=name, split="seen"))


@pytest.fixture(scope="module")
def sim():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    s = ManiSkillSimulator(cameras=("front",), image_size=128, point_cloud=False)
    yield s
    s.close()


def _visible_pixels(sim, obs, actor) -> int:
    seg = obs.cameras["front"]["segmentation"]
    return int(np.sum(seg == actor.per_scene_id[0].item()))


def test_pick_cube_goal_is_visible(sim):
    """PickCube-v1's goal sphere is hidden from cameras; LexiPickCube-v1 shows it."""
    from lexibench_plugins.maniskill.experts.runner import task_spec_for

    # seed 1's goal is in the front camera's view (on some seeds the arm's start pose
    # occludes it from one camera; the other views then see it)
    obs = sim.reset(task_spec_for("PickCube-v1"), 1, "")
    env = sim.env
    from lexibench_plugins.maniskill.tasks.pick_cube import LexiPickCubeEnv

    assert isinstance(env, LexiPickCubeEnv)
    assert env.goal_site not in env._hidden_objects
    assert _visible_pixels(sim, obs, env.goal_site) > 0
    # the marker has no collision shape: it cannot push the cube or block the planner
    import sapien.physx as physx

    comp = env.goal_site._objs[0].find_component_by_type(physx.PhysxRigidBaseComponent)
    assert comp is None or not comp.get_collision_shapes()


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in RUNNABLE if n != "PickCube-v1"])
def test_each_runnable_task_builds_and_observes(sim, name):
    from lexibench_plugins.maniskill.experts.runner import task_spec_for

    obs = sim.reset(task_spec_for(name), 0, "")
    assert obs.cameras["front"]["rgb"].shape == (128, 128, 3)


@pytest.mark.parametrize("name", RUNNABLE)
def test_phase_objects_parallel_phases(name):
    t = TASKS[name]
    assert len(t.phase_objects) == len(t.phases) and all(t.phase_objects)

"""Scripted experts: they succeed through the real keyframe executor, emit phases from
the 18-type standard, and run as the ``expert`` backbone in the harness's episode loop."""

from __future__ import annotations

import numpy as np
import pytest

from lexibench.errors import LexibenchError
from lexibench.interfaces import EpisodeContext, KeyframeAction, Observation
from lexibench_plugins.maniskill.atomic_actions import ATOMIC_ACTIONS
from lexibench_plugins.maniskill.experts.common import keyframe
from lexibench_plugins.maniskill.tasks import TASKS, load_all

load_all()
#: the wrapped ManiSkill built-ins this module covers (other modules hold lexibench's own)
BUILTINS = ["PickCube-v1", "StackCube-v1", "PushCube-v1", "PullCube-v1", "LiftPegUpright-v1", "PullCubeTool-v1",
            "PlaceSphere-v1", "StackPyramid-v1", "PokeCube-v1"]


def test_keyframe_refuses_unknown_phases():
    import sapien

    with pytest.raises(ValueError, match="atomic-action"):
        keyframe(sapien.Pose(), True, "reach")
    kf = keyframe(sapien.Pose([0.1, 0, 0.2]), False, "grasp", "cube", ignore_collisions=True)
    assert kf.phase == "grasp" and kf.action.info == {"phase": "grasp", "object": "cube"}
    assert kf.action.ignore_collisions and not kf.action.gripper_open


@pytest.fixture(scope="module")
def sim():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    s = ManiSkillSimulator(cameras=("front",), image_size=64, point_cloud=False)
    yield s
    s.close()


def _run(sim, name, seed):
    from lexibench_plugins.maniskill.experts.runner import run_expert_episode, task_spec_for

    ep = run_expert_episode(sim, task_spec_for(name), seed)
    assert ep.error is None, ep.error
    assert ep.success, (name, seed, ep.statuses, [kf.phase for kf in ep.keyframes])
    phases = [kf.phase for kf in ep.keyframes]
    assert all(p in ATOMIC_ACTIONS for p in phases)
    assert all(kf.object for kf in ep.keyframes)
    # the declared sequence, except that closed-loop refinements repeat pose-adjust a
    # variable number of times and a retry (PullCubeTool) appends phases after it
    got, declared = _collapse(phases), _collapse(list(TASKS[name].phases))
    n = min(len(got), len(declared))
    assert got[:n] == declared[:n]
    return ep


def _collapse(seq):
    """``seq`` with runs of pose-adjust collapsed to one."""
    out = []
    for p in seq:
        if not (p == "pose-adjust" and out and out[-1] == p):
            out.append(p)
    return out


def test_pick_cube_expert_succeeds(sim):
    ep = _run(sim, "PickCube-v1", 0)
    assert [kf.phase for kf in ep.keyframes] == ["approach", "grasp", "lift", "transfer"]
    # every keyframe executed within the executor's tolerance, dense state recorded
    assert ep.statuses == ["reached"] * 4
    assert all(r.trajectory is not None and len(r.trajectory["joint_positions"]) == r.sim_steps for r in ep.results)


@pytest.mark.slow
@pytest.mark.parametrize("name", BUILTINS)
@pytest.mark.parametrize("seed", [1, 2])
def test_expert_succeeds(sim, name, seed):
    _run(sim, name, seed)


def test_expert_backbone_in_the_harness_episode_loop(sim):
    from lexibench.plugins import get_registry
    from lexibench.protocol import EpisodeKey
    from lexibench.runner import run_episode
    from lexibench_plugins.maniskill.experts.runner import task_spec_for

    policy = get_registry().build("backbone", "expert")
    assert policy.privileged
    task = task_spec_for("PushCube-v1", max_keyframes=10)
    record = run_episode(sim, policy, task, EpisodeKey(task.name, 0, 0), env_seed=5, arm="expert")
    assert record["success"], record
    assert [s["info"]["phase"] for s in record["steps"]] == ["approach", "approach", "push"]


def test_expert_policy_repeats_its_last_action_and_needs_the_simulator(sim):
    from lexibench_plugins.maniskill.experts.policy import ExpertPolicy
    from lexibench_plugins.maniskill.experts.runner import task_spec_for

    task = task_spec_for("PullCube-v1")
    policy = ExpertPolicy()
    with pytest.raises(LexibenchError, match="privileged"):
        policy.reset(EpisodeContext(task=task, instruction="", env_seed=0, episode_key="k", max_keyframes=5))
    obs = sim.reset(task, 0, "")
    policy.reset(EpisodeContext(task=task, instruction="", env_seed=0, episode_key="k", max_keyframes=5,
                                simulator=sim))
    actions = []
    for _ in range(4):
        a = policy.act(obs)
        actions.append(a)
        obs = sim.step(a).observation
    assert isinstance(actions[-1], KeyframeAction)
    assert actions[-1].info["expert_done"] is True
    assert np.allclose(actions[-1].position, actions[-2].position)
    assert isinstance(obs, Observation)

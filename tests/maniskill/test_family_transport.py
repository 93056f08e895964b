"""The "transport" family (pick, carry, place, stack): experts succeed and their phase
predicates hold after each keyframe, doing nothing fails, a dropped object fails the
phase it belongs to and the success predicate, and every task renders its objects."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from lexibench.interfaces import KeyframeAction
from lexibench_plugins.maniskill.experts.common import ATOMIC_ACTIONS
from lexibench_plugins.maniskill.tasks import get_task

#: sim_task -> (module, split, the env attributes of the objects the cameras must see)
TASKS = {
    "PickUpCup-v1": ("pick_up_cup", "unseen", ("cup", "distractor")),
    "StackBlocks-v1": ("stack_blocks", "seen", ("platform", "blocks", "distractors")),
    "PhoneOnBase-v1": ("phone_on_base", "unseen", ("phone", "base")),
    "PutKnifeOnChoppingBoard-v1": ("put_knife_on_chopping_board", "unseen", ("knife", "holder", "board")),
    "MeatOffGrill-v1": ("meat_off_grill", "seen", ("grill", "chicken", "steak", "plate")),
    "PickAndLift-v1": ("pick_and_lift", "extra", ("block", "distractors", "goal")),
    "HangMugOnRack-v1": ("hang_mug_on_rack", "extra", ("mug", "rack")),
}
NAMES = list(TASKS)
#: The seed of the fast expert test per task (0 unless said): StackBlocks' seed 0 asks for
#: a 4-block tower, which toppled in 2 of 5 runs of that seed (the planner's paths vary
#: from run to run) although 50/50 CLI episodes succeeded; seed 2 (2 blocks) is fast and
#: stable, the slow test covers 3- and 4-block towers.
FAST_SEED = {"StackBlocks-v1": 2}
SLOW_SEEDS = {"StackBlocks-v1": (1, 4)}
#: The held object of each task (for the drop test), read from the env after reset.
HELD = {
    "PickUpCup-v1": lambda env: env.cup,
    "StackBlocks-v1": lambda env: env.blocks[_first_block(env)],
    "PhoneOnBase-v1": lambda env: env.phone,
    "PutKnifeOnChoppingBoard-v1": lambda env: env.knife,
    "MeatOffGrill-v1": lambda env: env.target(),
    "PickAndLift-v1": lambda env: env.block,
    "HangMugOnRack-v1": lambda env: env.mug,
}


def _first_block(env) -> int:
    from lexibench_plugins.maniskill.experts.stack_blocks import stack_order

    return int(stack_order(env)[0])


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


def _hold(sim, env, gripper_open: bool, dz: float = 0.01) -> KeyframeAction:
    """A keyframe ``dz`` above the current TCP pose with the given gripper command (a
    keyframe at exactly the current pose makes the executor's path empty: IndexError in
    execution.py, reported to the lead)."""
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
        if success:
            break
    assert success, f"{name} seed {seed}: expert failed after {done}"
    assert tuple(done) == phases


def test_tasks_are_well_formed():
    for name, (module, _, _) in TASKS.items():
        t = get_task(name)
        assert t.env_id == name and t.expert and t.phase_checks and len(t.variations) >= 2
        assert len(t.phase_objects) >= 1
        doc = importlib.import_module(f"lexibench_plugins.maniskill.tasks.{module}").__doc__ or ""
        for part in ("Task Description", "Randomizations", "Success Conditions", "Atomic-Action Sequence"):
            assert part in doc, (module, part)
        if not callable(t.phases):
            assert all(p in ATOMIC_ACTIONS for p in t.phases)
            assert len(t.phase_objects) == len(t.phases)


def test_unseen_tasks_use_only_actions_of_seen_tasks(sim):
    seen: set[str] = set()
    unseen: dict[str, set[str]] = {}
    for name, (_, split, _) in TASKS.items():
        ms, env = _reset(sim, name, 0)
        phases = set(ms.phases_for(env))
        assert phases <= set(ATOMIC_ACTIONS)
        if split == "seen":
            seen.update(phases)
        elif split == "unseen":
            unseen[name] = phases
    for name, phases in unseen.items():
        assert phases <= seen, (name, phases - seen)


@pytest.mark.parametrize("name", NAMES)
def test_expert_succeeds_and_phase_predicates_hold(sim, name):
    _run_expert(sim, name, FAST_SEED.get(name, 0))


@pytest.mark.slow
@pytest.mark.parametrize("k", [0, 1])
@pytest.mark.parametrize("name", NAMES)
def test_expert_succeeds_on_more_seeds(sim, name, k):
    _run_expert(sim, name, SLOW_SEEDS.get(name, (1, 2))[k])


def test_the_hung_mug_stays_on_the_peg(sim):
    """The hang is judged right after the release: the mug must still hang a moment later."""
    ms, env = _reset(sim, "HangMugOnRack-v1", 0)
    for kf in ms.expert(sim):
        sim.step(kf.action)
    assert env.hung()
    for k in range(2):  # the open hand backs off along the peg; the mug keeps hanging
        p = env.agent.tcp.pose.p[0].numpy().astype(np.float64) + np.array([0.03, 0.0, 0.0])
        q = env.agent.tcp.pose.q[0].numpy().astype(np.float64)
        sim.step(KeyframeAction(position=p, quaternion=q, gripper_open=True, ignore_collisions=True))
    assert env.hung()


@pytest.mark.parametrize("name", NAMES)
def test_doing_nothing_fails(sim, name):
    ms, env = _reset(sim, name, 0)
    for k in range(3):
        res = sim.step(_hold(sim, env, True, 0.01 if k % 2 == 0 else -0.01))
        assert not res.success
    assert not env._success()


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("after", ["lift", "transfer"])
def test_dropping_the_object_fails(sim, name, after):
    ms, env = _reset(sim, name, 0)
    phases = ms.phases_for(env)
    if after not in phases:
        pytest.skip(f"{name} has no {after} phase")
    idx = phases.index(after)
    checks = ms.phase_checks(env)
    obj = HELD[name](env)
    for i, kf in enumerate(ms.expert(sim)):
        sim.step(kf.action)
        if i == idx:
            break
    assert checks[idx](env) and env.agent.is_grasping(obj)[0]
    res = sim.step(_hold(sim, env, True))  # open the gripper where it is: the object drops
    for k in range(2):  # let it land
        res = sim.step(_hold(sim, env, True, -0.01 if k % 2 == 0 else 0.01))
    assert not checks[idx](env), f"{name}: {after} predicate still holds after the drop"
    if after == "lift":
        assert not res.success and not env._success()
    # after the transfer the object hangs a few centimetres over its target, so a drop
    # there may legitimately land it on the target (a phone falling into its cradle):
    # only the transfer predicate is required to fail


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
    rgb = obs.cameras["front"]["rgb"]
    assert rgb.shape == (128, 128, 3) and rgb.std() > 5
    seg = np.asarray(obs.cameras["front"]["segmentation"]).reshape(128, 128, -1)[..., 0]
    ids = set(np.unique(seg).tolist())
    for attr in TASKS[name][2]:
        actors = getattr(env, attr)
        for actor in actors if isinstance(actors, (list, tuple)) else [actors]:
            assert actor.per_scene_id[0].item() in ids, f"{name}: {attr} not visible in the front camera"

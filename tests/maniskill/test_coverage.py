"""Every suite task's objects and targets lie where the point cloud can hold them, at reset."""

from __future__ import annotations

import pytest

from lexibench.suite import find_suites, resolve_suite

#: The least share of an object's surface that must be in the crop and in view. Cabinet and
#: drawer bodies measure 0.84: their backs reach past the crop (x = 0.371 m) and below the
#: front camera's view, inside the cabinet where no camera sees them anyway.
MIN_COVERAGE = 0.8
#: Cabinet bodies and their drawers, over the protocol's scenes: the drawer is 95-100% inside
#: the crop, but its back half reaches into the cabinet past the front camera's view (x >
#: 0.29 m), and the cabinet's back past the crop; at worst 0.70 (body) and 0.77 (drawer0) of
#: their surface is both in the crop and in view (open_drawer, close_drawer,
#: put_item_in_drawer). The drawer fronts and handles, what a policy acts on, are in view.
MIN_CONTAINER_COVERAGE = 0.65
CONTAINER_PARTS = ("body", "drawer")
SEEDS = (0, 1)
#: The slow test's scenes: besides env seeds 0 and 1, the env seeds a run derives for
#: seeds 0-2, episode 0 (the protocol's real scenes) of the first suite holding the task.
PROTOCOL_EPISODES = [(s, 0) for s in range(3)]


def _tasks(suites, with_suite: bool = False):
    seen, out = set(), []
    for name in suites:
        for task in resolve_suite(name).tasks:
            if task.sim_task not in seen:
                seen.add(task.sim_task)
                out.append((name, task) if with_suite else task)
    return out


@pytest.fixture(scope="module")
def sim():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    # the frustum test needs only the cameras' calibration, which the image size does not change
    s = ManiSkillSimulator(image_size=32, point_cloud=False, record_state=False)
    yield s
    s.close()


def _worst(sim, tasks, protocol: bool = False):
    from lexibench.protocol import derive_env_seed
    from lexibench_plugins.maniskill.coverage import object_coverage

    worst: dict[str, float] = {}
    for item in tasks:
        suite, task = item if protocol else (None, item)
        seeds = list(SEEDS)
        if protocol:
            seeds += [derive_env_seed(suite, task.name, s, e) for s, e in PROTOCOL_EPISODES]
        for seed in seeds:
            sim.reset(task, seed, "")
            cover = object_coverage(sim)
            assert cover, f"{task.name}: no object found in the scene"
            for obj, share in cover.items():
                key = f"{task.name}/{obj}"
                worst[key] = min(worst.get(key, 1.0), share)
    def floor(key: str) -> float:
        task, obj = key.split("/", 1)
        return MIN_CONTAINER_COVERAGE if "drawer" in task and obj.startswith(CONTAINER_PARTS) else MIN_COVERAGE

    return {k: round(v, 2) for k, v in worst.items() if v < floor(k)}


def _report(bad: dict[str, float]) -> str:
    return "objects short of the point cloud (share in the crop and in view):\n" + "\n".join(
        f"  {k}: {v}" for k, v in sorted(bad.items()))


def test_smoke_suite_objects_are_in_view_and_in_the_crop(sim):
    bad = _worst(sim, _tasks(["smoke"]))
    assert not bad, _report(bad)


@pytest.mark.slow
def test_every_suite_task_objects_are_in_view_and_in_the_crop(sim):
    bad = _worst(sim, _tasks(sorted(find_suites()), with_suite=True), protocol=True)
    assert not bad, _report(bad)


def test_coverage_sees_an_object_outside_the_crop(sim):
    """The measure can fail: a crop that stops short of the cube leaves it uncovered."""
    import numpy as np

    from lexibench_plugins.maniskill.coverage import object_coverage

    task = next(t for t in resolve_suite("smoke").tasks if t.name == "pick_cube")
    sim.reset(task, 0, "")
    full = object_coverage(sim)
    saved = sim.workspace_bounds
    try:
        sim.workspace_bounds = np.array([[-0.35, -0.45, 0.1], [0.35, 0.45, 0.6]], dtype=np.float32)
        cut = object_coverage(sim)
    finally:
        sim.workspace_bounds = saved
    cube = next(k for k in full if "cube" in k)
    assert full[cube] > 0.99 and cut[cube] == 0.0

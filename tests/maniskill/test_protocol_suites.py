"""The protocol suites against the task library: every task exists, runs offline, and the
unseen tasks are composed of atomic actions that also occur in seen tasks (the paper's premise)."""

import pytest

from lexibench.suite import resolve_suite
from lexibench_plugins.maniskill.atomic_actions import ATOMIC_ACTIONS
from lexibench_plugins.maniskill.tasks import TASKS, load_all


@pytest.fixture(scope="module")
def library():
    load_all()
    return TASKS


def _phases(ms_task, seeds=range(40)):
    """Every atomic action the task's expert uses; variation-dependent phases over a few seeds."""
    if not callable(ms_task.phases):
        return set(ms_task.phases)
    import gymnasium as gym

    env = gym.make(ms_task.env_id, obs_mode="none", sim_backend="cpu", control_mode="pd_joint_pos",
                   render_mode=None, **ms_task.make_kwargs).unwrapped
    try:
        out = set()
        for seed in seeds:
            env.reset(seed=seed)
            out |= set(ms_task.phases_for(env))
        return out
    finally:
        env.close()


@pytest.mark.parametrize("suite", ["rlbench26", "seen", "unseen", "smoke"])
def test_every_suite_task_is_in_the_library_and_runs_offline(library, suite):
    for t in resolve_suite(suite).tasks:
        assert t.sim_task in library, f"{suite}: {t.name} -> {t.sim_task} is not in the task library"
        ms = library[t.sim_task]
        assert ms.unavailable is None, f"{t.sim_task}: {ms.unavailable}"
        assert ms.expert is not None, t.sim_task
        if suite != "smoke":  # the protocol tasks also carry the phase predicates the probe needs
            assert ms.phase_checks is not None, t.sim_task


def test_the_protocol_split_is_the_papers():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "scripts" / "make_suites.py"
    spec = importlib.util.spec_from_file_location("make_suites", path)
    make_suites = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make_suites)
    assert len(make_suites.SEEN) == 18 and len(make_suites.UNSEEN) == 8
    split = {n: "seen" for n, _, _ in make_suites.SEEN} | {n: "unseen" for n, _, _ in make_suites.UNSEEN}
    s = resolve_suite("rlbench26")
    assert all(split[t.name] == t.split for t in s.tasks)  # tasks not built yet are listed, commented, in the file
    assert (s.seeds, s.episodes) == ((0, 1, 2), 25) and all(t.max_keyframes == 25 for t in s.tasks)
    assert {t.name for t in resolve_suite("seen").tasks} | {t.name for t in resolve_suite("unseen").tasks} == \
        {t.name for t in s.tasks}


@pytest.mark.slow
def test_unseen_tasks_use_only_atomic_actions_seen_tasks_use(library):
    s = resolve_suite("rlbench26")
    seen_actions = set().union(*(_phases(library[t.sim_task]) for t in s.tasks if t.split == "seen"))
    assert seen_actions <= set(ATOMIC_ACTIONS)
    for t in s.tasks:
        if t.split == "unseen":
            actions = _phases(library[t.sim_task])
            assert actions, t.name
            assert actions <= seen_actions, f"{t.name} uses {sorted(actions - seen_actions)}, which no seen task does"

"""The protocol suites against the task library: every task exists, runs offline, and the
unseen tasks are composed of atomic actions that also occur in seen tasks (the paper's premise)."""

import pytest

from lexibench.suite import resolve_suite
from lexibench_plugins.maniskill.experts.common import ATOMIC_ACTIONS
from lexibench_plugins.maniskill.tasks import TASKS, load_all


@pytest.fixture(scope="module")
def library():
    load_all()
    return TASKS


def _phases(ms_task):
    # phases may depend on the variation; a callable is asked with no env for its full vocabulary
    phases = ms_task.phases
    return set(phases) if not callable(phases) else set(getattr(ms_task, "phase_vocabulary", ()) or ())


@pytest.mark.parametrize("suite", ["rlbench26", "seen", "unseen", "smoke"])
def test_every_suite_task_is_in_the_library_and_runs_offline(library, suite):
    for t in resolve_suite(suite).tasks:
        assert t.sim_task in library, f"{suite}: {t.name} -> {t.sim_task} is not in the task library"
        ms = library[t.sim_task]
        assert ms.unavailable is None, f"{t.sim_task}: {ms.unavailable}"
        assert ms.expert is not None and ms.phase_checks is not None, t.sim_task


def test_the_protocol_split_is_the_papers():
    s = resolve_suite("rlbench26")
    assert sum(t.split == "seen" for t in s.tasks) == 18 and sum(t.split == "unseen" for t in s.tasks) == 8
    assert (s.seeds, s.episodes) == ((0, 1, 2), 25) and all(t.max_keyframes == 25 for t in s.tasks)
    assert {t.name for t in resolve_suite("seen").tasks} | {t.name for t in resolve_suite("unseen").tasks} == \
        {t.name for t in s.tasks}


def test_unseen_tasks_use_only_atomic_actions_seen_tasks_use(library):
    s = resolve_suite("rlbench26")
    seen_actions = set().union(*(_phases(library[t.sim_task]) for t in s.tasks if t.split == "seen"))
    assert seen_actions <= set(ATOMIC_ACTIONS)
    for t in s.tasks:
        if t.split == "unseen":
            actions = _phases(library[t.sim_task])
            assert actions, t.name
            assert actions <= seen_actions, f"{t.name} uses {sorted(actions - seen_actions)}, which no seen task does"

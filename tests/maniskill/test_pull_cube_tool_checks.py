"""PullCubeTool's phase predicates (plugins/maniskill/tasks/pull_cube_tool.py): keyed by
the phase's (label, object), so that keyframe ``k`` of an episode is judged by
``checks[k]`` however many times the expert retried the hook-and-pull."""

from __future__ import annotations


from tests.maniskill import family_helpers as fh

NAME = "PullCubeTool-v1"

sim = fh.sim_fixture(**fh.SMALL_FRONT, record_state=False)


def _module():
    from lexibench_plugins.maniskill.tasks import pull_cube_tool

    return pull_cube_tool


def test_indexing_past_the_declared_phases_gives_the_retry_phases():
    m = _module()
    by_key = {k: (lambda env, k=k: k) for k in set(m.PHASES) | set(m.RETRY_PHASES)}
    checks = m.LabelKeyedChecks(by_key, m.PHASES, m.RETRY_PHASES)
    assert len(checks) == len(m.PHASES) == len(m.TASK.phases) and len(list(checks)) == 6
    assert [c(None) for c in checks] == list(m.PHASES)
    # two retries: lift, transfer, approach (cube), pull (cube), twice
    assert [checks[k](None) for k in range(6, 14)] == list(m.RETRY_PHASES) * 2
    assert [checks.key_at(k) for k in range(14)] == list(m.PHASES) + list(m.RETRY_PHASES) * 2
    assert checks[-1](None) == ("pull", "cube") and checks.for_phase("approach", "tool")(None) == ("approach", "tool")
    assert tuple(zip(m.TASK.phases, m.TASK.phase_objects)) == m.PHASES


def _run(sim, seed):
    """The expert on ``seed``; per keyframe (label, object, its predicate held after it),
    and whether the episode succeeded."""
    task = _module().TASK
    env = fh.reset(sim, NAME, seed, task.instruction)
    checks = task.phase_checks(env)
    assert len(checks) == len(task.phases_for(env))
    done = []
    for k, kf in enumerate(task.expert(sim)):
        assert checks.key_at(k) == (kf.phase, kf.object), (k, kf.phase, kf.object)
        sim.step(kf.action)
        done.append((kf.phase, kf.object, bool(checks[k](env))))
    return done, bool(env.evaluate()["success"][0])


def _assert_agrees(done, ok):
    assert ok, done
    # every phase's predicate holds after its keyframe, except a pull the expert retried
    # (it left the cube too far: that is what its predicate says and why the retry comes)
    for k, (label, obj, held) in enumerate(done):
        retried = label == "pull" and k < len(done) - 1
        assert held or retried, (k, done)
    assert done[-1][2]


def test_expert_agrees_with_its_phase_predicates(sim):
    _assert_agrees(*_run(sim, 0))


def test_predicates_agree_with_forced_retries(sim, monkeypatch):
    """With the expert made to retry twice whatever the cube's distance (its closed-loop
    test patched out), the retries' keyframes 6-13 are judged by the retry phases'
    predicates, and each holds after its keyframe."""
    from lexibench_plugins.maniskill.experts import pull_cube_tool as ex

    monkeypatch.setattr(ex, "RETRIES", 2)
    monkeypatch.setattr(ex, "_pulled_close", lambda env: False)
    done, ok = _run(sim, 0)
    assert len(done) == 14, done
    assert [(label, obj) for label, obj, _ in done[6:]] == list(_module().RETRY_PHASES) * 2
    assert ok and all(held for _, _, held in done[6:]), done


def test_predicates_fail_at_the_start(sim):
    task = _module().TASK
    env = fh.reset(sim, NAME, 0, task.instruction)
    checks = task.phase_checks(env)
    fh.hover(sim, (0.01,))  # contact forces are stale until the first physics step
    assert not any(checks[k](env) for k in range(1, 14)), [checks[k](env) for k in range(14)]

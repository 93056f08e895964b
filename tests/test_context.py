"""A learned policy sees nothing that identifies the task beyond the instruction."""

from __future__ import annotations

import dataclasses

from lexibench.interfaces import (EpisodeContext, KeyframeAction, Policy, TaskSpec, context_for, public_context)

TASK = TaskSpec(name="open_drawer", sim_task="OpenDrawer-v1", split="unseen", category="hinge",
                instruction="open the drawer", variations=("pull the drawer open",), max_keyframes=7,
                options={"x": 1})


class _Spy(Policy):
    def reset(self, context):
        self.context = context

    def act(self, observation):
        return KeyframeAction([0, 0, 0], [1, 0, 0, 0], True)


class _Expert(_Spy):
    privileged = True


class _Reader(_Spy):
    sees_task = True


def _context():
    return EpisodeContext(task=TASK, instruction="pull the drawer open", env_seed=5, episode_key="open_drawer/0/3",
                          max_keyframes=7, simulator=object())


def _identifying(ctx) -> list[str]:
    text = repr(dataclasses.asdict(dataclasses.replace(ctx, simulator=None)))
    return [w for w in ("open_drawer", "OpenDrawer", "unseen", "hinge", "open the drawer") if w in text]


def test_the_public_context_names_no_task():
    ctx = public_context(_context())
    assert _identifying(ctx) == [] and ctx.simulator is None
    assert ctx.instruction == "pull the drawer open" and ctx.max_keyframes == 7
    assert ctx.task.max_keyframes == 7 and ctx.episode_key and ctx.episode_key != "open_drawer/0/3"
    other = public_context(dataclasses.replace(_context(), episode_key="open_drawer/0/4"))
    assert other.episode_key != ctx.episode_key  # still unique per episode


def test_nothing_in_the_public_context_inverts_to_the_task():
    """The scene's env seed and the runner's episode key are hashes of public names; a policy that
    tries every task of every suite must not get the task back from what it is handed."""
    import hashlib

    from lexibench.protocol import EpisodeKey, derive_env_seed
    from lexibench.suite import find_suites, resolve_suite

    tasks = sorted({(s, t.name) for s in find_suites() for t in resolve_suite(s).tasks})
    seen = []
    for suite, name in tasks[:40] + [("smoke", "open_drawer")]:
        key = EpisodeKey(name, 2, 3)
        full = EpisodeContext(task=dataclasses.replace(TASK, name=name), instruction="pull the drawer open",
                              env_seed=derive_env_seed(suite, name, 2, 3), episode_key=str(key), max_keyframes=7)
        ctx = public_context(full)
        candidates = {derive_env_seed(s, t, 2, 3) for s, t in tasks}
        assert ctx.env_seed not in candidates
        hashes = {hashlib.sha256(f"lexibench-episode|{t}/2/3".encode()).hexdigest()[:16] for _, t in tasks}
        assert ctx.episode_key not in hashes and name not in ctx.episode_key
        seen.append(dataclasses.replace(ctx, episode_key=""))
    # the same episode of two tasks is handed the same context (but its opaque id)
    assert all(c == seen[0] for c in seen)
    # a rerun of the episode gets the same seed for its own randomness
    assert public_context(dataclasses.replace(_context(), episode_key="x/2/3")).env_seed == seen[0].env_seed


def test_who_sees_what():
    ctx = _context()
    assert _identifying(context_for(_Spy(), ctx)) == []
    assert context_for(_Expert(), ctx) is ctx
    reader = context_for(_Reader(), ctx)
    assert reader.task == TASK and reader.simulator is None


def test_the_runner_hands_a_learned_policy_the_public_context(td_env, tmp_path):
    from lexibench.plugins import get_registry
    from lexibench.runner import run_episode
    from lexibench.protocol import EpisodeKey
    from lexibench.suite import load_suite_file

    from .helpers import write_suite

    suite = load_suite_file(write_suite(tmp_path / "suites"))
    sim = get_registry(refresh=True).build("simulator", "testdouble")
    task = suite.tasks[0]
    learned, expert = _Spy(), _Expert()
    run_episode(sim, learned, task, EpisodeKey(task.name, 0, 0), 11, "a")
    run_episode(sim, expert, task, EpisodeKey(task.name, 0, 0), 11, "b")
    assert learned.context.task.name == "" and learned.context.task.sim_task == "" and learned.context.simulator is None
    assert task.name not in repr(learned.context)
    assert expert.context.task.name == task.name and expert.context.simulator is sim


def test_the_lexicon_wrapper_passes_the_task_to_its_planner_only():
    from lexibench_plugins.lexicon.wrapper import LexiconVLAPolicy
    from lexibench_plugins.planners.reference import ReferencePlanner

    backbone = _Spy()
    planner = ReferencePlanner()
    wrapper = LexiconVLAPolicy(backbone, planner, {"no_codebooks": True})
    assert wrapper.sees_task and not wrapper.privileged
    wrapper.reset(context_for(wrapper, _context()))
    assert planner.context.task == TASK
    assert _identifying(backbone.context) == []


def test_the_lexicon_wrapper_refuses_a_privileged_backbone():
    import pytest

    from lexibench.errors import LexibenchError
    from lexibench_plugins.lexicon.wrapper import LexiconVLAWrapper

    with pytest.raises(LexibenchError, match="privileged"):
        LexiconVLAWrapper().wrap(_Expert(), None, {"no_codebooks": True})
    assert LexiconVLAWrapper().wrap(_Spy(), None, {"no_codebooks": True}).sees_task

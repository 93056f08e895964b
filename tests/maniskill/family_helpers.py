"""Shared code of the ManiSkill task-family tests (tests/maniskill/test_family_*.py).

Every family file checks its tasks in the same ways: the task module is documented and
its task well formed; the expert succeeds and the predicate of each phase holds after
that phase's keyframe; doing nothing fails; dropping a held object fails; a reset
renders the task's objects. The files differ in details (how strict a check is, which
simulator options, when the predicates are built, which seeds), and those details are
kept: the helpers here take them as arguments rather than choosing one for all.

A family file keeps its tables (which tasks, what a camera must see, after which phases
an object is dropped) and the tests only its family has. Its other tests come from the
``*_test`` generators below: each returns a parametrized test function, which pytest
collects under the name the family file assigns it to. The plain functions (``run_expert``,
``hover``, the ``assert_*`` checks) serve the family files' own tests.
"""

from __future__ import annotations

import importlib
from contextlib import contextmanager
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

import numpy as np
import pytest

from lexibench.interfaces import KeyframeAction
from lexibench_plugins.maniskill.atomic_actions import ATOMIC_ACTIONS
from lexibench_plugins.maniskill.tasks import MSTask, get_task

#: the sections every task module's docstring has
SECTIONS = ("Task Description", "Randomizations", "Success Conditions", "Atomic-Action Sequence")
#: the options of the simulator the expert tests share: one small front camera
SMALL_FRONT: dict[str, Any] = {"cameras": ("front",), "image_size": 32, "point_cloud": False}
#: hover offsets from the start pose: up 1 cm and back, twice
UP_AND_BACK = (0.01, 0.0, 0.01, 0.0)
#: hover offsets from the current pose: up 1 cm, down, up again
UP_DOWN = (0.01, -0.01, 0.01)
#: hover offsets from the current pose: 2 mm up, three times
NUDGES = (0.002, 0.002, 0.002)


@dataclass(frozen=True)
class Family:
    """The tasks of a family file: task id -> its module in ``lexibench_plugins.maniskill.tasks``.

    A task is the module's ``TASK``, or (``registry``) the registered task of that id.
    """

    modules: Mapping[str, str]
    registry: bool = False

    @property
    def names(self) -> list[str]:
        """The task ids, in table order."""
        return list(self.modules)

    def module(self, name: str) -> ModuleType:
        """The module of task ``name``."""
        return importlib.import_module(f"lexibench_plugins.maniskill.tasks.{self.modules[name]}")

    def task(self, name: str) -> MSTask:
        """The task ``name``."""
        return get_task(name) if self.registry else self.module(name).TASK


# --------------------------------------------------------------------------- simulators


@contextmanager
def simulator(**options: Any) -> Iterator[Any]:
    """A ManiSkillSimulator built with ``options``, closed on exit."""
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    s = ManiSkillSimulator(**options)
    try:
        yield s
    finally:
        s.close()


def sim_fixture(**options: Any) -> Callable:
    """A module-scoped fixture yielding a ManiSkillSimulator built with ``options``."""

    @pytest.fixture(scope="module")
    def fixture() -> Iterator[Any]:
        with simulator(**options) as s:
            yield s

    return fixture


def spec(name: str) -> Any:
    """The minimal TaskSpec of library task ``name``."""
    from lexibench_plugins.maniskill.experts.runner import task_spec_for

    return task_spec_for(name)


def reset(sim: Any, name: str, seed: int, instruction: str) -> Any:
    """Reset ``sim`` to task ``name`` with ``seed``; the unwrapped env."""
    sim.reset(spec(name), seed, instruction)
    return sim.env


def tcp(env: Any) -> tuple[np.ndarray, np.ndarray]:
    """The TCP's position and quaternion, as float64 arrays."""
    pose = env.agent.tcp.pose.sp
    return np.asarray(pose.p, dtype=np.float64), np.asarray(pose.q, dtype=np.float64)


def hover(sim: Any, dzs: Sequence[float], *, from_start: bool = False, ignore_collisions: bool = False) -> list:
    """One keyframe per offset in ``dzs``, the gripper open, that far above the TCP (as it
    was before the first keyframe with ``from_start``, else as it is); the step results.

    (A keyframe at the very pose the TCP is at can give the executor's planner an empty
    path, which execution.py does not handle: IndexError.)
    """
    start = tcp(sim.env)
    results = []
    for dz in dzs:
        p, q = start if from_start else tcp(sim.env)
        results.append(sim.step(KeyframeAction(position=p + [0.0, 0.0, dz], quaternion=q, gripper_open=True,
                                               ignore_collisions=ignore_collisions)))
    return results


# --------------------------------------------------------------------------- checks


def assert_well_formed(task: MSTask, module: ModuleType, name: str | None, *, sim_task: bool = False,
                       entry: str | None = "callable", unique_variations: bool = False,
                       phases: str | None = "static") -> None:
    """The task's module documents the task and the task is complete.

    ``name``: the env id it must build (None: not checked), and with ``sim_task`` its
    sim_task too. ``entry``: how expert and phase_checks must be set: "callable",
    "truthy", "phase_checks" (phase_checks not None), None (not checked). At least two
    variations, all different with ``unique_variations``. ``phases``: "static" (atomic
    actions, one object each), "nonempty" (those and at least one), "if_static" (checked
    only where phases is not a callable), "static_or_none" (a callable counts as no
    phases), None (not checked).
    """
    for part in SECTIONS:
        assert part in (module.__doc__ or ""), f"{module.__name__}: docstring lacks {part!r}"
    if name is not None:
        assert task.env_id == name and (not sim_task or task.sim_task == name), (task.sim_task, task.env_id)
    if entry == "callable":
        assert callable(task.expert) and callable(task.phase_checks)
    elif entry == "truthy":
        assert task.expert and task.phase_checks
    elif entry == "phase_checks":
        assert task.phase_checks is not None
    assert len(task.variations) >= 2
    if unique_variations:
        assert len(set(task.variations)) == len(task.variations), task.variations
    if phases == "nonempty":
        assert task.phases
    if phases == "if_static" and callable(task.phases):
        return
    if phases is not None:
        assert_phases_atomic(() if phases == "static_or_none" and callable(task.phases) else task.phases,
                             task.phase_objects)


def assert_phases_atomic(phases: Sequence[str], phase_objects: Sequence[str]) -> None:
    """Every phase is an atomic action and has its object."""
    assert all(p in ATOMIC_ACTIONS for p in phases), phases
    assert len(phase_objects) == len(phases), (phases, phase_objects)


def assert_fills_instruction(task: MSTask, env: Any) -> None:
    """The scene provides every placeholder of the instruction and its variations."""
    for text in (task.instruction, *task.variations):
        text.format(**env.instruction_fields())


def seg_ids(obj: Any) -> list[int]:
    """The segmentation ids of an actor, an articulation (its links) or a list of them."""
    if isinstance(obj, (list, tuple)):
        return [i for o in obj for i in seg_ids(o)]
    if hasattr(obj, "get_links"):
        return [int(link.per_scene_id[0]) for link in obj.get_links()]
    return [int(obj.per_scene_id[0])]


def assert_front_shows(obs: Any, objects: Iterable[tuple[str, Any]]) -> None:
    """The front camera's RGB is not black and some part of each of ``objects`` ((label,
    actor, articulation or list of them) pairs) shows in its segmentation."""
    front = obs.cameras["front"]
    assert front["rgb"].shape[-1] == 3 and front["rgb"].max() > 0
    seg = np.asarray(front["segmentation"])
    for label, obj in objects:
        assert np.isin(seg, seg_ids(obj)).any(), f"{label} is not visible in the front camera"


def assert_camera_sees(obs: Any, camera: str, objects: Mapping[str, Any], size: int) -> None:
    """Camera ``camera`` renders ``size`` x ``size`` RGB that is not flat, and every actor of
    ``objects`` (label -> actor or list of actors) is among its segmentation ids."""
    rgb = obs.cameras[camera]["rgb"]
    assert rgb.shape == (size, size, 3) and rgb.std() > 5
    seg = np.asarray(obs.cameras[camera]["segmentation"]).reshape(size, size, -1)[..., 0]
    ids = set(np.unique(seg).tolist())
    for label, actors in objects.items():
        for actor in actors if isinstance(actors, (list, tuple)) else [actors]:
            assert actor.per_scene_id[0].item() in ids, f"{label} not visible in the {camera} camera"


def assert_drop_fails(sim: Any, env: Any, held: bool, checks: Sequence[Callable[[Any], bool]],
                      failing: Sequence[int], dzs: Sequence[float], *, success_fails: bool = True,
                      ignore_collisions: bool = False) -> None:
    """With the phase before the drop ``held``, open the gripper at ``dzs`` above the TCP as
    it is now (see :func:`hover`): the predicates ``checks[k]`` of ``failing`` fail, and
    with ``success_fails`` so do the last step's success and the env's."""
    assert held, "the phase before the drop should hold"
    res = hover(sim, dzs, from_start=True, ignore_collisions=ignore_collisions)[-1]
    if success_fails:
        assert not res.success and not env._success()
    for k in failing:
        assert not checks[k](env), f"phase {k}'s predicate still holds after the drop"


# --------------------------------------------------------------------------- expert runs


@dataclass
class Run:
    """One expert run: the env, the phases and predicates built at reset, (phase, whether
    its predicate held after its keyframe) per executed keyframe, the last step's success."""

    label: str
    env: Any
    phases: tuple[str, ...]
    checks: list[Callable[[Any], bool]]
    done: list[tuple[str, bool]] = field(default_factory=list)
    success: bool = False


def run_expert(sim: Any, task: MSTask, name: str, seed: int, *, instruction: str | None = None,
               stop_after: int | str | None = None, stop_on_success: bool = True, labelled: bool = True,
               objects: bool = False, atomic: bool = False, strict: bool = False) -> Run:
    """Reset to ``name`` with ``seed`` (and the task's instruction, or ``instruction``) and
    execute the expert, judging each keyframe's phase predicate after it.

    The run ends with the expert, at its first success (``stop_on_success``), or after the
    keyframe ``stop_after`` (its index, or its phase label). ``labelled``: one predicate
    per phase and every keyframe labelled with the next phase; ``objects``: one object per
    phase; ``atomic``: the phases are atomic actions; ``strict``: each keyframe must be
    reached (or time out) and its predicate hold, failing at once where not.
    """
    env = reset(sim, name, seed, task.instruction if instruction is None else instruction)
    run = Run(f"{name} seed {seed}", env, task.phases_for(env), task.phase_checks(env))
    if labelled:
        assert len(run.checks) == len(run.phases), f"{run.label}: {len(run.checks)} predicates, {run.phases}"
    if objects:
        assert len(run.phases) == len(task.phase_objects), (run.phases, task.phase_objects)
    if atomic:
        assert all(p in ATOMIC_ACTIONS for p in run.phases), run.phases
    for k, kf in enumerate(task.expert(sim)):
        if labelled:
            assert kf.phase == run.phases[k], (run.label, k, kf.phase, run.phases)
        res = sim.step(kf.action)
        held = bool(run.checks[k](env))
        if strict:
            assert res.status.value in ("reached", "timed_out"), (run.label, k, kf.phase, res.status)
            assert held, f"{run.label}: phase {k} ({kf.phase}) predicate fails after its keyframe"
        run.done.append((kf.phase, held))
        run.success = res.success
        if (stop_on_success and res.success) or stop_after in (k, kf.phase):
            break
    return run


def play_expert(sim: Any, task: MSTask, until: int | str) -> None:
    """Execute the expert's keyframes up to and including keyframe ``until`` (its index or
    its phase label), judging nothing."""
    for k, kf in enumerate(task.expert(sim)):
        sim.step(kf.action)
        if until in (k, kf.phase):
            break


def assert_succeeded(run: Run, *, complete: bool = True, by_env: bool = False) -> None:
    """The run succeeded (the last step said so, or with ``by_env`` the env's success
    predicate says so now) and every predicate held; with ``complete``, after exactly the
    task's phases."""
    assert (bool(run.env._success()) if by_env else run.success), f"{run.label}: expert failed: {run.done}"
    if complete:
        assert [p for p, _ in run.done] == list(run.phases), f"{run.label}: {run.done} for {run.phases}"
    assert all(ok for _, ok in run.done), f"{run.label}: phase predicates {run.done}"


def assert_doing_nothing_fails(sim: Any, task: MSTask, name: str, dzs: Sequence[float], *, seed: int = 0,
                               instruction: str | None = None, from_start: bool = False,
                               ignore_collisions: bool = False, every_step: bool = True,
                               predicates: str | None = None, checks_at_reset: bool = False) -> None:
    """After a reset, hover at ``dzs`` (see :func:`hover`) with the gripper open: no step
    succeeds (with ``every_step``; else the last) and neither does the env.

    ``predicates``: "past_first" (no predicate but the first approach's holds) or "last"
    (the last phase's does not), judged by predicates built after the hover, or at the
    reset with ``checks_at_reset``.
    """
    env = reset(sim, name, seed, task.instruction if instruction is None else instruction)
    checks = task.phase_checks(env) if checks_at_reset else None
    results = hover(sim, dzs, from_start=from_start, ignore_collisions=ignore_collisions)
    assert not any(r.success for r in (results if every_step else results[-1:]))
    assert not env._success()
    if predicates is not None:
        checks = task.phase_checks(env) if checks is None else checks
        if predicates == "last":
            assert not checks[-1](env)
        else:
            assert not any(c(env) for c in checks[1:]), [c(env) for c in checks]


# --------------------------------------------------------------------------- test generators


def _over(body: Callable, names: Sequence[str], seeds: Sequence[int] | None = None,
          seed_first: bool = False) -> Callable:
    """``body(sim, name, seed)`` as a test parametrized over ``names`` (and ``seeds``: the
    seed leads the test id with ``seed_first``, else follows the name)."""
    by_name = pytest.mark.parametrize("name", names)
    if seeds is None:
        def test(sim, name):
            body(sim, name, None)

        return by_name(test)

    def test_seed(sim, name, seed):
        body(sim, name, seed)

    by_seed = pytest.mark.parametrize("seed", seeds)
    # the mark applied first (the decorator nearest the function) leads the test id
    return by_name(by_seed(test_seed)) if seed_first else by_seed(by_name(test_seed))


def well_formed_test(family: Family, **checks: Any) -> Callable:
    """A test over the family's tasks: :func:`assert_well_formed` with ``checks``."""

    @pytest.mark.parametrize("name", family.names)
    def test(name):
        assert_well_formed(family.task(name), family.module(name), name, **checks)

    return test


def expert_test(family: Family, *, names: Sequence[str] | None = None, seed: int | Sequence[int] | Mapping = 0,
                seeds: Sequence[int] | None = None, seed_first: bool = False, complete: bool = True,
                fills_instruction: bool = False, atomic_done: bool = False, **run_options: Any) -> Callable:
    """A test over ``names`` (the family's tasks): the expert, run with ``run_options``
    (see :func:`run_expert`), succeeds (see :func:`assert_succeeded`).

    The seed: a parameter over ``seeds``; else ``seed``: one, several run in turn, or a
    mapping task -> seed (0 where it has none). ``fills_instruction``: the scene fills the
    instruction's placeholders; ``atomic_done``: the executed phases are atomic actions.
    """

    def body(sim, name, param):
        task = family.task(name)
        if param is not None:
            todo = [param]
        elif isinstance(seed, Mapping):
            todo = [seed.get(name, 0)]
        else:
            todo = [seed] if isinstance(seed, int) else list(seed)
        for s in todo:
            run = run_expert(sim, task, name, s, **run_options)
            assert_succeeded(run, complete=complete)
            if fills_instruction:
                assert_fills_instruction(task, run.env)
            if atomic_done:
                assert all(p in ATOMIC_ACTIONS for p, _ in run.done), run.done

    return _over(body, family.names if names is None else names, seeds, seed_first)


def doing_nothing_test(family: Family, dzs: Sequence[float], **options: Any) -> Callable:
    """A test over the family's tasks: :func:`assert_doing_nothing_fails` with ``options``."""
    return _over(lambda sim, name, _: assert_doing_nothing_fails(sim, family.task(name), name, dzs, **options),
                 family.names)


def drop_test(family: Family, drop_after: Mapping[str, Sequence[str]], dzs: Sequence[float],
              **hover_options: Any) -> Callable:
    """A test over (task, phase) of ``drop_after``: run the expert to the end of the phase
    (its predicate holds), build the predicates, hover at ``dzs`` (see :func:`hover`) with
    the gripper open: the last step, the env and that phase's predicate all fail."""

    @pytest.mark.parametrize("name,phase", [(n, p) for n, ps in drop_after.items() for p in ps])
    def test(sim, name, phase):
        run = run_expert(sim, family.task(name), name, 0, stop_after=phase)
        assert run.done[-1] == (phase, True), run.done
        check = family.task(name).phase_checks(run.env)[len(run.done) - 1]
        assert not hover(sim, dzs, **hover_options)[-1].success
        assert not run.env._success()
        assert not check(run.env), (name, phase)

    return test


#: The expert runs that set up a test's precondition fall back on RRTConnect, whose random
#: state mplib does not let us seed (and whose limit is wall-clock): a run that misses the
#: precondition is repeated from the reset, up to this many times in all. What the test
#: judges is the predicate after the precondition; expert success is measured over 50 seeds.
PRECONDITION_TRIES = 3


def grasp_drop_test(family: Family, held: Mapping[str, Callable[[Any], Any]], *,
                    skip_missing: bool = False) -> Callable:
    """A test over the family's tasks and the phases lift and transfer: play the expert to
    the end of the phase (its predicate holds and ``held[task](env)`` is grasped), open the
    gripper where it is and let the object land: the phase's predicate fails, and after the
    lift so does success. ``skip_missing``: skip a task without the phase."""

    @pytest.mark.parametrize("name", family.names)
    @pytest.mark.parametrize("after", ["lift", "transfer"])
    def test(sim, name, after):
        task = family.task(name)
        for attempt in range(PRECONDITION_TRIES):
            env = reset(sim, name, 0, task.instruction)
            phases = task.phases_for(env)
            if skip_missing and after not in phases:
                pytest.skip(f"{name} has no {after} phase")
            idx = phases.index(after)
            checks = task.phase_checks(env)
            obj = held[name](env)
            play_expert(sim, task, idx)
            if checks[idx](env) and env.agent.is_grasping(obj)[0]:
                break
        else:
            pytest.fail(f"{name}: the expert missed the {after} phase {PRECONDITION_TRIES} times")
        res = hover(sim, UP_DOWN, ignore_collisions=True)[-1]
        assert not checks[idx](env), f"{name}: {after} predicate still holds after the drop"
        if after == "lift":
            assert not res.success and not env._success()

    return test


def render_test(family: Family, visible: Mapping[str, Sequence[str]], **sim_options: Any) -> Callable:
    """A test over the family's tasks: one reset of a simulator built with ``sim_options``
    (the default cameras) renders front RGB that is not flat, in which some part of each
    env attribute of ``visible[task]`` shows."""

    @pytest.mark.parametrize("name", family.names)
    def test(name):
        with simulator(**sim_options) as s:
            obs = s.reset(spec(name), 0, family.task(name).instruction)
            rgb, seg = obs.cameras["front"]["rgb"], obs.cameras["front"]["segmentation"]
            assert rgb.std() > 5
            for attr in visible[name]:
                assert np.isin(seg, seg_ids(getattr(s.env, attr))).any(), (name, attr)

    return test


def cameras_test(family: Family, views: Mapping[str, Mapping[str, Sequence[str]]], size: int) -> Callable:
    """A test over the family's tasks, on the ``render_sim`` fixture (``size`` x ``size``
    images): after one reset each camera of ``views[task]`` sees each of its env attributes
    (see :func:`assert_camera_sees`)."""

    @pytest.mark.parametrize("name", family.names)
    def test(render_sim, name):
        obs = render_sim.reset(spec(name), 0, family.task(name).instruction)
        for camera, attrs in views[name].items():
            assert_camera_sees(obs, camera, {a: getattr(render_sim.env, a) for a in attrs}, size)

    return test

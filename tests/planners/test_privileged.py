"""The privileged monitor: decisions from phase-completion predicates, and seeded decision flips."""

from __future__ import annotations

import pytest

from lexibench.errors import LexibenchError
from lexibench.interfaces import Decision, EpisodeContext, Observation, TaskSpec
from lexibench_plugins.planners.privileged import PrivilegedPlanner


class FakeEnv:
    """Scene flags the predicates read."""

    def __init__(self):
        self.near = self.held = self.lifted = self.placed = False

    @property
    def unwrapped(self):
        return self


class FakeSim:
    def __init__(self):
        self.env = FakeEnv()


class FakeMS:
    phases = ("approach", "grasp", "lift", "transfer", "place")
    phase_objects = ("cube", "cube", "cube", "cube", "plate")

    def phase_checks(self, env):
        return [lambda e: e.near, lambda e: e.held, lambda e: e.lifted and e.held, lambda e: e.held and e.near,
                lambda e: e.placed]

    def phases_for(self, env):
        return self.phases


def make(monkeypatch, **kw):
    p = PrivilegedPlanner(**kw)
    monkeypatch.setattr(p, "_ms_task", lambda sim_task: FakeMS())
    sim = FakeSim()
    c = EpisodeContext(task=TaskSpec(name="t", sim_task="Fake-v0", split="seen"), instruction="put the cube on the plate",
                       env_seed=11, episode_key="t/0/0", max_keyframes=25, simulator=sim)
    p.reset(c)
    return p, sim.env, p.plan("put the cube on the plate", Observation("x", 0), {})


def test_needs_the_simulator():
    p = PrivilegedPlanner()
    assert p.needs_simulator
    c = EpisodeContext(task=TaskSpec(name="t", sim_task="Fake-v0", split="seen"), instruction="x", env_seed=0,
                       episode_key="k", max_keyframes=5)
    with pytest.raises(LexibenchError, match="needs the simulator"):
        p.reset(c)
    with pytest.raises(LexibenchError):
        PrivilegedPlanner(error_rate=1.5)


def test_plan_follows_the_phases(monkeypatch):
    _, _, plan = make(monkeypatch)
    assert [s.action for s in plan] == list(FakeMS.phases)


def test_decisions_from_the_predicates(monkeypatch):
    p, env, plan = make(monkeypatch)
    obs = Observation("x", 1)
    assert p.monitor(obs, plan, 0, "heartbeat", {}).decision == Decision.CONTINUE
    env.near = True
    assert p.monitor(obs, plan, 0, "heartbeat", {}).decision == Decision.NEXT
    # the gripper closed on nothing: the grasp failed
    d = p.monitor(obs, plan, 1, "gripper_change", {})
    assert d.decision == Decision.RETRY and d.target is None
    env.held = True
    assert p.monitor(obs, plan, 1, "gripper_change", {}).decision == Decision.NEXT
    # dropped during the lift: back to the approach before the grasp
    env.held = False
    d = p.monitor(obs, plan, 2, "heartbeat", {})
    assert d.decision == Decision.RETRY and d.target == 0 and "no longer held" in d.reason


def test_error_rate_flips_a_seeded_fraction(monkeypatch):
    p, env, plan = make(monkeypatch, error_rate=0.3, seed=5)
    env.near = True
    obs = Observation("x", 1)
    first = [p.monitor(obs, plan, 0, "heartbeat", {}).decision for _ in range(400)]
    flipped = first.count(Decision.CONTINUE)
    assert 80 <= flipped <= 160 and p.flips == flipped  # ~30% of 400
    p2, env2, plan2 = make(monkeypatch, error_rate=0.3, seed=5)
    env2.near = True
    assert [p2.monitor(obs, plan2, 0, "heartbeat", {}).decision for _ in range(400)] == first  # same episode, same flips
    p0, env0, plan0 = make(monkeypatch, error_rate=0.0)
    env0.near = True
    assert all(p0.monitor(obs, plan0, 0, "heartbeat", {}).decision == Decision.NEXT for _ in range(50))


def test_a_later_step_done_means_the_active_one_is_done(monkeypatch):
    p, env, plan = make(monkeypatch)
    obs = Observation("x", 1)
    env.held = True  # the policy approached and grasped in one go: approach's predicate no longer holds
    d = p.monitor(obs, plan, 0, "gripper_change", {})
    assert d.decision == Decision.NEXT and "later step" in d.reason
    # a later approach's predicate (e.g. "hand open and high") proves nothing
    p.labels[4] = "approach"
    env.held, env.placed = False, True
    assert p.monitor(obs, plan, 0, "heartbeat", {}).decision == Decision.CONTINUE

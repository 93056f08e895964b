"""The LexiconVLA state machine (Algorithm 1) and the wrapper's code caching, with scripted fakes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lexibench.errors import LexibenchError
from lexibench.interfaces import (Decision, EpisodeContext, KeyframeAction, MonitorDecision, Observation, Planner,
                                  Policy, Subtask, TaskSpec)
from lexibench_plugins.lexicon.scheduler import Scheduler, SchedulerConfig, motion_between
from lexibench_plugins.lexicon.wrapper import LexiconVLAPolicy, LexiconVLAWrapper


# ----------------------------------------------------------------------------- fakes
class ScriptedPlanner(Planner):
    """PLAN returns the next scripted plan; MONITOR the next scripted decision (CONTINUE when out)."""

    def __init__(self, plans, decisions=(), prior_switch=True):
        self.plans = [list(p) for p in plans]
        self.decisions = list(decisions)
        self.plan_calls: list[dict] = []
        self.monitor_calls: list[tuple[int, str, dict]] = []
        self.switches = 0
        self.prior_switch = prior_switch

    def plan(self, instruction, observation, context):
        self.plan_calls.append(dict(context))
        return self.plans.pop(0) if len(self.plans) > 1 else list(self.plans[0])

    def monitor(self, observation, plan, active, trigger, state):
        self.monitor_calls.append((active, trigger, dict(state)))
        if self.decisions:
            d = self.decisions.pop(0)
            return d if isinstance(d, MonitorDecision) else MonitorDecision(Decision(d), None, "scripted")
        return MonitorDecision(Decision.CONTINUE, None, "default")

    def switch_prior(self):
        self.switches += 1
        return self.prior_switch


def steps(*names):
    return [Subtask(instruction=f"{n} the cube", action=n, object="cube") for n in names]


class Obs:
    """Observations along a scripted trajectory: each call moves the TCP unless told to stay."""

    def __init__(self):
        self.k = 0
        self.tcp = np.zeros(3)
        self.q = np.zeros(7)
        self.gripper = True

    def __call__(self, move=True, gripper=None, joints=False):
        if move:
            self.tcp = self.tcp + np.array([0.05, 0.0, 0.0])
            self.q = self.q + 0.1
        elif joints:
            self.q = self.q + 0.1
        if gripper is not None:
            self.gripper = gripper
        o = Observation(instruction="put the cube in the bowl", keyframe_index=self.k,
                        proprio={"tcp_position": self.tcp.copy(), "joint_positions": self.q.copy(),
                                 "gripper_open": self.gripper})
        self.k += 1
        return o


def started(plan=("approach", "grasp", "lift"), decisions=(), config=None, extra_plans=()):
    planner = ScriptedPlanner([steps(*plan), *extra_plans], decisions)
    sched = Scheduler(planner, config or SchedulerConfig())
    obs = Obs()
    sched.start("put the cube in the bowl", obs(move=False))
    return sched, planner, obs


# ------------------------------------------------------------------------- triggers
def test_heartbeat_every_three_keyframes():
    sched, planner, obs = started(config=SchedulerConfig(prolonged_keyframes=100))
    assert sched.after_keyframe(obs()) is None
    assert sched.after_keyframe(obs()) is None
    entry = sched.after_keyframe(obs())
    assert entry.trigger == "heartbeat" and entry.step == 3
    assert [t for _, t, _ in planner.monitor_calls] == ["heartbeat"]
    # the counter restarts at the monitoring call
    assert sched.after_keyframe(obs()) is None and sched.after_keyframe(obs()) is None
    assert sched.after_keyframe(obs()).trigger == "heartbeat"


def test_gripper_change_triggers_at_once():
    sched, planner, obs = started(plan=("grasp", "lift"))
    entry = sched.after_keyframe(obs(gripper=False))
    assert entry.trigger == "gripper_change" and entry.step == 1


def test_gripper_closure_while_approaching_is_preparation_not_a_trigger():
    sched, planner, obs = started(plan=("approach", "press"))
    assert sched.after_keyframe(obs(gripper=False)) is None  # closing for a press: preparation
    sched2, _, obs2 = started(plan=("approach", "press"))
    obs2.gripper = False
    sched2._prev_obs = obs2(move=False)
    assert sched2.after_keyframe(obs2(gripper=True)).trigger == "gripper_change"  # opening always counts
    sched3, _, obs3 = started(plan=("approach", "grasp", "lift"))
    assert sched3.after_keyframe(obs3(gripper=False)).trigger == "gripper_change"  # closing before a grasp counts


def test_inactivity_two_steps_and_joint_motion_overrides_displacement():
    sched, planner, obs = started()
    assert sched.after_keyframe(obs(move=False)) is None
    entry = sched.after_keyframe(obs(move=False))
    assert entry.trigger == "inactivity" and entry.step == 2
    # the TCP stays but the joints move (a wrist turning in place): not inactive
    sched, planner, obs = started()
    assert sched.after_keyframe(obs(move=False, joints=True)) is None
    assert sched.after_keyframe(obs(move=False, joints=True)) is None
    assert sched.after_keyframe(obs(move=False, joints=True)).trigger == "heartbeat"


def test_motion_thresholds_are_the_papers():
    a = Observation("x", 0, proprio={"tcp_position": np.zeros(3), "joint_positions": np.zeros(7)})
    b = Observation("x", 1, proprio={"tcp_position": np.array([0.004, 0, 0]), "joint_positions": np.full(7, 0.009)})
    joint, ee = motion_between(a, b)
    assert joint == pytest.approx(0.009) and ee == pytest.approx(0.004)
    sched, _, _ = started()
    assert sched._inactive(joint, ee)
    assert not sched._inactive(0.011, ee)  # joint motion overrides the displacement test
    assert not sched._inactive(None, 0.006)
    vel = Observation("x", 1, proprio={"joint_velocities": np.full(7, 0.02), "tcp_position": np.zeros(3)})
    assert motion_between(a, vel)[0] == pytest.approx(0.02)


def test_priority_gripper_before_inactivity_and_heartbeat():
    sched, planner, obs = started(plan=("grasp", "lift"))
    sched.after_keyframe(obs(move=False))  # inactive 1
    entry = sched.after_keyframe(obs(move=False, gripper=False))  # inactive 2 + gripper change + (not yet heartbeat)
    assert entry.trigger == "gripper_change"


def test_prolonged_execution_on_the_final_step_only_prolonged_and_inactivity():
    sched, planner, obs = started(plan=("lift",))
    for _ in range(4):  # heartbeat and gripper changes are off on the final step
        assert sched.after_keyframe(obs(gripper=not obs.gripper)) is None
    entry = sched.after_keyframe(obs())
    assert entry.trigger == "prolonged_execution" and entry.step == 5
    sched, planner, obs = started(plan=("lift",))
    sched.after_keyframe(obs(move=False))
    assert sched.after_keyframe(obs(move=False)).trigger == "inactivity"


def test_prolonged_before_inactivity_and_heartbeat_on_a_middle_step():
    sched, planner, obs = started(plan=("approach", "grasp"), config=SchedulerConfig(heartbeat_keyframes=100))
    for _ in range(4):
        assert sched.after_keyframe(obs()) is None
    assert sched.after_keyframe(obs(move=False)).trigger == "prolonged_execution"


# --------------------------------------------------------------------------- skills
def test_next_records_completion_advances_and_resets_counters():
    sched, planner, obs = started(decisions=["NEXT"])
    for _ in range(3):
        entry = sched.after_keyframe(obs())
    assert entry.decision == "NEXT" and entry.index == 0 and entry.new_index == 1
    assert sched.completed() == [0] and sched.active_index == 1
    assert sched.state.elapsed == 0 and sched.state.retries == 0
    assert sched.subtask_key() == (1, "grasp the cube")


def test_continue_keeps_everything():
    sched, planner, obs = started(decisions=["CONTINUE"])
    for _ in range(3):
        entry = sched.after_keyframe(obs())
    assert entry.decision == "CONTINUE" and sched.active_index == 0 and sched.state.elapsed == 3


def test_retry_current_and_earlier_step_revokes_later_completions():
    d = ["NEXT", "NEXT", MonitorDecision(Decision.RETRY, 0, "dropped"), MonitorDecision(Decision.RETRY, None, "again")]
    sched, planner, obs = started(plan=("approach", "grasp", "lift", "transfer"), decisions=d)
    for _ in range(6):
        sched.after_keyframe(obs())
    assert sched.completed() == [0, 1] and sched.active_index == 2
    for _ in range(3):
        entry = sched.after_keyframe(obs())
    assert entry.decision == "RETRY" and entry.target == 0 and sched.active_index == 0
    assert sched.completed() == []  # completions from step 0 onward revoked
    for _ in range(3):
        entry = sched.after_keyframe(obs())
    assert entry.decision == "RETRY" and sched.active_index == 0 and sched.state.retries == 2


def test_retry_target_beyond_the_active_step_retries_the_active_one():
    sched, planner, obs = started(decisions=["NEXT", MonitorDecision(Decision.RETRY, 2, "bad index")])
    for _ in range(6):
        entry = sched.after_keyframe(obs())
    assert entry.decision == "RETRY" and sched.active_index == 1 and "out of range" in entry.reason


def test_more_than_four_retries_switch_the_prior_and_advance():
    sched, planner, obs = started(decisions=["RETRY"] * 5)
    for _ in range(12):
        sched.after_keyframe(obs())
    assert sched.state.retries == 4 and sched.active_index == 0 and planner.switches == 0
    for _ in range(3):
        entry = sched.after_keyframe(obs())
    assert entry.requested == "RETRY" and entry.decision == "NEXT"
    assert planner.switches == 1 and sched.state.prior_switches == 1
    assert sched.active_index == 1 and sched.completed() == [] and sched.state.skipped == [0]
    assert sched.state.retries == 0


def test_replan_regenerates_and_clears_records_then_budget_turns_it_into_continue():
    new = steps("move", "grab", "raise")
    sched, planner, obs = started(decisions=["NEXT"] + ["REPLAN"] * 5, extra_plans=[new] * 5)
    for _ in range(3):
        sched.after_keyframe(obs())
    for _ in range(3):
        entry = sched.after_keyframe(obs())
    assert entry.decision == "REPLAN" and entry.plan_changed
    assert sched.plan == new and sched.active_index == 0 and sched.completed() == []
    assert planner.plan_calls[-1].get("replan") is True
    for _ in range(4 * 3):
        entry = sched.after_keyframe(obs())
    assert sched.state.replans == 4
    assert entry.requested == "REPLAN" and entry.decision == "CONTINUE" and "replan budget" in entry.reason
    assert len(planner.plan_calls) == 1 + 4


def test_final_step_next_becomes_extend_which_preserves_progress():
    ext = steps("transfer", "place")
    sched, planner, obs = started(plan=("approach", "grasp"), decisions=["NEXT", "NEXT"], extra_plans=[ext])
    for _ in range(3):
        sched.after_keyframe(obs())
    for _ in range(5):  # final step: prolonged execution after 4 keyframes
        entry = sched.after_keyframe(obs())
    assert entry.trigger == "prolonged_execution"
    assert entry.requested == "NEXT" and entry.decision == "EXTEND" and entry.plan_changed
    assert [s.action for s in sched.plan] == ["approach", "grasp", "transfer", "place"]
    assert sched.completed() == [0, 1] and sched.active_index == 2
    ctx = planner.plan_calls[-1]
    assert ctx["extend"] is True and [s.action for s in ctx["completed"]] == ["approach", "grasp"]


def test_extend_on_a_middle_step_is_next():
    sched, planner, obs = started(decisions=["EXTEND"])
    for _ in range(3):
        entry = sched.after_keyframe(obs())
    assert entry.decision == "NEXT" and sched.active_index == 1


def test_extensions_limited_to_two_of_at_most_max_segments_each_then_monitoring_off():
    ext = steps(*["place"] * 12)
    sched, planner, obs = started(plan=("lift",), decisions=["EXTEND"] * 3, extra_plans=[ext, ext, ext],
                                  config=SchedulerConfig(max_segments=10))
    for _ in range(5):
        entry = sched.after_keyframe(obs())
    assert entry.decision == "EXTEND" and len(sched.plan) == 11  # 10 of the 12 steps: one reply's cap
    sched.state.active = len(sched.plan) - 1  # jump to the final step
    sched.state.elapsed = 0
    for _ in range(5):
        entry = sched.after_keyframe(obs())
    assert entry.decision == "EXTEND" and len(sched.plan) == 21
    assert sched.state.extensions == 2
    sched.state.active = len(sched.plan) - 1
    sched.state.elapsed = 0
    for _ in range(5):
        entry = sched.after_keyframe(obs())
    assert entry.decision == "EXTEND" and "blocked" in entry.reason and not sched.monitoring
    n = len(planner.monitor_calls)
    for _ in range(10):
        assert sched.after_keyframe(obs(move=False)) is None
    assert len(planner.monitor_calls) == n


def test_the_initial_plan_is_cut_at_max_segments():
    sched, planner, obs = started(plan=tuple(["approach", "grasp"] * 7), config=SchedulerConfig(max_segments=10))
    assert len(sched.plan) == 10
    sched, planner, obs = started(plan=tuple(["approach", "grasp"] * 14))
    assert len(sched.plan) == 25 == SchedulerConfig().max_segments


def test_the_longest_library_plan_is_planned_in_full_within_the_call_budget():
    """stack_blocks with 4 blocks is the library's longest reference plan: 23 steps (place_cups
    reaches 17). Planned as 10 + two extensions of at most 10, walked one step per keyframe
    (heartbeat 1) within the 25 planner calls; each extension waits for a final-step trigger
    (prolonged execution: 5 keyframes on the final step when the arm keeps moving)."""
    plan = [Subtask(instruction=f"step {i}", action="approach", object="cube") for i in range(23)]
    planner = ScriptedPlanner([plan, plan[10:], plan[20:]], ["NEXT"] * 40)
    sched = Scheduler(planner, SchedulerConfig(heartbeat_keyframes=1, max_segments=10))  # the paper's cap
    obs = Obs()
    sched.start("stack the blocks", obs(move=False))
    keyframes = 0
    while sched.active_index < 22 and keyframes < 40:
        sched.after_keyframe(obs())
        keyframes += 1
    assert [s.instruction for s in sched.plan] == [s.instruction for s in plan]
    assert sched.completed() == list(range(22)) and sched.calls <= 25
    assert keyframes == 22 + 2 * 4  # each of the 2 extensions costs 4 keyframes on its final step
    # the default cap plans it in one reply: one keyframe per step, no extension
    planner = ScriptedPlanner([plan], ["NEXT"] * 40)
    sched = Scheduler(planner, SchedulerConfig(heartbeat_keyframes=1))
    sched.start("stack the blocks", obs(move=False))
    keyframes = 0
    while sched.active_index < 22 and keyframes < 40:
        sched.after_keyframe(obs())
        keyframes += 1
    assert keyframes == 22 and sched.calls == 23 <= SchedulerConfig().max_calls


def test_every_library_plan_fits_one_reply_and_the_keyframe_budget():
    from lexibench.suite import resolve_suite
    from lexibench_plugins.maniskill import tasks as library
    from lexibench_plugins.maniskill.tasks import place_cups, push_buttons, stack_blocks

    library.load_all()
    # the scene-dependent plans at their largest scenes (n blocks, cups, buttons); a slide is 3 steps
    longest = {"StackBlocks-v1": len(stack_blocks.PHASES) + (1 + len(stack_blocks.PHASES)) * (4 - 1),
               "PlaceCups-v1": len(place_cups.PHASES) + (1 + len(place_cups.PHASES)) * (place_cups.PlaceCupsEnv.N_CUPS - 1),
               "PushButtons-v1": 2 * push_buttons.PushButtonsEnv.NUM_BUTTONS, "SlideBlockToColorTarget-v1": 3}
    lengths = {name: longest[name] if callable(t.phases) else len(t.phases) for name, t in library.TASKS.items()}
    assert max(lengths.values()) == 23 <= SchedulerConfig().max_segments
    for suite in ("seen", "unseen", "atomaction", "rlbench26"):
        for t in resolve_suite(suite).tasks:  # one keyframe per step fits every task's keyframe budget
            assert lengths[t.sim_task] <= t.max_keyframes, (suite, t.name)


def test_empty_extension_disables_monitoring():
    sched, planner, obs = started(plan=("lift",), decisions=["NEXT"], extra_plans=[[]])
    for _ in range(5):
        entry = sched.after_keyframe(obs())
    assert entry.decision == "EXTEND" and "empty extension" in entry.reason and not sched.monitoring
    assert sched.completed() == [0]


def test_at_most_25_planner_calls_per_episode():
    sched, planner, obs = started()
    for _ in range(200):
        sched.after_keyframe(obs())
    assert len(planner.plan_calls) + len(planner.monitor_calls) == 25 == sched.calls
    assert planner.monitor_calls[-1][2]["calls_left"] == 0  # the state counts the call being made


def test_monitor_state_carries_the_execution_state():
    sched, planner, obs = started()
    for _ in range(3):
        sched.after_keyframe(obs())
    _, trigger, state = planner.monitor_calls[0]
    assert state["elapsed_keyframes"] == 3 and state["keyframe"] == 3 and state["trigger"] == trigger
    assert state["gripper_open"] is True and state["task_instruction"] == "put the cube in the bowl"
    assert state["final_step"] is False


def test_start_resets_every_record():
    sched, planner, obs = started(decisions=["NEXT"])
    for _ in range(3):
        sched.after_keyframe(obs())
    sched.start("again", obs())
    assert sched.active_index == 0 and sched.completed() == [] and sched.calls == 1 and sched.log == []


def test_config_options_are_validated():
    assert SchedulerConfig.from_options({"max_calls": 3}).max_calls == 3
    with pytest.raises(LexibenchError):
        SchedulerConfig.from_options({"max_calls": "many"})
    with pytest.raises(LexibenchError):
        SchedulerConfig.from_options({"monitoring": "yes"})


# ------------------------------------------------------------- wrapper and code cache
class FakeBackbone(Policy):
    def __init__(self, injector=True):
        self.calls = []
        self.contexts = []
        if not injector:
            self.act_with_codes = None

    def reset(self, context):
        self.contexts.append(context)

    def act(self, observation):
        self.calls.append(("act", observation.instruction, None, None))
        return KeyframeAction(np.zeros(3), [1, 0, 0, 0], True, info={"backbone": True})

    def act_with_codes(self, observation, subtask_instruction, codes, global_history):
        self.calls.append(("codes", subtask_instruction, codes, len(global_history)))
        return KeyframeAction(np.zeros(3), [1, 0, 0, 0], True, info={"backbone": True})


class FakeRetriever:
    def __init__(self):
        self.calls = []

    def __call__(self, observation, instruction):
        self.calls.append((observation.keyframe_index, instruction))
        n = len(self.calls)
        return n, [n] * 9, np.full(4, float(n)), np.full((9, 4), float(n))


def context(sim=None):
    task = TaskSpec(name="t", sim_task="Unknown-v0", split="unseen", instruction="put the cube in the bowl")
    return EpisodeContext(task=task, instruction="put the cube in the bowl", env_seed=1, episode_key="t/0/0",
                          max_keyframes=25, simulator=sim)


def drive(policy, n, still=False):
    obs = Obs()
    out = []
    for k in range(n):
        o = obs(move=False) if k == 0 or still else obs()
        out.append(policy.act(o))
    return out


def test_codes_retrieved_on_key_change_and_reused_otherwise():
    planner = ScriptedPlanner([steps("approach", "grasp", "lift")],
                              ["CONTINUE", "NEXT", MonitorDecision(Decision.RETRY, None, "retry same"),
                               MonitorDecision(Decision.RETRY, 0, "back")])
    retr, bb = FakeRetriever(), FakeBackbone()
    pol = LexiconVLAPolicy(bb, planner, retr, {"prolonged_keyframes": 100})
    pol.reset(context())
    actions = drive(pol, 13)
    # keyframes 0..12; monitor at 3 (CONTINUE), 6 (NEXT), 9 (RETRY same key), 12 (RETRY to 0)
    assert retr.calls == [(0, "approach the cube"), (6, "grasp the cube"), (12, "approach the cube")]
    assert [c[0] for c in bb.calls] == ["codes"] * 13
    assert bb.calls[5][1] == "approach the cube" and bb.calls[6][1] == "grasp the cube"
    assert bb.calls[5][3] == 0 and bb.calls[6][3] == 1  # causal global-code history: the earlier subtasks
    assert actions[0].info["codes"]["retrieved"] and not actions[1].info["codes"]["retrieved"]
    assert actions[9].info["monitor"]["decision"] == "RETRY" and not actions[9].info["codes"]["retrieved"]
    for a in actions:
        assert set(a.info["subtask"]) >= {"index", "instruction", "action"}
        assert set(a.info["monitor"]) >= {"decision", "reason", "trigger", "step"}
        assert a.info["backbone"] is True
        json.dumps(a.info)
    assert "plan" in actions[0].info and "plan" not in actions[1].info
    assert actions[6].info["monitor"] == {"decision": "NEXT", "reason": "scripted", "trigger": "heartbeat",
                                          "step": 6, "requested": "NEXT", "target": None}
    # a new episode clears the cache and the history
    pol.reset(context())
    drive(pol, 1)
    assert retr.calls[-1] == (0, "approach the cube") and bb.calls[-1][3] == 0


def test_no_planner_retrieves_once_from_the_task_instruction():
    retr, bb = FakeRetriever(), FakeBackbone()
    pol = LexiconVLAWrapper().wrap(bb, None, {"no_planner": True, "retriever": retr})
    pol.reset(context())
    actions = drive(pol, 10, still=True)
    assert retr.calls == [(0, "put the cube in the bowl")]
    assert all(a.info["monitor"]["decision"] == "PLAN" for a in actions)
    assert pol.scheduler.calls == 0
    pol2 = LexiconVLAPolicy(FakeBackbone(), None, FakeRetriever(), {"planner": False})  # the ablation file's spelling
    assert pol2.no_planner


def test_isolated_atom_for_the_probe_is_one_unmonitored_subtask():
    """reset_subtask (lexibench probe): no PLAN call, no monitor, codes for that subtask only;
    a following normal reset plans again."""
    planner = ScriptedPlanner([steps("approach", "grasp")], ["NEXT"] * 10)
    retr, bb = FakeRetriever(), FakeBackbone()
    pol = LexiconVLAPolicy(bb, planner, retr, {})
    pol.reset_subtask(context(), Subtask(instruction="grasp the cube", action="grasp", object="cube"))
    actions = drive(pol, 7)
    assert retr.calls == [(0, "grasp the cube")]
    assert pol.scheduler.calls == 0 and planner.plan_calls == [] and planner.monitor_calls == []
    assert all(a.info["subtask"]["instruction"] == "grasp the cube" for a in actions)
    assert actions[0].info["monitor"]["reason"] == "isolated atom"
    pol.reset(context())
    drive(pol, 1)
    assert len(planner.plan_calls) == 1 and retr.calls[-1] == (0, "approach the cube")


def test_no_codebooks_uses_the_subtask_instruction_only():
    planner = ScriptedPlanner([steps("approach", "grasp")], ["NEXT"])
    bb = FakeBackbone()
    pol = LexiconVLAPolicy(bb, planner, None, {"no_codebooks": True})
    pol.reset(context())
    actions = drive(pol, 4)
    assert [c[0] for c in bb.calls] == ["act"] * 4
    assert [c[1] for c in bb.calls] == ["approach the cube"] * 3 + ["grasp the cube"]
    assert "codes" not in actions[0].info


def test_plain_backbone_without_injector_gets_the_subtask_instruction():
    planner = ScriptedPlanner([steps("approach")])
    retr, bb = FakeRetriever(), FakeBackbone(injector=False)
    pol = LexiconVLAPolicy(bb, planner, retr, {})
    pol.reset(context())
    drive(pol, 2)
    assert [c[:2] for c in bb.calls] == [("act", "approach the cube")] * 2
    assert not pol.describe()["code_injection"]


@pytest.mark.parametrize("switch", ["no_global", "no_detail"])
def test_codebook_ablations_withhold_their_part(switch):
    planner = ScriptedPlanner([steps("approach")])
    bb = FakeBackbone()
    pol = LexiconVLAPolicy(bb, planner, FakeRetriever(), {switch: True})
    pol.reset(context())
    drive(pol, 2)
    codes = bb.calls[0][2]
    if switch == "no_global":
        assert codes.global_code is None and codes.global_index is None and codes.detail_codes is not None
        assert bb.calls[0][3] == 0  # no global-code history without the global codebook
    else:
        assert codes.detail_codes is None and codes.detail_indices is None and codes.global_code is not None


def test_monitor_only_privilege_the_backbone_never_sees_the_simulator():
    class PrivPlanner(ScriptedPlanner):
        needs_simulator = True

        def reset(self, context):
            self.sim = context.simulator

    sim = object()
    planner, bb = PrivPlanner([steps("approach")]), FakeBackbone()
    pol = LexiconVLAPolicy(bb, planner, FakeRetriever(), {})
    assert pol.privileged and not LexiconVLAPolicy(FakeBackbone(), ScriptedPlanner([steps("a")]),
                                                   FakeRetriever(), {}).privileged
    pol.reset(context(sim))
    assert planner.sim is sim and bb.contexts[-1].simulator is None


def test_bad_options_fail_with_one_line():
    with pytest.raises(LexibenchError, match="unknown wrapper option"):
        LexiconVLAPolicy(FakeBackbone(), ScriptedPlanner([steps("a")]), FakeRetriever(), {"no_plannr": True})
    with pytest.raises(LexibenchError, match="retriever"):
        LexiconVLAPolicy(FakeBackbone(), ScriptedPlanner([steps("a")]), None, {})
    with pytest.raises(LexibenchError, match="true or false"):
        LexiconVLAPolicy(FakeBackbone(), ScriptedPlanner([steps("a")]), FakeRetriever(), {"no_detail": "yes"})


def test_scheduler_overrides_pass_through_wrapper_options():
    planner = ScriptedPlanner([steps("approach", "grasp", "lift")])
    pol = LexiconVLAPolicy(FakeBackbone(), planner, FakeRetriever(), {"max_calls": 3})
    pol.reset(context())
    drive(pol, 20)
    assert len(planner.plan_calls) + len(planner.monitor_calls) == 3
    assert pol.describe()["scheduler"]["max_calls"] == 3


def test_injector_backbone_reads_codes_from_the_observation_extras():
    class Model:
        injector = object()

    class ExtrasBackbone(Policy):
        model = Model()

        def __init__(self):
            self.seen = []

        def act(self, observation):
            self.seen.append((observation.instruction, observation.extras.get("lexicon")))
            return KeyframeAction(np.zeros(3), [1, 0, 0, 0], True)

    planner = ScriptedPlanner([steps("approach", "grasp")], ["NEXT"])
    bb = ExtrasBackbone()
    pol = LexiconVLAPolicy(bb, planner, FakeRetriever(), {})
    pol.reset(context())
    drive(pol, 4)
    instr, lex = bb.seen[0]
    assert instr == "put the cube in the bowl" and lex["subtask_instruction"] == "approach the cube"
    assert lex["global_code"].shape == (4,) and lex["detail_codes"].shape == (9, 4) and lex["code_history"] == []
    instr, lex = bb.seen[3]
    assert lex["subtask_instruction"] == "grasp the cube" and len(lex["code_history"]) == 1
    assert float(lex["code_history"][0][0]) == 1.0 and float(lex["global_code"][0]) == 2.0
    # the subtask-only control: only the subtask instruction
    bb2 = ExtrasBackbone()
    pol2 = LexiconVLAPolicy(bb2, ScriptedPlanner([steps("approach")]), None, {"no_codebooks": True})
    pol2.reset(context())
    drive(pol2, 1)
    assert bb2.seen[0][1] == {"subtask_instruction": "approach the cube"}
    assert pol.describe()["conditioning"] == "extras"


def test_missing_adapter_is_one_line(tmp_path):
    with pytest.raises(LexibenchError, match="no scene-aware adapter"):
        LexiconVLAWrapper().wrap(FakeBackbone(), ScriptedPlanner([steps("a")]), {"adapter": str(tmp_path / "none")})


@pytest.mark.slow  # loads the frozen image and text encoders (about 10 s alone, a minute on a busy machine)
def test_real_adapter_checkpoint_retrieves_codes(tmp_path):
    """An (untrained) adapter and codebook checkpoint, loaded the way `run --lexicon` loads them."""
    import torch

    from lexibench_plugins.lexicon.adapter import AdapterConfig, SceneAwareAdapter, save_adapter
    from lexibench_plugins.lexicon.vqaa.checkpoint import save_checkpoint
    from lexibench_plugins.lexicon.vqaa.model import VQAA
    from tests.lexicon.vqaa_helpers import tiny_config

    torch.manual_seed(0)
    vcfg = tiny_config("default")
    save_checkpoint(tmp_path / "vqaa", VQAA(vcfg), {})
    acfg = AdapterConfig(global_codebook_size=vcfg.global_codebook_size,
                         detail_codebook_size=vcfg.detail_codebook_size, num_detail_codes=vcfg.num_detail_codes,
                         dim=32, layers=1, heads=2)
    save_adapter(tmp_path / "adapter", SceneAwareAdapter(acfg), {"lexicon": str(tmp_path / "vqaa")})
    bb = FakeBackbone()
    pol = LexiconVLAWrapper().wrap(bb, ScriptedPlanner([steps("approach", "grasp")], ["NEXT"]),
                                   {"adapter": str(tmp_path / "adapter")})
    pol.reset(context())
    rng = np.random.default_rng(0)
    obs = Obs()
    for k in range(4):
        o = obs()
        o.cameras = {c: {"rgb": rng.integers(0, 255, (128, 128, 3), dtype=np.uint8)} for c in ("front", "wrist")}
        a = pol.act(o)
    codes = bb.calls[-1][2]
    assert 0 <= codes.global_index < vcfg.global_codebook_size
    assert len(codes.detail_indices) == vcfg.num_detail_codes
    assert tuple(codes.global_code.shape) == (vcfg.code_dim,)
    assert tuple(codes.detail_codes.shape) == (vcfg.num_detail_codes, vcfg.code_dim)
    assert a.info["codes"]["key"] == [1, "grasp the cube"]
    assert pol.describe()["retriever"]["adapter"] == str(tmp_path / "adapter")


def test_cli_lexicon_without_an_adapter_is_one_line(td_env, tmp_path):
    from tests.helpers import lexibench, write_suite

    write_suite(tmp_path / "suites", episodes=1, seeds=(0,))
    env = {**td_env, "LEXIBENCH_PLUGINS": "testdouble,lexicon,planners"}
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--lexicon", "--out", str(tmp_path / "run"),
                  env=env, cwd=str(tmp_path))
    assert r.returncode != 0 and "backbone 'oracle' is not a trainable keyframe model" in r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1

"""The reference planner (offline PLAN, keyframe-count MONITOR) and the PLAN/MONITOR reply validation."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lexibench.errors import LexibenchError
from lexibench.interfaces import Decision, EpisodeContext, Observation, Subtask, TaskSpec
from lexibench_plugins.planners import prompts
from lexibench_plugins.planners.reference import ReferencePlanner, decompose_instruction, repetition_count


class FakeMS:
    """An MSTask stand-in (static phases)."""

    phases = ("approach", "grasp", "lift", "transfer", "place")
    phase_objects = ("ball", "ball", "ball", "ball", "hoop")


def ctx(name="basketball_in_hoop", sim_task="BasketballInHoop-v1", instruction="put the ball in the hoop"):
    return EpisodeContext(task=TaskSpec(name=name, sim_task=sim_task, split="seen"), instruction=instruction,
                          env_seed=3, episode_key="k", max_keyframes=25)


def planner_with_fake_task(monkeypatch, **kw):
    p = ReferencePlanner(**kw)
    monkeypatch.setattr(p, "_ms_task", lambda sim_task: FakeMS() if sim_task == "BasketballInHoop-v1" else None)
    return p


OBS = Observation("put the ball in the hoop", 0)


def test_reference_sequence_is_the_plan(monkeypatch):
    p = planner_with_fake_task(monkeypatch)
    p.reset(ctx())
    plan = p.plan("put the ball in the hoop", OBS, {})
    assert [s.action for s in plan] == list(FakeMS.phases)
    assert all(s.instruction and s.instruction == s.instruction.lower() for s in plan)
    assert "ball" in plan[0].instruction and "hoop" in plan[-1].instruction
    # an extension plans only what the completed steps leave
    rest = p.plan("put the ball in the hoop", OBS, {"extend": True, "completed": plan[:3]})
    assert [s.action for s in rest] == ["transfer", "place"]
    assert p.plan("x", OBS, {"extend": True, "completed": plan}) == []


def test_label_style_is_the_policies_training_wording(monkeypatch):
    from lexibench_plugins.backbones.samples import subtask_instruction

    p = planner_with_fake_task(monkeypatch, style="label")
    p.reset(ctx())
    plan = p.plan("put the ball in the hoop", OBS, {})
    assert [s.instruction for s in plan] == [subtask_instruction(a, o) for a, o in
                                             zip(FakeMS.phases, FakeMS.phase_objects)]
    assert plan[0].instruction == "approach the ball" and plan[-1].instruction == "place the hoop"


def test_without_reference_the_instruction_is_decomposed(monkeypatch):
    p = planner_with_fake_task(monkeypatch)
    p.reset(ctx(name="reach", sim_task="Reach-v0", instruction="reach the red point"))
    assert [s.action for s in p.plan("reach the red point", OBS, {})] == ["approach"]
    assert not p.switch_prior()  # only one prior available


def test_prior_switch_changes_the_decomposition(monkeypatch):
    p = planner_with_fake_task(monkeypatch)
    p.reset(ctx(instruction="stack the ball on the hoop"))
    before = [s.action for s in p.plan("press the red button", OBS, {})]
    assert p.switch_prior()
    after = [s.action for s in p.plan("press the red button", OBS, {})]
    assert before == list(FakeMS.phases) and after == ["approach", "press"]
    p.reset(ctx())
    assert p.prior == "reference"  # every episode starts from the configured prior


@pytest.mark.parametrize("instruction, labels", [
    ("put the red cube on the plate", ["approach", "grasp", "lift", "transfer", "place"]),
    ("open the top drawer", ["approach", "grasp", "pull"]),
    ("close the drawer", ["approach", "push"]),
    ("press the blue button", ["approach", "press"]),
    ("insert the peg into the hole", ["approach", "grasp", "lift", "transfer", "pose-adjust", "insert"]),
    ("hang the mug on the rack", ["approach", "grasp", "lift", "transfer", "hang"]),
    ("wipe the desk", ["approach", "grasp", "wipe"]),
])
def test_decomposition_rules(instruction, labels):
    got, objects = decompose_instruction(instruction)
    assert got == labels and len(objects) == len(labels)


def test_repetition_count_is_obeyed():
    assert repetition_count("stack 3 blocks") == 3 and repetition_count("place two cups on the holder") == 2
    assert repetition_count("pick up the cube") == 1
    labels, objects = decompose_instruction("place two cups on the cup holder")
    assert labels == ["approach", "grasp", "lift", "transfer", "place"] * 2
    assert objects[0] == "cups" and objects[4] == "cup holder"


def test_monitor_advances_after_the_expected_keyframes(monkeypatch):
    p = planner_with_fake_task(monkeypatch, keyframes_per_subtask=2)
    p.reset(ctx())
    plan = [Subtask("a", "approach")]
    assert p.monitor(OBS, plan, 0, "heartbeat", {"elapsed_keyframes": 1}).decision == Decision.CONTINUE
    assert p.monitor(OBS, plan, 0, "heartbeat", {"elapsed_keyframes": 2}).decision == Decision.NEXT


def _grip(open_, fingers):
    return Observation("put the ball in the hoop", 3, proprio={"gripper_open": open_,
                                                               "finger_positions": np.array(fingers, np.float32)})


def test_grasp_check_retries_a_grasp_closed_on_nothing(monkeypatch):
    plan = [Subtask(f"{a} it", a) for a in FakeMS.phases]  # approach, grasp, lift, transfer, place
    empty, held, opened = _grip(False, [0.0, 0.00005]), _grip(False, [0.0042, 0.0042]), _grip(True, [0.04, 0.04])
    off = planner_with_fake_task(monkeypatch)
    on = planner_with_fake_task(monkeypatch, grasp_check=True)
    for p in (off, on):
        p.reset(ctx())
    state = {"elapsed_keyframes": 1}
    # off (the default): keyframe counts only, whatever the fingers say
    assert off.monitor(empty, plan, 2, "heartbeat", state).decision == Decision.NEXT
    # on: a closed hand holding nothing on a step after the grasp -> back to the grasp's approach
    d = on.monitor(empty, plan, 3, "heartbeat", state)
    assert (d.decision, d.target) == (Decision.RETRY, 0) and "closed on nothing" in d.reason
    assert on.monitor(empty, plan, 1, "gripper_change", state).target == 0  # the grasp itself missed
    # holding the thinnest demo object (8.4 mm), an open hand, or no grasp yet: the keyframe rule
    assert on.monitor(held, plan, 3, "heartbeat", state).decision == Decision.NEXT
    assert on.monitor(opened, plan, 4, "prolonged_execution", state).decision == Decision.NEXT
    assert on.monitor(empty, plan, 0, "heartbeat", state).decision == Decision.NEXT
    assert on.monitor(OBS, plan, 3, "heartbeat", state).decision == Decision.NEXT  # no finger readings
    # a grasp with no approach before it is retried itself
    assert on.monitor(empty, plan[1:], 2, "heartbeat", state).target == 0
    assert on.describe()["grasp_check"] is True and "grasp_check" not in off.describe()
    with pytest.raises(LexibenchError, match="grasp_check"):
        ReferencePlanner(grasp_check="yes")
    with pytest.raises(LexibenchError, match="empty_grip_width"):
        ReferencePlanner(empty_grip_width=0.1)


def test_phrasing_cache_is_used_first(tmp_path, monkeypatch):
    pytest.importorskip("lexibench_plugins.lexicon.dataset.describe")
    rows = [{"task": "basketball_in_hoop", "label": "grasp", "object": "ball",
             "descriptions": {"short": "Take hold of the ball."}, "id": "bb/1"}]
    f = tmp_path / "phrasings.json"
    f.write_text(json.dumps(rows))
    p = planner_with_fake_task(monkeypatch, phrasings=str(f))
    p.reset(ctx())
    plan = p.plan("put the ball in the hoop", OBS, {})
    assert plan[1].instruction == "take hold of the ball"
    with pytest.raises(LexibenchError, match="does not exist"):
        ReferencePlanner(phrasings=str(tmp_path / "missing.json"))


def test_bad_options():
    with pytest.raises(LexibenchError):
        ReferencePlanner(prior="magic")
    with pytest.raises(LexibenchError):
        ReferencePlanner(keyframes_per_subtask=0)


# ------------------------------------------------------------------ reply validation
PHRASINGS = [("approach", "move toward the red cube"), ("grasp", "grasp the red cube")]


def test_plan_reply_forms():
    text = json.dumps({"plan": [{"action": "approach", "phrasing_id": 0},
                                {"action": "grasp", "phrasing_id": 1, "substitute": {"red": "blue"}},
                                {"action": "lift", "instruction": "Lift the blue cube."}]})
    plan = prompts.parse_plan_reply(text, PHRASINGS)
    assert [s.instruction for s in plan] == ["move toward the red cube", "grasp the blue cube", "lift the blue cube"]
    assert prompts.parse_plan_reply("```json\n" + text + "\n```", PHRASINGS) == plan


@pytest.mark.parametrize("text", [
    "not json", "[]", json.dumps({"steps": []}), json.dumps({"plan": [{"action": "fly", "instruction": "fly"}]}),
    json.dumps({"plan": [{"action": "grasp", "phrasing_id": 7}]}), json.dumps({"plan": [{"action": "grasp"}]}),
    json.dumps({"plan": [{"action": "grasp", "phrasing_id": True}]}),
])
def test_plan_reply_malformed(text):
    with pytest.raises(prompts.ReplyError):
        prompts.parse_plan_reply(text, PHRASINGS)


def test_monitor_reply_forms():
    d = prompts.parse_monitor_reply('{"decision": "retry", "index": 1, "reason": "the cube slipped"}', 3)
    assert d.decision == Decision.RETRY and d.target == 1 and d.reason == "the cube slipped"
    long = prompts.parse_monitor_reply(json.dumps({"decision": "NEXT", "reason": " ".join(["w"] * 30)}), 3)
    assert len(long.reason.split()) == 12 and long.target is None


@pytest.mark.parametrize("text", ['{"decision": "JUMP"}', '{"decision": "NEXT", "index": 9}', '{"reason": "x"}',
                                  '{"decision": "NEXT", "reason": 3}', "{", '"NEXT"'])
def test_monitor_reply_malformed(text):
    with pytest.raises(prompts.ReplyError):
        prompts.parse_monitor_reply(text, 3)


def test_prompts_carry_the_papers_parts():
    sys_plan = prompts.plan_system_prompt()
    assert "soft prior" in sys_plan and '"plan"' in sys_plan and all(a in sys_plan for a in prompts.ATOMIC_ACTIONS)
    user = prompts.plan_user_prompt("t", "do it", ["approach"], PHRASINGS, "repetition count: 2")
    assert "[1] grasp: grasp the red cube" in user and "repetition count: 2" in user
    mon = prompts.monitor_user_prompt("t", "do it", False, 5, [Subtask("a", "approach"), Subtask("b", "grasp")], 1,
                                      "prolonged_execution", final=True)
    assert "[1] grasp: b  <-- CURRENT" in mon and "gripper: closed" in mon and "EXTEND" in mon
    assert all(s in prompts.monitor_system_prompt() for s in prompts.SKILLS)


def test_sequential_clauses_are_decomposed_one_by_one():
    labels, objects = decompose_instruction("push the red button, then the green button")
    assert labels == ["approach", "press", "approach", "press"]
    assert objects == ["red button", "red button", "green button", "green button"]
    labels, _ = decompose_instruction("open the drawer and then put the cube in it")
    assert labels == ["approach", "grasp", "pull", "approach", "grasp", "lift", "transfer", "place"]

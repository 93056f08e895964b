"""Training conditioned as the scheduler runs: the scheduler replayed on demos (``lexicon.segmentation``),
the samples' segments, code history and retrieval observations (``lexicon.codes.segment_samples``)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import torch

from lexibench.errors import LexibenchError
from lexibench.interfaces import SUBTASK_INFO, EpisodeContext, KeyframeAction, Policy, Subtask, TaskSpec
from lexibench_plugins.backbones.samples import Conditioning, history_indices, make_batch, synthetic_samples
from lexibench_plugins.lexicon import codes
from lexibench_plugins.lexicon.scheduler import SchedulerConfig
from lexibench_plugins.lexicon.segmentation import (_DemoPlan, agreement, demo_observations, scheduled_steps,
                                                    segment_starts)
from lexibench_plugins.lexicon.wrapper import LexiconVLAPolicy
from lexibench_plugins.planners.reference import ReferencePlanner

PHASES = ["approach", "grasp", "lift", "transfer", "place", "rotate"]
OBJECTS = ["jar_lid", "jar_lid", "jar_lid", "jar", "jar", "jar_lid"]


def _demo(gripper=(1, 1, 0, 0, 0, 0, 0), seed=0):
    """A close_jar-like demo: 6 keyframes, the gripper closes with the grasp, the arm always moves."""
    k = len(PHASES)
    rng = np.random.default_rng(seed)
    tcp = np.cumsum(np.full((k + 1, 3), 0.05), axis=0)
    proprio = {"gripper_open": np.asarray(gripper, np.float32), "tcp_position": tcp.astype(np.float32),
               "joint_positions": np.cumsum(np.full((k + 1, 7), 0.1), axis=0).astype(np.float32)}
    rgb = (rng.random((k, 8, 8, 3)) * 255).astype(np.uint8)
    return SimpleNamespace(task="close_jar", env_seed=seed, instruction="close the red jar", phases=PHASES,
                           objects=OBJECTS, keyframe_ends=np.arange(1, k + 1) * 10, proprio=proprio,
                           observations={"front": {"rgb": rgb}, "wrist": {"rgb": rgb[:, ::-1].copy()}})


def test_the_default_scheduler_holds_a_subtask_until_a_trigger():
    steps = scheduled_steps(_demo(), ReferencePlanner())
    # keyframe 1 (the grasp) is chosen while "approach" is held; the gripper closing after it
    # triggers NEXT; the heartbeat (3 keyframes) gives the next NEXT
    assert steps.tolist() == [0, 0, 1, 1, 1, 2]
    assert segment_starts(steps).tolist() == [0, 0, 2, 2, 2, 5]
    assert scheduled_steps(_demo(), ReferencePlanner(), SchedulerConfig(heartbeat_keyframes=1)).tolist() == \
        list(range(len(PHASES)))
    a = agreement([steps])
    assert a["own_phase"] == pytest.approx(1 / 6) and a["keyframes_per_segment"] == 2.0


class _Backbone(Policy):
    def reset(self, context):
        pass

    def act(self, observation):
        return KeyframeAction(np.zeros(3), [1, 0, 0, 0], True)

    def act_with_codes(self, observation, subtask_instruction, codes_, history):
        self.history = len(history)
        return KeyframeAction(np.zeros(3), [1, 0, 0, 0], True)


@pytest.mark.parametrize("options", [{}, {"heartbeat_keyframes": 1}, {"heartbeat_keyframes": 2, "inactivity_steps": 1}])
def test_the_replay_is_what_the_wrapper_does_at_evaluation(options):
    demo = _demo()
    retrievals = []

    def retriever(observation, instruction):
        retrievals.append(observation.keyframe_index)
        return 0, [0], np.zeros(2), np.zeros((1, 2))

    steps = [Subtask(instruction=f"{a} {o}", action=a, object=o) for a, o in zip(PHASES, OBJECTS)]
    backbone = _Backbone()
    wrapper = LexiconVLAPolicy(backbone, _DemoPlan(steps, ReferencePlanner()), retriever, options)
    task = TaskSpec(name="close_jar", sim_task="Unknown-v0", split="seen", instruction=demo.instruction)
    wrapper.reset(EpisodeContext(task=task, instruction=demo.instruction, env_seed=0, episode_key="k",
                                 max_keyframes=25))
    active, history = [], []
    for obs in demo_observations(demo)[:-1]:
        active.append(wrapper.act(obs).info[SUBTASK_INFO]["index"])
        history.append(backbone.history)
    replay = scheduled_steps(demo, ReferencePlanner(), SchedulerConfig.from_options(options))
    assert active == replay.tolist()
    assert retrievals == sorted(set(segment_starts(replay).tolist()))
    # the code history the wrapper passes: one code per earlier segment, as history_indices gives it
    s = synthetic_samples(len(PHASES), 16)
    s.demo_id[:] = 0
    s.keyframe[:] = np.arange(len(PHASES))
    h = history_indices(s, 25, segment_starts(replay))
    assert [int((row >= 0).sum()) for row in h] == history


@pytest.fixture
def two_demos(monkeypatch):
    demos = [_demo(seed=0), _demo(seed=1)]
    monkeypatch.setattr(codes, "sample_demos", lambda samples: demos)
    s = synthetic_samples(12, 32)
    s.instructions = ["close the red jar"]
    s.demo_id[:] = np.repeat([0, 1], 6)
    s.keyframe[:] = np.tile(np.arange(6), 2)
    s.subtask_id[:] = np.tile(np.arange(6), 2)
    s.subtasks = [f"{a} the {o}" for a, o in zip(PHASES, OBJECTS)]
    return s, demos


def test_samples_follow_the_scheduled_segments(two_demos):
    s, demos = two_demos
    cond = codes.segment_samples(s, Conditioning(), demos)
    assert cond.segment_step.tolist() == [0, 0, 1, 1, 1, 2] * 2
    assert cond.segment_start.tolist() == [0, 0, 2, 2, 2, 5, 6, 6, 8, 8, 8, 11]
    codes.planner_wording(s, cond, demos)
    texts = [cond.subtask_texts[i] for i in cond.subtask_choice[:, 0]]
    assert texts[0] == texts[1] != texts[2] == texts[3] == texts[4] != texts[5]
    codes.label_wording(s, cond := codes.segment_samples(s, Conditioning(), demos))
    assert [s.subtasks[i] for i in cond.subtask_choice[:6, 0]] == [s.subtasks[j] for j in (0, 0, 1, 1, 1, 2)]
    # each segment's rows share a history of the earlier segments' first rows
    h = history_indices(s, 25, cond.segment_start)
    assert h[2].tolist()[:2] == [0, -1] and h[4].tolist()[:2] == [0, -1] and h[5].tolist()[:3] == [0, 2, -1]
    assert h[8].tolist()[:2] == [6, -1]
    keyframe = codes.segment_samples(s, Conditioning(), demos, "keyframe")
    assert keyframe.segment_step is None and keyframe.segment_start is None


def test_retrieval_uses_the_segments_first_observation(two_demos, monkeypatch):
    import lexibench_plugins.lexicon.adapter as adapter_mod
    import lexibench_plugins.lexicon.vqaa.api as api

    s, demos = two_demos
    cfg = SimpleNamespace(use_global=True, use_detail=False, num_detail_codes=1, cameras=("front",))
    monkeypatch.setattr(adapter_mod, "load_adapter", lambda path: (SimpleNamespace(config=cfg), {"lexicon": "lex"}))
    monkeypatch.setattr(api.FrozenLexicon, "load", classmethod(lambda cls, p: SimpleNamespace(
        codebooks=lambda: (torch.arange(512.0).reshape(256, 2), torch.zeros(1, 2)))))
    seen_images = []

    class Retriever:
        def __init__(self, model, lex):
            pass

        def visual_tokens(self, images):
            seen_images.extend(images)
            return torch.tensor([int(im["front"][0, 0, 0]) for im in images])

        def indices(self, visual, texts):
            return visual.clone(), None

    monkeypatch.setattr(adapter_mod, "CodeRetriever", Retriever)
    cond = codes.segment_samples(s, Conditioning(), demos)
    cond = codes.retrieved_conditioning(s, "adapter", cond, demos=demos)
    assert len(seen_images) == 6  # one retrieval per segment, not per keyframe
    for r in range(len(s)):
        first = int(cond.segment_start[r])
        want = int(demos[int(s.demo_id[r])].observations["front"]["rgb"][int(s.keyframe[first])][0, 0, 0])
        assert cond.global_index[r].tolist() == [want] * cond.global_index.shape[1]
    rng = np.random.default_rng(0)
    from lexibench_plugins.backbones.base import BackboneConfig

    batch = make_batch(s, np.arange(6), BackboneConfig(), np.zeros((1, 384), np.float32), rng, cond,
                       history_indices(s, 25, cond.segment_start))
    assert batch["code_history_mask"].sum(1).tolist() == [0, 0, 1, 1, 1, 2]


def test_bad_segment_options_are_one_line_errors():
    with pytest.raises(LexibenchError, match="unknown scheduler option"):
        codes.check_segments("scheduled", {"heartbeat": 1})
    with pytest.raises(LexibenchError, match="non-negative"):
        codes.check_segments("scheduled", {"heartbeat_keyframes": -1})
    with pytest.raises(LexibenchError, match="drop them"):
        codes.check_segments("keyframe", {"heartbeat_keyframes": 1})
    assert codes.check_segments("scheduled", {"heartbeat_keyframes": 1}) == {"heartbeat_keyframes": 1}
    with pytest.raises(LexibenchError, match="per-keyframe proprioception"):
        demo_observations(SimpleNamespace(task="t", env_seed=0, instruction="", keyframe_ends=[1, 2], proprio={}))


def test_analyze_segments_reads_demo_files(tmp_path):
    import json

    from tests.test_bad_input_battery import invoke
    from lexibench_plugins.maniskill.demos import Demo, write_demos

    d = _demo()
    demo = Demo(task="close_jar", sim_task="CloseJar-v1", env_seed=1, instruction=d.instruction, variation=0,
                success=True, state={"q": np.zeros((61, 2), np.float32)}, keyframe_ends=d.keyframe_ends,
                phases=PHASES, objects=OBJECTS, statuses=["reached"] * 6,
                actions={"position": np.zeros((6, 3))}, proprio=d.proprio)
    write_demos(tmp_path / "close_jar.h5", [demo, demo])
    code, text = invoke(["analyze", "segments", "--demos", str(tmp_path), "--json"])
    assert code == 0, text
    rows = json.loads(text)
    assert rows[-1]["task"] == "all" and rows[0]["own_phase"] == pytest.approx(1 / 6)
    code, text = invoke(["analyze", "segments", "--demos", str(tmp_path), "--scheduler-option", "heartbeat_keyframes=1"])
    assert code == 0 and text.splitlines()[-1].split()[2] == "100"
    code, text = invoke(["analyze", "segments", "--demos", str(tmp_path), "--scheduler-option", "heartbeat=1"])
    assert code == 2 and "unknown scheduler option" in text and text.count("\n") == 1, text

"""Rollout videos: which episodes are recorded, captions, MP4 files, and no cost when off."""

from __future__ import annotations

import json
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest

from lexibench.errors import LexibenchError
from lexibench.hookspecs import hookimpl
from lexibench.interfaces import KeyframeAction
from lexibench.protocol import EpisodeKey, RunConfig, WorkItem, pending_items
from lexibench.store import read_records
from lexibench.video import (KEEP_ALWAYS, KEEP_IF_FAILED, EpisodeRecorder, RecordedItem, RecordingRequest,
                             caption_lines, captioned_frame, encode_mp4, mark_items, probe_video, save_video,
                             step_captions, video_relpath)

from .helpers import lexibench, write_suite

LEXICON_INFO = [
    {"subtask": {"index": 0, "instruction": "grasp the red cube", "action": "Pick"},
     "monitor": {"decision": "NEXT", "reason": "subtask 0 looks done", "trigger": "subtask_end", "step": 1}},
    {"subtask": {"index": 1, "instruction": "move it to the green sphere", "action": "Place"}},
    {"subtask": {"index": 1, "instruction": "move it to the green sphere", "action": "Place"},
     "monitor": {"decision": "RETRY", "reason": "the cube slipped", "trigger": "execution_failed", "step": 3}},
]


# ----------------------------------------------------------------------------- captions

def test_caption_shows_subtask_action_keyframe_and_monitor_decision():
    lines = caption_lines("pick up the cube", 3, LEXICON_INFO[2], LEXICON_INFO[2]["monitor"], "reached")
    assert lines == ["task: pick up the cube", "keyframe 3 (reached)",
                     "subtask 1: move it to the green sphere [Place]",
                     "monitor: RETRY after execution_failed (step 3)", "reason: the cube slipped"]


def test_caption_without_lexicon_info_shows_dashes():
    lines = caption_lines("push the cube", 0, None, None)
    assert lines == ["task: push the cube", "keyframe 0", "subtask: - [-]", "monitor: -", "reason: -"]
    # an expert's own info (no subtask/monitor keys) also shows dashes
    assert caption_lines("x", 2, {"phase": "grasp"}, None)[2:] == ["subtask: - [-]", "monitor: -", "reason: -"]


def test_step_captions_follow_the_decision_log_and_keep_the_latest_monitor_decision():
    steps = [{"status": "reached", "info": i} for i in LEXICON_INFO]
    caps = step_captions("pick up the cube", steps)
    assert len(caps) == 4 and caps[0][1] == "keyframe 0"
    assert caps[1][2:4] == ["subtask 0: grasp the red cube [Pick]", "monitor: NEXT after subtask_end (step 1)"]
    # keyframe 2 carries no decision: the caption keeps the latest one (made at step 1)
    assert caps[2][2:4] == ["subtask 1: move it to the green sphere [Place]", "monitor: NEXT after subtask_end (step 1)"]
    assert caps[3][3:] == ["monitor: RETRY after execution_failed (step 3)", "reason: the cube slipped"]


def test_captioned_frame_has_even_dimensions_and_keeps_the_image():
    frame = np.full((101, 75, 3), 200, dtype=np.uint8)
    out = captioned_frame(frame, caption_lines("t", 1, None, None))
    assert out.shape[0] % 2 == 0 and out.shape[1] % 2 == 0 and out.shape[0] > 101 and out.dtype == np.uint8
    assert np.array_equal(out[:101, :75], frame)
    band = out[101:]
    assert (band > 200).any(), "the caption text is drawn in the band"
    with pytest.raises(LexibenchError):
        captioned_frame(np.zeros((4, 4)), ["x"])


def test_mp4_round_trip_is_h264_yuv420p_with_every_frame(tmp_path):
    frames = [captioned_frame(np.full((48, 64, 3), 20 * i, dtype=np.uint8), [f"frame {i}"]) for i in range(7)]
    data = encode_mp4(frames, fps=5)
    p = tmp_path / "v.mp4"
    p.write_bytes(data)
    info = probe_video(p)
    h, w = frames[0].shape[:2]
    assert info["codec"] == "h264" and info["pix_fmt"] == "yuv420p"
    assert (info["width"], info["height"]) == (w, h) and info["frames"] == 7
    assert data[4:8] == b"ftyp"
    # +faststart: the index (moov) comes before the media data (mdat)
    assert data.index(b"moov") < data.index(b"mdat")
    with pytest.raises(LexibenchError, match="even"):
        encode_mp4([np.zeros((5, 6, 3), np.uint8)])
    (tmp_path / "bad.mp4").write_bytes(b"not a video")
    with pytest.raises(LexibenchError):
        probe_video(tmp_path / "bad.mp4")


# ----------------------------------------------------------------------------- which episodes

def _config(tmp_path, episodes=3, seeds=(0, 1)):
    from lexibench.protocol import ArmConfig
    from lexibench.suite import load_suite_file

    suite = load_suite_file(write_suite(tmp_path, episodes=episodes, seeds=seeds))
    arms = [ArmConfig("a", "oracle"), ArmConfig("b", "oracle")]
    return RunConfig(suite, tuple(seeds), episodes, arms, "testdouble")


def test_first_k_episodes_of_every_task_in_plan_order_for_every_arm(tmp_path):
    cfg = _config(tmp_path)
    items = pending_items(cfg, [])
    marked = mark_items(cfg, items, RecordingRequest(first=2))
    rec = [(it.arm, str(it.key)) for it in marked if isinstance(it, RecordedItem)]
    expected = [(arm, f"{task}/0/{e}") for arm in ("a", "b") for task in ("reach", "grasp") for e in (0, 1)]
    assert sorted(rec) == sorted(expected)
    assert all(it.keep == KEEP_ALWAYS for it in marked if isinstance(it, RecordedItem))
    # K larger than the episodes of a task records them all; K = 0 records none
    assert all(isinstance(it, RecordedItem) for it in mark_items(cfg, items, RecordingRequest(first=99)))
    assert mark_items(cfg, items, RecordingRequest(first=0)) == items
    assert mark_items(cfg, items, None) == items
    # a resumed run marks the same keys among what is left
    left = [it for it in items if str(it.key) != "reach/0/0"]
    assert {str(i.key) for i in mark_items(cfg, left, RecordingRequest(first=2)) if isinstance(i, RecordedItem)} == {
        "reach/0/1", "grasp/0/0", "grasp/0/1"}


def test_record_failures_records_every_episode_and_keeps_failed_ones(tmp_path):
    cfg = _config(tmp_path)
    marked = mark_items(cfg, pending_items(cfg, []), RecordingRequest(first=1, failures=True))
    assert all(isinstance(it, RecordedItem) for it in marked)
    keeps = {(it.arm, str(it.key)): it.keep for it in marked}
    assert keeps[("a", "reach/0/0")] == KEEP_ALWAYS and keeps[("a", "reach/0/1")] == KEEP_IF_FAILED
    assert sum(k == KEEP_ALWAYS for k in keeps.values()) == 4  # 2 tasks x 2 arms


def test_recorded_items_survive_pickling_to_worker_processes():
    item = RecordedItem("a", EpisodeKey("reach", 0, 1), KEEP_IF_FAILED, 4)
    back = pickle.loads(pickle.dumps(item))
    assert isinstance(back, RecordedItem) and isinstance(back, WorkItem)
    assert (back.arm, back.key, back.keep, back.fps) == ("a", EpisodeKey("reach", 0, 1), KEEP_IF_FAILED, 4)


def test_bad_recording_request_is_one_clear_error():
    with pytest.raises(LexibenchError):
        RecordingRequest(first=-1)


def test_video_paths_name_the_arm_and_the_episode_key():
    assert video_relpath("LexiconVLA (bridgevla)", "pick_cube/0/3") == "videos/lexiconvla-bridgevla/pick_cube_0_3.mp4"


# ----------------------------------------------------------------------------- recording with a rendering test double

class _FrameSimPlugin:
    """A test-double simulator that renders: every call is counted."""

    @hookimpl
    def register_simulators(self, register):
        from lexibench_testdouble import PointSim

        class FrameSim(PointSim):
            name = "framesim"
            renders = 0
            sink_sets = 0

            def __init__(self, fail_render: bool = False, **kw):
                super().__init__(**kw)
                self.fail_render = fail_render
                self.sink = None

            def render_frame(self):
                type(self).renders += 1
                if self.fail_render:
                    raise RuntimeError("no renderer")
                img = np.zeros((32, 48, 3), dtype=np.uint8)
                img[..., 0] = 40 * self.k
                return img

            def set_frame_sink(self, sink):
                type(self).sink_sets += 1
                self.sink = sink

            def step(self, action):
                if self.sink is not None:  # two frames "during execution" of each keyframe
                    self.sink(self.render_frame())
                    self.sink(self.render_frame())
                return super().step(action)

        register("framesim", FrameSim)
        _FrameSimPlugin.cls = FrameSim


@pytest.fixture
def frame_registry(td_env):
    from lexibench.plugins import Registry, load_plugin_manager

    reg = Registry(*load_plugin_manager(extra_plugins=[("framesim", _FrameSimPlugin())]))
    cls = _FrameSimPlugin.cls
    cls.renders = cls.sink_sets = 0
    return reg, cls


def _run(tmp_path, registry, recording, sim_options=None, episodes=2, backbone="oracle", backbone_options=None):
    from lexibench.evaluate import evaluate
    from lexibench.executors import SerialExecutor
    from lexibench.protocol import ArmConfig
    from lexibench.suite import load_suite_file

    tmp_path.mkdir(parents=True, exist_ok=True)
    suite = load_suite_file(write_suite(tmp_path, episodes=episodes, seeds=(0,)))
    cfg = RunConfig(suite, (0,), episodes, [ArmConfig("oracle", backbone, backbone_options or {})], "framesim",
                    sim_options or {})
    out = tmp_path / "run"
    evaluate(cfg, out, show_progress=False, executor=SerialExecutor(registry), registry=registry,
             recording=recording)
    return out, read_records(out / "episodes.jsonl")


def test_recording_off_renders_nothing(tmp_path, frame_registry):
    registry, cls = frame_registry
    _, recs = _run(tmp_path, registry, None)
    assert len(recs) == 4 and cls.renders == 0 and cls.sink_sets == 0
    assert not any("video" in r for r in recs) and not (tmp_path / "run" / "videos").exists()
    _, recs = _run(tmp_path / "zero", registry, RecordingRequest(first=0))
    assert cls.renders == 0 and cls.sink_sets == 0


def test_recorded_episode_frames_and_captions_follow_its_steps(tmp_path, frame_registry):
    registry, cls = frame_registry
    out, recs = _run(tmp_path, registry, RecordingRequest(first=1))
    with_video = [r for r in recs if r.get("video")]
    assert sorted(r["key"] for r in with_video) == ["grasp/0/0", "reach/0/0"]
    for r in with_video:
        path = out / r["video"]
        assert path.exists() and r["video"] == video_relpath("oracle", r["key"])
        info = probe_video(path)
        # one frame after reset, two during and one after every keyframe
        assert info["frames"] == r["video_frames"] == 1 + 3 * r["keyframes"]
        assert info["codec"] == "h264" and info["width"] % 2 == 0 and info["height"] % 2 == 0
    assert not list(out.glob("videos/**/.*.tmp"))
    assert cls.renders == sum(1 + 3 * r["keyframes"] for r in with_video)


def test_recorder_captions_equal_the_record_decision_log(td_env):
    """Frames ending each keyframe carry step_captions(record) (a policy with LexiconVLA info)."""
    from lexibench.protocol import EpisodeKey as K
    from lexibench.runner import run_episode
    from lexibench.interfaces import Policy, TaskSpec
    from lexibench_testdouble import PointSim

    class Sim(PointSim):
        def render_frame(self):
            return np.zeros((16, 16, 3), np.uint8)

    class Lexical(Policy):
        def reset(self, context):
            self.k = 0

        def act(self, obs):
            info = LEXICON_INFO[self.k]
            self.k += 1
            return KeyframeAction([0.5, 0.5, 0.5], [1, 0, 0, 0], True, info=info)

    task = TaskSpec("reach", "Reach-v0", "seen", instruction="reach the point", max_keyframes=3)
    rec = EpisodeRecorder()
    record = run_episode(Sim(), Lexical(), task, K("reach", 0, 0), 7, "arm", recorder=rec)
    assert record["reason"] == "timeout" and record["keyframes"] == 3
    # frames: after reset, after keyframe 1, 2, 3 (this double samples nothing in between)
    assert rec.captions == step_captions(record["instruction"], record["steps"])
    assert rec.captions[3][3] == "monitor: RETRY after execution_failed (step 3)"


def test_record_failures_keeps_only_failed_videos_beyond_the_first(tmp_path, frame_registry):
    registry, cls = frame_registry
    # with this noise some oracle episodes miss the 2 cm target and some hit it
    out, recs = _run(tmp_path, registry, RecordingRequest(first=0, failures=True), episodes=6,
                     backbone_options={"noise": 0.012})
    failed = {r["key"] for r in recs if not r["success"]}
    assert failed and len(failed) < len(recs), "the noise level must give both outcomes"
    assert {r["key"] for r in recs if r.get("video")} == failed
    assert cls.renders == sum(1 + 3 * r["keyframes"] for r in recs)  # every episode was recorded


def test_a_rendering_error_never_changes_the_outcome(tmp_path, frame_registry):
    registry, _ = frame_registry
    _, plain = _run(tmp_path / "a", registry, None)
    _, recs = _run(tmp_path / "b", registry, RecordingRequest(first=5), sim_options={"fail_render": True})
    assert [(r["key"], r["success"], r["reason"]) for r in sorted(recs, key=lambda r: r["key"])] == [
        (r["key"], r["success"], r["reason"]) for r in sorted(plain, key=lambda r: r["key"])]
    assert all("no renderer" in r["video_error"] and "video" not in r for r in recs)


def test_simulator_without_a_video_camera_writes_no_video(td_env, tmp_path):
    write_suite(tmp_path / "suites", episodes=1, seeds=(0,))
    out = tmp_path / "run"
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--out", str(out), "--quiet",
                  "--record-video", "1", env=td_env)
    assert r.returncode == 0, r.stderr
    recs = read_records(out / "episodes.jsonl")
    assert len(recs) == 2 and not any(rec.get("video") for rec in recs)
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--out", str(tmp_path / "x"),
                  "--record-video", "-1", env=td_env)
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_save_video_writes_atomically_and_names_the_file(tmp_path):
    rec = {"arm": "expert", "key": "pick_cube/0/1", "_video": b"\x00\x00\x00\x18ftypmp42"}
    save_video(rec, tmp_path)
    assert rec == {"arm": "expert", "key": "pick_cube/0/1", "video": "videos/expert/pick_cube_0_1.mp4"}
    assert (tmp_path / rec["video"]).read_bytes().startswith(b"\x00\x00\x00\x18ftyp")
    assert save_video({"arm": "a", "key": "t/0/0"}, tmp_path) == {"arm": "a", "key": "t/0/0"}


# ----------------------------------------------------------------------------- ManiSkill, end to end

def smoke_recorded_run(tmp_path_factory) -> Path:
    """The smoke suite with the expert and --record-video 1, run once per test session."""
    out = tmp_path_factory.getbasetemp() / "smoke-record-video-1"
    if (out / "manifest.json").exists() and json.loads((out / "manifest.json").read_text())["status"] == "complete":
        return out
    if out.exists():
        shutil.rmtree(out)
    r = lexibench("run", "--suite", "smoke", "--backbone", "expert", "--out", str(out), "--quiet",
                  "--record-video", "1", timeout=600)
    assert r.returncode == 0, r.stderr
    return out


@pytest.mark.slow
def test_smoke_run_writes_one_playable_mp4_per_task(tmp_path_factory):
    pytest.importorskip("mani_skill")
    out = smoke_recorded_run(tmp_path_factory)
    recs = read_records(out / "episodes.jsonl")
    videos = {r["task"]: r for r in recs if r.get("video")}
    assert sorted(videos) == ["pick_cube", "push_cube", "stack_cube"]
    assert all(r["episode"] == 0 and r["seed"] == 0 for r in videos.values())
    assert len(list((out / "videos").rglob("*.mp4"))) == 3
    for r in videos.values():
        info = probe_video(out / r["video"])
        assert info["codec"] == "h264" and info["pix_fmt"] == "yuv420p"
        assert (info["width"], info["height"]) == (384, 374)  # 384x288 camera + caption band
        # one frame after reset and after each keyframe, more sampled while moving
        assert info["frames"] == r["video_frames"] > 1 + r["keyframes"]


@pytest.mark.slow
def test_unrecorded_maniskill_episodes_render_no_video_frame(tmp_path):
    """The real simulator: an unrecorded episode never renders the video camera; a recorded one does."""
    pytest.importorskip("mani_skill")
    from lexibench.executors import EpisodeWorker
    from lexibench.protocol import ArmConfig
    from lexibench.suite import resolve_suite

    suite = resolve_suite("smoke")
    cfg = RunConfig(suite, (0,), 1, [ArmConfig("expert", "expert")], suite.simulator, dict(suite.simulator_options),
                    tasks=("pick_cube",))
    worker = EpisodeWorker(cfg)
    try:
        key = EpisodeKey("pick_cube", 0, 0)
        plain = worker.run(WorkItem("expert", key))
        assert plain["success"] and worker.sim.frames_rendered == 0 and "_video" not in plain
        recorded = worker.run(RecordedItem("expert", key))
        assert worker.sim.frames_rendered == recorded["video_frames"] > 1 + recorded["keyframes"]
        assert recorded["_video"][4:8] == b"ftyp"
        # recording changes nothing in the episode itself
        strip = ("wall_time_s", "policy_time_s", "sim_time_s", "_video", "video_frames", "steps")
        assert {k: v for k, v in plain.items() if k not in strip} == {k: v for k, v in recorded.items() if k not in strip}
        assert [s["status"] for s in plain["steps"]] == [s["status"] for s in recorded["steps"]]
    finally:
        worker.close()

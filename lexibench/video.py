"""Rollout videos: which episodes to record, captioned frames, MP4 files in the run directory.

``lexibench run ... --record-video K [--record-failures]`` records the first K episodes of
every task (in plan order: seed, then episode index), for every arm, and with
``--record-failures`` also every failed episode (all episodes are recorded; the videos of
the successful ones beyond the first K are dropped).

Who does what:

- the driver marks the work items to record (:func:`mark_items`); a marked item is a
  :class:`RecordedItem`, which every executor ships to its workers unchanged;
- the worker records a marked episode with an :class:`EpisodeRecorder`: one frame after
  reset, the frames the simulator samples while it executes each keyframe
  (:meth:`lexibench.interfaces.Simulator.set_frame_sink`) and one frame after each
  keyframe (:meth:`~lexibench.interfaces.Simulator.render_frame`), each with a caption
  band (:func:`caption_lines`); it encodes the MP4 in memory and returns its bytes with the
  record (``record["_video"]``), so workers on other machines need no access to the run
  directory;
- the driver alone writes into the run directory (:func:`save_video`):
  ``<run>/videos/<arm>/<task>_<seed>_<episode>.mp4``, named in the record as ``video``
  (relative to the run directory).

Unrecorded episodes pay nothing: no recorder exists, no sink is set, nothing is rendered.

MP4 files are H.264, yuv420p, with even dimensions and the index at the front
(``+faststart``), which is what browsers (Chromium included) play. The encoder is the
ffmpeg binary shipped by the ``imageio-ffmpeg`` wheel.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from . import atomic
from .errors import LexibenchError
from .interfaces import MONITOR_INFO, SUBTASK_INFO
from .protocol import EpisodeKey, RunConfig, WorkItem

#: The keep policies of a recorded item.
KEEP_ALWAYS = "always"
KEEP_IF_FAILED = "if_failed"

VIDEO_DIR = "videos"
#: Frames per second of the written videos (frames are sampled every few physics steps).
DEFAULT_FPS = 6


@dataclass(frozen=True)
class RecordingRequest:
    """What ``--record-video K`` and ``--record-failures`` ask for."""

    first: int = 0
    failures: bool = False
    fps: int = DEFAULT_FPS

    def __post_init__(self) -> None:
        if self.first < 0:
            raise LexibenchError(f"--record-video must be >= 0, got {self.first}")
        if self.fps < 1:
            raise LexibenchError(f"video fps must be >= 1, got {self.fps}")

    @property
    def active(self) -> bool:
        """Whether any episode can be recorded at all."""
        return self.first > 0 or self.failures


@dataclass(frozen=True)
class RecordedItem(WorkItem):
    """A work item whose episode is recorded; ``keep`` says whether its video is kept
    always or only when the episode fails."""

    keep: str = KEEP_ALWAYS
    fps: int = DEFAULT_FPS


def mark_items(config: RunConfig, items: Sequence[WorkItem], request: RecordingRequest | None) -> list[WorkItem]:
    """The items, with those to record turned into :class:`RecordedItem`.

    "The first K episodes of a task" are its first K keys in plan order (seed, then
    episode index), the same for every arm, so a resumed or a parallel run records the
    same episodes.
    """
    if request is None or not request.active:
        return list(items)
    first: set[str] = set()
    per_task: dict[str, int] = {}
    for key in config.plan():
        n = per_task.get(key.task, 0)
        if n < request.first:
            first.add(str(key))
        per_task[key.task] = n + 1
    out: list[WorkItem] = []
    for it in items:
        if str(it.key) in first:
            out.append(RecordedItem(it.arm, it.key, KEEP_ALWAYS, request.fps))
        elif request.failures:
            out.append(RecordedItem(it.arm, it.key, KEEP_IF_FAILED, request.fps))
        else:
            out.append(it)
    return out


def _slug(text: str) -> str:
    import re

    return re.sub(r"[^A-Za-z0-9_.-]+", "-", text).strip("-").lower() or "arm"


def video_relpath(arm: str, key: str | EpisodeKey) -> str:
    """Where an episode's video goes, relative to the run directory."""
    k = EpisodeKey.parse(key) if isinstance(key, str) else key
    return f"{VIDEO_DIR}/{_slug(arm)}/{_slug(k.task)}_{k.seed}_{k.episode}.mp4"


# ----------------------------------------------------------------------------- captions

def _text(value: Any) -> str:
    if value is None or value == "":
        return "-"
    return str(value)


def caption_lines(instruction: str, keyframe: int, info: Mapping[str, Any] | None,
                  monitor: Mapping[str, Any] | None, status: str | None = None) -> list[str]:
    """The caption of a frame, one string per line.

    ``keyframe`` is the index of the keyframe being executed (0 before the first one);
    ``info`` is that keyframe's ``KeyframeAction.info``; ``monitor`` is the monitor's
    latest decision so far in the episode (``info[MONITOR_INFO]`` of this or an earlier
    keyframe): the step info a subtask-scheduling wrapper declares
    (:data:`lexibench.interfaces.SUBTASK_INFO`); what is missing shows as "-".
    """
    sub = (info or {}).get(SUBTASK_INFO) if isinstance((info or {}).get(SUBTASK_INFO), Mapping) else None
    if sub:
        idx = sub.get("index")
        head = f"subtask {idx}" if idx is not None else "subtask"
        subtask = f"{head}: {_text(sub.get('instruction'))} [{_text(sub.get('action'))}]"
    else:
        subtask = "subtask: - [-]"
    if monitor:
        mon = f"monitor: {_text(monitor.get('decision'))}"
        if monitor.get("trigger") not in (None, ""):
            mon += f" after {monitor['trigger']}"
        if monitor.get("step") not in (None, ""):
            mon += f" (step {monitor['step']})"
        reason = f"reason: {_text(monitor.get('reason'))}"
    else:
        mon, reason = "monitor: -", "reason: -"
    kf = f"keyframe {keyframe}" + (f" ({status})" if status else "")
    return [f"task: {_text(instruction)}", kf, subtask, mon, reason]


def step_captions(instruction: str, steps: Sequence[Mapping[str, Any]]) -> list[list[str]]:
    """The caption after reset and after each recorded step of an episode record.

    Equals what :class:`EpisodeRecorder` draws on the frame ending each keyframe, so a
    video's captions can be checked against the record's decision log.
    """
    out = [caption_lines(instruction, 0, None, None)]
    monitor = None
    for i, step in enumerate(steps, start=1):
        info = step.get("info") or {}
        if isinstance(info.get(MONITOR_INFO), Mapping):
            monitor = info[MONITOR_INFO]
        out.append(caption_lines(instruction, i, info, monitor, step.get("status")))
    return out


_FONTS: dict[int, Any] = {}


def _font(size: int):
    from PIL import ImageFont

    if size not in _FONTS:
        try:
            _FONTS[size] = ImageFont.load_default(size=size)
        except TypeError:  # Pillow < 10.1: the fixed bitmap font
            _FONTS[size] = ImageFont.load_default()
    return _FONTS[size]


def _fit(draw, text: str, font, width: int) -> str:
    if draw.textlength(text, font=font) <= width:
        return text
    while text and draw.textlength(text + "...", font=font) > width:
        text = text[:-1]
    return text + "..."


def captioned_frame(frame: np.ndarray, lines: Sequence[str]) -> np.ndarray:
    """The frame with a dark text band under it; the result has even dimensions (yuv420p)."""
    from PIL import Image, ImageDraw

    img = np.asarray(frame)
    if img.ndim != 3 or img.shape[2] < 3:
        raise LexibenchError(f"a video frame must be HxWx3, got shape {img.shape}")
    img = img[..., :3].astype(np.uint8)
    h, w = img.shape[:2]
    size = max(10, min(16, w // 32))
    line_h = size + 4
    band = line_h * max(len(lines), 1) + 6
    out_h, out_w = h + band, w
    out_h += out_h % 2
    out_w += out_w % 2
    canvas = Image.new("RGB", (out_w, out_h), (24, 24, 28))
    canvas.paste(Image.fromarray(img), (0, 0))
    draw = ImageDraw.Draw(canvas)
    font = _font(size)
    for i, line in enumerate(lines):
        color = (255, 214, 102) if line.startswith(("monitor:", "reason:")) and not line.endswith(": -") else (235, 235, 235)
        draw.text((4, h + 3 + i * line_h), _fit(draw, line, font, out_w - 8), fill=color, font=font)
    return np.asarray(canvas)


# ----------------------------------------------------------------------------- recording

class EpisodeRecorder:
    """Collects the captioned frames of one episode (in the worker).

    The runner calls :meth:`start` after reset, :meth:`keyframe` before each keyframe is
    executed, :meth:`after_step` after it, and :meth:`stop` at the end. A rendering
    error never changes the episode's outcome: it ends the recording and is reported in
    the record as ``video_error``.
    """

    def __init__(self, fps: int = DEFAULT_FPS):
        self.fps = int(fps)
        self.frames: list[np.ndarray] = []
        self.captions: list[list[str]] = []  # the caption lines drawn on each frame
        self.instruction = ""
        self.index = 0
        self.info: Mapping[str, Any] | None = None
        self.monitor: Mapping[str, Any] | None = None
        self.status: str | None = None
        self.error: str | None = None
        self._sim = None

    def _lines(self) -> list[str]:
        return caption_lines(self.instruction, self.index, self.info, self.monitor, self.status)

    def add(self, frame: np.ndarray | None) -> None:
        """Caption and keep one frame (the sink a simulator calls during execution)."""
        if frame is None or self.error is not None:
            return
        try:
            lines = self._lines()
            self.frames.append(captioned_frame(frame, lines))
            self.captions.append(lines)
        except Exception as exc:  # a broken frame ends the video, never the episode
            self._fail(exc)

    def _fail(self, exc: BaseException) -> None:
        self.error = f"{type(exc).__name__}: {exc}"
        if self._sim is not None:
            try:
                self._sim.set_frame_sink(None)
            except Exception:
                pass

    def _render(self) -> None:
        if self.error is not None or self._sim is None:
            return
        try:
            frame = self._sim.render_frame()
        except Exception as exc:
            self._fail(exc)
            return
        self.add(frame)

    def start(self, sim, instruction: str) -> None:
        """After reset: the first frame; from now on the simulator feeds frames while it executes."""
        self._sim = sim
        self.instruction = instruction
        self._render()
        if self.error is None:
            try:
                sim.set_frame_sink(self.add)
            except Exception as exc:
                self._fail(exc)

    def keyframe(self, index: int, info: Mapping[str, Any] | None) -> None:
        """Keyframe ``index`` (1-based) is about to run with this action info."""
        self.index, self.info, self.status = int(index), info or {}, None
        mon = (info or {}).get("monitor")
        if isinstance(mon, Mapping):
            self.monitor = mon

    def after_step(self, status: str | None) -> None:
        """The keyframe ended with ``status``: one frame of the state it left."""
        self.status = status
        self._render()

    def stop(self) -> None:
        """Stop the simulator's sampling (always called, also when the episode failed)."""
        if self._sim is not None:
            try:
                self._sim.set_frame_sink(None)
            except Exception:
                pass
        self._sim = None

    def encode(self) -> bytes | None:
        """The MP4 of the frames (None when no frame was rendered)."""
        if not self.frames:
            return None
        return encode_mp4(self.frames, self.fps)


def encode_mp4(frames: Sequence[np.ndarray], fps: int = DEFAULT_FPS) -> bytes:
    """H.264 MP4 (yuv420p, +faststart) of equally sized HxWx3 uint8 frames, as bytes."""
    try:
        import imageio_ffmpeg
    except ImportError:
        raise LexibenchError("recording videos needs imageio-ffmpeg: pip install imageio-ffmpeg") from None
    if not frames:
        raise LexibenchError("no frames to encode")
    h, w = frames[0].shape[:2]
    if h % 2 or w % 2:
        raise LexibenchError(f"video frames need even dimensions for yuv420p, got {w}x{h}")
    fd, tmp = tempfile.mkstemp(suffix=".mp4", prefix="lexibench-video-")
    os.close(fd)
    try:
        writer = imageio_ffmpeg.write_frames(
            tmp, (w, h), pix_fmt_in="rgb24", pix_fmt_out="yuv420p", fps=fps, codec="libx264",
            macro_block_size=2, ffmpeg_log_level="error", output_params=["-movflags", "+faststart"])
        writer.send(None)
        for f in frames:
            if f.shape[:2] != (h, w):
                raise LexibenchError(f"video frames differ in size: {f.shape[:2]} vs {(h, w)}")
            writer.send(np.ascontiguousarray(f[..., :3], dtype=np.uint8))
        writer.close()
        return Path(tmp).read_bytes()
    finally:
        with contextlib.suppress(OSError):
            os.unlink(tmp)


def finish_recording(recorder: EpisodeRecorder, item: RecordedItem, record: dict[str, Any]) -> dict[str, Any]:
    """Attach the encoded video to the record per the item's keep policy (in the worker)."""
    keep = item.keep == KEEP_ALWAYS or not record.get("success")
    if recorder.error is not None:
        record["video_error"] = recorder.error
    if keep:
        try:
            data = recorder.encode()
        except Exception as exc:
            record["video_error"] = f"{type(exc).__name__}: {exc}"
            data = None
        if data:
            record["_video"] = data
            record["video_frames"] = len(recorder.frames)
    return record


def save_video(record: dict[str, Any], run_dir: str | os.PathLike) -> dict[str, Any]:
    """In the driver: write a record's video bytes into the run directory and name the file.

    The file is written atomically (temp name, then rename); the record then holds
    ``video`` (relative to the run directory) and no bytes.
    """
    data = record.pop("_video", None)
    if not data:
        return record
    rel = video_relpath(record["arm"], record["key"])
    path = Path(run_dir) / rel
    atomic.write_bytes(path, data, fsync=True)
    record["video"] = rel
    return record


def probe_video(path: str | os.PathLike) -> dict[str, Any]:
    """What ffmpeg reads from an MP4: codec, pixel format, width, height and decoded frames.

    Every frame is decoded, so a file that cannot be played fails here.
    """
    import imageio_ffmpeg

    try:
        reader = imageio_ffmpeg.read_frames(str(path))
        meta = next(reader)
        frames = sum(1 for _ in reader)
    except (RuntimeError, OSError, StopIteration) as exc:
        raise LexibenchError(f"{path}: ffmpeg cannot decode it ({exc})") from None
    w, h = meta["size"]
    return {"codec": meta.get("codec"), "pix_fmt": str(meta.get("pix_fmt", "")).split("(")[0],
            "width": int(w), "height": int(h), "fps": meta.get("fps"), "frames": frames}

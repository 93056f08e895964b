"""Rule-based segmentation of a demonstration into atomic-action phases (paper, Appendix
"Dataset Construction and Annotation Pipeline", Stages 1-4 and "Phase-count checking and
refinement").

Input is the dense robot state of one demo (``plugins/maniskill/state.py``: one row per
20 Hz control step). Output is a list of inclusive ``(start, end)`` frame intervals, ordered,
contiguous from frame 0, the last one ending at the last frame.

The four stages, as implemented here:

1. :func:`candidate_boundaries`: the union of gripper-command changes, velocity stop and
   start events of the arm (speed = joint displacement per frame) and finger-contact
   onsets/offsets.
2. :func:`merge_close`: candidates fewer than ``min_gap`` (5) frames apart are merged,
   keeping the later one.
3. :func:`interaction_merge`: a boundary the arm moves straight through (no stop, no
   gripper change: a contact or load change within one motion) is removed; an interval in
   which the arm never starts a motion (gripper actuation, settling, contact chatter) is
   merged into the interaction it completes (the one before it); a final reset motion (free
   space, gripper open, away from the last interaction) is removed when ``drop_reset``.
4. :func:`prune_static`: an interval holding a stationary run of at least
   ``stationary_run`` (8) frames is removed unless it accumulates ``min_path`` metres of
   tool-centre-point travel or ``min_rotation_deg`` degrees of rotation; removed frames go
   to the preceding retained interval, so the last retained interval reaches the end.

The segmenter never reads the expert's ground-truth boundaries (``keyframe_ends`` /
``phase_starts``); :func:`segment_with_prior` uses only the expected phase COUNT, as the
paper does, and :func:`boundary_scores` compares a segmentation with the ground truth.

Deviation from the paper: it segments RLBench demos with thresholds it does not publish.
Every threshold here was chosen on this project's ManiSkill expert demos (see
``docs/dataset-segmentation.md`` for the values, why, and the measured agreement).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from lexibench.errors import LexibenchError

#: Fields the segmenter needs; the others (contact forces, fingers, torques) are used when present.
REQUIRED_FIELDS = ("tcp_position", "tcp_quaternion", "joint_positions", "gripper_closed")


@dataclass(frozen=True)
class SegmenterConfig:
    """Every threshold of the four stages.

    The paper gives ``min_gap`` (5) and ``stationary_run`` (8); the others are this
    project's choices (measured on the ManiSkill expert demos, see the doc page).
    Speeds are joint displacements per recorded frame: the norm of the change of the 7
    arm joint positions between consecutive frames (rad per frame; the demos record one
    frame per 20 Hz control step, so 0.002 rad/frame is 0.04 rad/s).
    """

    #: Stage 2: candidates fewer than this many frames apart are merged (the later kept).
    min_gap: int = 5
    #: Stage 4: a run of at least this many stationary frames makes an interval prunable.
    stationary_run: int = 8
    #: Stage 1: the arm counts as stopped at or below this joint speed (rad/frame). Within
    #: +-2 frames of the executor's keyframe ends the minimum is 0.0003 (median) and at
    #: most 0.0018 over 1796 boundaries of 43 tasks.
    stop_speed: float = 0.002
    #: Stage 1/3: a motion has started once the speed rises past this (rad/frame); also the
    #: rise above an interval's running minimum that marks it as holding a motion. Phase
    #: peaks: median 0.032, 1st percentile 0.012, smallest measured (a pose-adjust) 0.003.
    move_speed: float = 0.004
    #: Stage 1: finger contact is "on" at or above this net force on either finger (N).
    contact_force: float = 1.0
    #: Stage 1: a contact change must persist this many frames (suppresses chatter).
    contact_hold: int = 2
    #: Stage 3: a boundary counts as a stop (or a gripper event) when it happens within
    #: this many frames of the boundary.
    event_window: int = 2
    #: Stage 3: the joint-torque change (N m, norm over the 7 joints, across ``event_window``)
    #: that marks a load change at a boundary the arm moves through; such a boundary is
    #: kept only together with a gripper change (a grasp under motion), never alone: the
    #: norm changes as much during plain motion (measured median 2.0 N m across gripper
    #: changes, 99th percentile 3.9 N m during motion).
    torque_jump: float = 2.0
    #: Stage 3: remove a final reset motion (free space, gripper open, moving away from the
    #: last interaction). On by default as in the paper; the AtomAction experts here end on
    #: an interaction phase, so it does not fire on them (measured).
    drop_reset: bool = True
    #: Stage 3: a reset motion is at least this far (m) and ends farther from the last
    #: contact point than it started.
    reset_min_travel: float = 0.03
    #: Stage 4: below this joint speed (rad/frame) and ``finger_speed`` a frame is stationary.
    static_speed: float = 0.0005
    #: Stage 4: finger travel per frame (m, both fingers summed) below which the fingers rest.
    finger_speed: float = 5e-4
    #: Stage 4: accumulated tool-centre-point path (m) that makes a stationary interval meaningful.
    min_path: float = 0.005
    #: Stage 4: accumulated rotation (degrees) that makes a stationary interval meaningful.
    min_rotation_deg: float = 3.0
    #: Retry: the factor :func:`segment_with_prior` scales by per retry (before bisection).
    retry_step: float = 1.6
    #: The factor this config was scaled by (1.0 for the defaults); informational.
    scale: float = field(default=1.0, compare=False)

    def scaled(self, factor: float) -> "SegmenterConfig":
        """Thresholds adjusted for a retry: ``factor > 1`` yields more boundaries, ``< 1`` fewer.

        More boundaries: a higher stop speed (shallower dips count as stops), a lower
        motion threshold (smaller motions count), smaller contact force and torque jump,
        a longer ``stationary_run`` (fewer intervals prunable) and smaller accumulated
        motion needed to keep a stationary interval. ``factor < 1`` moves each the other
        way. Past ``factor = sqrt(move_speed / stop_speed)`` the stop speed exceeds the motion
        threshold; then every dip below the motion threshold that a rise through it follows
        counts as a stop, which is the limit of "more boundaries". ``stationary_run`` is
        rounded and kept >= 2. ``min_gap`` shrinks for ``factor > 1`` (kept >= 2: a
        4-frame pose-adjust phase exists) but never grows past the paper's 5: widening it
        lets a contact event just after a motion onset replace the onset (the later is
        kept), which measured worse on the ManiSkill demos (see the doc page).
        """
        if not (isinstance(factor, (int, float)) and math.isfinite(factor) and factor > 0):
            raise LexibenchError(f"scale factor must be a positive number, got {factor!r}")
        f = float(factor)
        return replace(
            self,
            stop_speed=self.stop_speed * f,
            move_speed=self.move_speed / f,
            contact_force=self.contact_force / f,
            torque_jump=self.torque_jump / f,
            stationary_run=max(2, int(round(self.stationary_run * f))),
            min_gap=max(2, int(round(self.min_gap / f))) if f > 1 else self.min_gap,
            min_path=self.min_path / f,
            min_rotation_deg=self.min_rotation_deg / f,
            scale=self.scale * f,
        )


# -- signals --------------------------------------------------------------------------
@dataclass
class _Signals:
    n: int
    speed: np.ndarray  # (T,) joint-speed norm
    step_path: np.ndarray  # (T,) tcp travel from the previous frame (0 at frame 0)
    step_rot: np.ndarray  # (T,) rotation from the previous frame, degrees
    finger_step: np.ndarray  # (T,) finger travel from the previous frame
    gripper: np.ndarray  # (T,) bool, closed command
    contact: np.ndarray  # (T,) max net force over the two fingers (0 when not recorded)
    torque: np.ndarray  # (T,) joint-torque norm (0 when not recorded)
    position: np.ndarray  # (T, 3)


def _signals(state: Mapping[str, np.ndarray]) -> _Signals:
    missing = [k for k in REQUIRED_FIELDS if k not in state]
    if missing:
        raise LexibenchError(f"robot state lacks field(s) {', '.join(missing)} (needs {', '.join(REQUIRED_FIELDS)})")
    pos = np.asarray(state["tcp_position"], dtype=np.float64).reshape(-1, 3)
    n = len(pos)
    if n == 0:
        raise LexibenchError("robot state holds no frames")

    def field_(name: str, dim: int) -> np.ndarray | None:
        if name not in state:
            return None
        arr = np.asarray(state[name], dtype=np.float64).reshape(n, -1) if np.size(state[name]) else None
        if arr is None or arr.shape != (n, dim):
            raise LexibenchError(f"robot state field {name} has shape {np.shape(state[name])}, expected ({n}, {dim})")
        return arr

    quat = field_("tcp_quaternion", 4)
    qpos = np.asarray(state["joint_positions"], dtype=np.float64).reshape(n, -1)
    grip = field_("gripper_closed", 1)[:, 0] > 0.5
    fingers = field_("finger_positions", 2)
    forces = field_("gripper_contact_forces", 6)
    torques = field_("joint_torques", 7)

    step_path = np.zeros(n)
    step_path[1:] = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    q = quat / np.maximum(np.linalg.norm(quat, axis=1, keepdims=True), 1e-12)
    step_rot = np.zeros(n)
    # |<q_t, q_t-1>| handles the double cover (q and -q are the same rotation)
    dots = np.clip(np.abs(np.sum(q[1:] * q[:-1], axis=1)), 0.0, 1.0)
    step_rot[1:] = np.degrees(2.0 * np.arccos(dots))
    finger_step = np.zeros(n)
    if fingers is not None:
        finger_step[1:] = np.abs(np.diff(fingers, axis=0)).sum(axis=1)
    contact = np.zeros(n) if forces is None else np.linalg.norm(forces.reshape(n, 2, 3), axis=2).max(axis=1)
    torque = np.zeros(n) if torques is None else np.linalg.norm(torques, axis=1)
    # Speed is the joint displacement per frame, not the recorded joint_velocities: those
    # jitter under a firm grasp (0.05 rad/s read while the joints move 3e-4 rad per step,
    # hang_mug_on_rack), which hides the executor's stops.
    speed = np.zeros(n)
    speed[1:] = np.linalg.norm(np.diff(qpos, axis=0), axis=1)
    return _Signals(n=n, speed=speed, step_path=step_path, step_rot=step_rot,
                    finger_step=finger_step, gripper=grip, contact=contact, torque=torque, position=pos)


def _check_cfg(cfg: SegmenterConfig) -> None:
    if not isinstance(cfg, SegmenterConfig):
        raise LexibenchError(f"expected a SegmenterConfig, got {type(cfg).__name__}")
    if cfg.min_gap < 1 or cfg.stationary_run < 1 or cfg.contact_hold < 1 or cfg.event_window < 0:
        raise LexibenchError("segmenter frame counts must be positive (min_gap, stationary_run, contact_hold, "
                             "event_window >= 0)")
    for name in ("stop_speed", "move_speed", "contact_force", "torque_jump", "static_speed", "finger_speed",
                 "min_path", "min_rotation_deg", "reset_min_travel", "retry_step"):
        v = getattr(cfg, name)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise LexibenchError(f"segmenter threshold {name} must be a positive number, got {v!r}")


# -- stage 1 --------------------------------------------------------------------------
def _motion_runs(speed: np.ndarray, cfg: SegmenterConfig) -> list[tuple[int, int]]:
    """Maximal runs of frames faster than ``stop_speed`` that hold a motion: within the run
    the speed rises at least ``move_speed`` above the stop level it started from."""
    fast = speed > cfg.stop_speed
    out = []
    t, n = 0, len(speed)
    while t < n:
        if not fast[t]:
            t += 1
            continue
        a = t
        while t < n and fast[t]:
            t += 1
        base = speed[a - 1] if a > 0 else 0.0
        if float(np.max(speed[a:t])) - base >= cfg.move_speed:
            out.append((a, t - 1))
    return out


def _start_events(speed: np.ndarray, cfg: SegmenterConfig) -> list[int]:
    """Frames where the arm, having stopped, starts moving: before each motion run, the
    speed minimum it rises from (the executor's next keyframe begins there); on a flat
    minimum (a rest) its last frame, where the motion begins."""
    out = []
    for a, _ in _motion_runs(speed, cfg):
        if a == 0:
            continue  # the episode starts moving: no boundary
        m = a - 1
        while m > 0 and speed[m - 1] < speed[m]:
            m -= 1
        out.append(int(m))
    return out


def _stop_events(speed: np.ndarray, cfg: SegmenterConfig) -> list[int]:
    """Frames where a motion has come to a stop (the first frame at or below ``stop_speed``)."""
    return [b + 1 for _, b in _motion_runs(speed, cfg) if b + 1 < len(speed)]


def _debounced_changes(on: np.ndarray, hold: int) -> list[int]:
    """Frames where a boolean signal switches and then keeps its new value ``hold`` frames."""
    out = []
    cur = bool(on[0])
    t = 1
    n = len(on)
    while t < n:
        if bool(on[t]) != cur:
            stay = on[t:t + hold]
            if len(stay) == hold and np.all(stay == on[t]):
                out.append(t)
                cur = bool(on[t])
                t += hold
                continue
        t += 1
    return out


def candidate_boundaries(state: Mapping[str, np.ndarray], cfg: SegmenterConfig = SegmenterConfig()) -> np.ndarray:
    """Stage 1: candidate phase boundaries (frame indices where a new phase would start).

    The union of gripper-command changes, velocity start and stop events, and finger
    contact onsets/offsets; sorted, unique, each in ``1 .. T-1``.
    """
    _check_cfg(cfg)
    sig = _signals(state)
    cands: set[int] = set()
    cands.update(int(t) for t in np.flatnonzero(sig.gripper[1:] != sig.gripper[:-1]) + 1)
    cands.update(_start_events(sig.speed, cfg))
    cands.update(_stop_events(sig.speed, cfg))
    cands.update(_debounced_changes(sig.contact >= cfg.contact_force, cfg.contact_hold))
    return np.array(sorted(c for c in cands if 0 < c < sig.n), dtype=np.int64)


# -- stage 2 --------------------------------------------------------------------------
def merge_close(candidates: Sequence[int] | np.ndarray, cfg: SegmenterConfig = SegmenterConfig()) -> np.ndarray:
    """Stage 2: merge candidates fewer than ``cfg.min_gap`` frames apart, keeping the later.

    Chains merge transitively (10, 13, 16 with ``min_gap`` 5 leave 16): each candidate is
    compared with the one retained before it.
    """
    _check_cfg(cfg)
    out: list[int] = []
    for c in sorted(set(int(x) for x in np.asarray(candidates).reshape(-1))):
        if out and c - out[-1] < cfg.min_gap:
            out[-1] = c
        else:
            out.append(c)
    return np.array(out, dtype=np.int64)


def intervals_from_boundaries(boundaries: Sequence[int] | np.ndarray, n_frames: int) -> list[tuple[int, int]]:
    """Inclusive intervals covering ``0 .. n_frames-1``, a new one starting at each boundary."""
    if n_frames <= 0:
        raise LexibenchError("cannot segment an empty trajectory")
    bs = sorted(set(int(b) for b in np.asarray(boundaries).reshape(-1) if 0 < int(b) < n_frames))
    starts = [0, *bs]
    ends = [b - 1 for b in bs] + [n_frames - 1]
    return list(zip(starts, ends))


# -- stage 3 --------------------------------------------------------------------------
def _holds_motion(sig: _Signals, a: int, b: int, move_speed: float) -> bool:
    """Whether the arm starts a motion inside frames ``a..b``: its speed rises by
    ``move_speed`` above the running minimum (a decelerating tail never does)."""
    s = sig.speed[a:b + 1]
    return bool(len(s) and np.max(s - np.minimum.accumulate(s)) >= move_speed)


def _stops_near(sig: _Signals, t: int, cfg: SegmenterConfig) -> bool:
    lo, hi = max(0, t - cfg.event_window), min(sig.n, t + cfg.event_window + 1)
    return bool(np.min(sig.speed[lo:hi]) <= cfg.stop_speed)


def _gripper_change_near(sig: _Signals, t: int, cfg: SegmenterConfig) -> bool:
    lo, hi = max(0, t - cfg.event_window), min(sig.n - 1, t + cfg.event_window)
    return bool(np.any(sig.gripper[lo:hi + 1] != sig.gripper[lo]))


def _torque_jump_near(sig: _Signals, t: int, cfg: SegmenterConfig) -> bool:
    lo, hi = max(0, t - cfg.event_window - 1), min(sig.n - 1, t + cfg.event_window)
    return bool(abs(sig.torque[hi] - sig.torque[lo]) >= cfg.torque_jump)


def _is_reset(sig: _Signals, iv: tuple[int, int], before: list[tuple[int, int]], cfg: SegmenterConfig) -> bool:
    """A final free-space motion with the gripper open that leaves the last interaction."""
    a, b = iv
    if np.any(sig.gripper[a:b + 1]) or np.any(sig.contact[a:b + 1] >= cfg.contact_force):
        return False
    if not before:
        return False
    pa, pb = before[0][0], before[-1][1]
    touched = np.flatnonzero((sig.contact[pa:pb + 1] >= cfg.contact_force) | sig.gripper[pa:pb + 1])
    if len(touched) == 0:
        return False  # nothing was interacted with: this is an approach, not a reset
    anchor = sig.position[pa + touched[-1]]
    travel = float(np.sum(sig.step_path[a + 1:b + 1]))
    leaves = np.linalg.norm(sig.position[b] - anchor) > np.linalg.norm(sig.position[a] - anchor)
    return travel >= cfg.reset_min_travel and bool(leaves)


def _merge_into_previous(ivs: list[tuple[int, int]], i: int) -> None:
    """Absorb interval ``i`` into its predecessor (into its successor when it is the first)."""
    if len(ivs) < 2:
        return
    if i == 0:
        ivs[0:2] = [(ivs[0][0], ivs[1][1])]
    else:
        ivs[i - 1:i + 1] = [(ivs[i - 1][0], ivs[i][1])]


def interaction_merge(intervals: Sequence[tuple[int, int]], state: Mapping[str, np.ndarray],
                      cfg: SegmenterConfig = SegmenterConfig()) -> list[tuple[int, int]]:
    """Stage 3: merge consecutive intervals of the same object interaction.

    - A boundary the arm moves straight through (no stop within ``event_window`` frames)
      separates two parts of one motion: a contact made or lost, or a load (torque)
      change, while the arm keeps moving. Merged, unless the gripper command changed
      there together with a torque jump (a grasp or release under motion).
    - An interval in which the arm never starts a motion (gripper closing or opening,
      settling, contact chatter) completes the interaction before it: merged into it
      (the first interval, having none before it, into the one after).
    - Direction-aware reset removal (``drop_reset``): a last interval that moves the open,
      contact-free gripper away from the last interaction is merged into the one before;
      approach and transit motions (before or between interactions) are kept.
    """
    _check_cfg(cfg)
    sig = _signals(state)
    ivs = [(int(a), int(b)) for a, b in intervals]
    i = 1
    while i < len(ivs):
        start = ivs[i][0]
        if not _stops_near(sig, start, cfg) and not (
                _gripper_change_near(sig, start, cfg) and _torque_jump_near(sig, start, cfg)):
            _merge_into_previous(ivs, i)
            continue
        i += 1
    i = 0
    while i < len(ivs) and len(ivs) > 1:
        a, b = ivs[i]
        if not _holds_motion(sig, a, b, cfg.move_speed):
            _merge_into_previous(ivs, i)
            i = max(0, i - 1)
            continue
        i += 1
    if cfg.drop_reset and len(ivs) > 1 and _is_reset(sig, ivs[-1], ivs[:-1], cfg):
        _merge_into_previous(ivs, len(ivs) - 1)
    return ivs


# -- stage 4 --------------------------------------------------------------------------
def _longest_run(mask: np.ndarray) -> int:
    best = cur = 0
    for v in mask:
        cur = cur + 1 if v else 0
        best = max(best, cur)
    return best


def prune_static(intervals: Sequence[tuple[int, int]], state: Mapping[str, np.ndarray],
                 cfg: SegmenterConfig = SegmenterConfig()) -> list[tuple[int, int]]:
    """Stage 4: remove intervals holding a stationary run of >= ``stationary_run`` frames
    unless they accumulate ``min_path`` metres or ``min_rotation_deg`` degrees of motion.

    A frame is stationary when the joint speed is below ``static_speed``, the fingers rest
    and the gripper command does not change. A removed interval's frames go to the
    retained interval before it (the first retained interval takes any leading removed
    frames), so the result still covers every frame and the last retained interval is
    extended to the end of the episode. If every interval would be removed, the single
    whole-episode interval is returned.
    """
    _check_cfg(cfg)
    sig = _signals(state)
    grip_change = np.zeros(sig.n, dtype=bool)
    grip_change[1:] = sig.gripper[1:] != sig.gripper[:-1]
    still = (sig.speed < cfg.static_speed) & (sig.finger_step < cfg.finger_speed) & ~grip_change
    keep: list[tuple[int, int]] = []
    for a, b in intervals:
        a, b = int(a), int(b)
        path = float(np.sum(sig.step_path[a + 1:b + 1]))
        rot = float(np.sum(sig.step_rot[a + 1:b + 1]))
        static = _longest_run(still[a:b + 1]) >= cfg.stationary_run
        if static and path < cfg.min_path and rot < cfg.min_rotation_deg:
            if keep:
                keep[-1] = (keep[-1][0], b)
            continue
        keep.append((a, b))
    if not keep:
        return [(0, sig.n - 1)]
    keep[-1] = (keep[-1][0], sig.n - 1)
    # leading removed intervals belong to the first retained one
    keep[0] = (0, keep[0][1])
    return keep


# -- the whole pipeline ---------------------------------------------------------------
def segment(state: Mapping[str, np.ndarray], cfg: SegmenterConfig = SegmenterConfig()) -> list[tuple[int, int]]:
    """Segment one demo's dense robot state into phases (Stages 1-4).

    Returns inclusive ``(start, end)`` frame intervals: ordered, contiguous from frame 0
    and non-overlapping, the last one ending at the last frame.
    """
    sig_n = _signals(state).n
    cands = merge_close(candidate_boundaries(state, cfg), cfg)
    ivs = intervals_from_boundaries(cands, sig_n)
    ivs = interaction_merge(ivs, state, cfg)
    return prune_static(ivs, state, cfg)


@dataclass
class SegmentationResult:
    """A segmentation checked against the expected phase count."""

    intervals: list[tuple[int, int]]
    expected: int
    matched: bool
    #: segmentation runs made (1 = the default thresholds matched; 0 = from an override)
    attempts: int
    config: SegmenterConfig
    source: str  # "rules" | "override"

    @property
    def boundaries(self) -> list[int]:
        """Start frame of each phase after the first (the override-file form)."""
        return [a for a, _ in self.intervals[1:]]


def segment_with_prior(state: Mapping[str, np.ndarray], expected_phases: int,
                       cfg: SegmenterConfig = SegmenterConfig(), max_retries: int = 6,
                       override: list[int] | None = None) -> SegmentationResult:
    """Segment with the paper's phase-count prior.

    The default thresholds run first; on a count mismatch segmentation re-runs with
    ``cfg.scaled(f)``: ``f`` grows by ``cfg.retry_step`` while too few phases are found and
    shrinks while too many, and once both directions have been seen it bisects (in log
    space) between the last too-few and too-many factors. At most ``max_retries`` re-runs.
    Without a match, the attempt whose count came closest is returned (``matched`` False,
    the earliest among equals). ``override`` (the start frame of each phase after the
    first, from the boundary-override file) replaces the rules entirely.
    """
    if not isinstance(expected_phases, (int, np.integer)) or expected_phases < 1:
        raise LexibenchError(f"expected_phases must be a positive integer, got {expected_phases!r}")
    if not isinstance(max_retries, (int, np.integer)) or max_retries < 0:
        raise LexibenchError(f"max_retries must be a non-negative integer, got {max_retries!r}")
    if not cfg.retry_step > 1:
        raise LexibenchError(f"retry_step must be above 1, got {cfg.retry_step}")
    n = _signals(state).n
    if override is not None:
        bs = [int(b) for b in override]
        if any(b <= 0 or b >= n for b in bs) or any(y <= x for x, y in zip(bs, bs[1:])):
            raise LexibenchError(f"override boundaries {bs} must be strictly increasing frames in 1..{n - 1}")
        ivs = intervals_from_boundaries(bs, n)
        return SegmentationResult(ivs, int(expected_phases), len(ivs) == expected_phases, 0, cfg, "override")

    factor, lo, hi = 1.0, None, None
    best: SegmentationResult | None = None
    for attempt in range(1, int(max_retries) + 2):
        c = cfg if attempt == 1 else cfg.scaled(factor)
        ivs = segment(state, c)
        res = SegmentationResult(ivs, int(expected_phases), len(ivs) == expected_phases, attempt, c, "rules")
        if res.matched:
            return res
        if best is None or abs(len(ivs) - expected_phases) < abs(len(best.intervals) - expected_phases):
            best = res
        if len(ivs) < expected_phases:
            lo = factor
        else:
            hi = factor
        if lo is not None and hi is not None:
            factor = math.sqrt(lo * hi)
        else:
            factor = factor * cfg.retry_step if len(ivs) < expected_phases else factor / cfg.retry_step
    assert best is not None
    best.attempts = int(max_retries) + 1
    return best


# -- measuring ------------------------------------------------------------------------
def _interior_starts(intervals: Sequence[tuple[int, int]]) -> list[int]:
    return sorted(int(a) for a, _ in list(intervals)[1:])


def boundary_scores(predicted: Sequence[tuple[int, int]], truth: Sequence[tuple[int, int]], tol: int = 3) -> dict:
    """Precision, recall and F1 of interior boundaries (start frames of every phase after
    the first), matched one-to-one within ``+-tol`` frames.

    Matching is greedy over both sorted lists, which is a maximum matching for this
    interval structure. With no predicted boundaries precision is 1.0; with no true ones
    recall is 1.0 (nothing to miss); F1 is 0 when both precision and recall are 0.
    Returns ``tp``, ``fp``, ``fn``, ``precision``, ``recall``, ``f1``, ``n_pred``, ``n_true``.
    """
    if tol < 0:
        raise LexibenchError(f"tolerance must be >= 0 frames, got {tol}")
    p, t = _interior_starts(predicted), _interior_starts(truth)
    i = j = tp = 0
    while i < len(p) and j < len(t):
        if abs(p[i] - t[j]) <= tol:
            tp += 1
            i += 1
            j += 1
        elif p[i] < t[j]:
            i += 1
        else:
            j += 1
    return scores_from_counts(tp, len(p) - tp, len(t) - tp)


def scores_from_counts(tp: int, fp: int, fn: int) -> dict:
    """Precision/recall/F1 from counts (the conventions of :func:`boundary_scores`)."""
    precision = tp / (tp + fp) if tp + fp else 1.0
    recall = tp / (tp + fn) if tp + fn else 1.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    return {"tp": tp, "fp": fp, "fn": fn, "precision": precision, "recall": recall, "f1": f1,
            "n_pred": tp + fp, "n_true": tp + fn}


# -- evaluation against the expert's ground truth -------------------------------------
@dataclass
class DemoStates:
    """The parts of a stored demo the segmentation and its evaluation need (no images)."""

    task: str
    env_seed: int
    index: int  # position in its file (traj_<index>)
    state: dict[str, np.ndarray]
    phases: list[str]
    keyframe_ends: np.ndarray

    @property
    def truth(self) -> list[tuple[int, int]]:
        """The expert's phases as inclusive intervals (each keyframe is one phase)."""
        ends = [int(e) for e in self.keyframe_ends]
        starts = [0] + [e + 1 for e in ends[:-1]]
        return list(zip(starts, ends))


def read_demo_states(path: str | Path) -> list[DemoStates]:
    """Dense state, phase labels and keyframe ends of every demo in a ``demos collect``
    ``.h5`` file, or in every ``*.h5`` of a directory (sorted by name). Camera data are
    not read (a task file holds hundreds of MB of images)."""
    import h5py

    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob("*.h5"))
        if not files:
            raise LexibenchError(f"{path}: no demo files (*.h5)")
        return [d for p in files for d in read_demo_states(p)]
    if not path.is_file():
        raise LexibenchError(f"{path}: no such demo file or directory")
    out = []
    try:
        with h5py.File(path, "r") as f:
            names = sorted((k for k in f if k.startswith("traj_")), key=lambda k: int(k.split("_")[1]))
            for name in names:
                g = f[name]
                phases = [x.decode() if isinstance(x, bytes) else str(x) for x in g["phases"][()]]
                out.append(DemoStates(task=str(g.attrs.get("task", path.stem)), env_seed=int(g.attrs["env_seed"]),
                                      index=int(name.split("_")[1]),
                                      state={k: g["state"][k][()] for k in g["state"]}, phases=phases,
                                      keyframe_ends=np.asarray(g["keyframe_ends"][()], dtype=np.int64)))
    except (OSError, KeyError, ValueError) as exc:
        raise LexibenchError(f"{path}: not a readable demo file ({str(exc).splitlines()[0]})") from None
    return out


def evaluate(demos: Sequence[DemoStates], tol: int = 3, cfg: SegmenterConfig = SegmenterConfig(),
             max_retries: int = 6, overrides: Mapping[tuple[str, int], list[int]] | None = None) -> dict:
    """Phase-count agreement and boundary precision/recall/F1 (``+-tol`` frames) per task and overall.

    Per demo: the default-threshold segmentation (``rules``), the prior's (after retries),
    and the final one (the override where the file has the demo, else the prior's). The
    expected count is the number of phase labels the demo's task emitted for its
    variation (``len(demo.phases)``, the task library's phase-label sequence).
    Boundary counts pool over demos (micro average). Returns ``{"tasks": {task: row},
    "overall": row, "demos": [per-demo records], "mismatches": [override-file rows]}``.
    """
    overrides = dict(overrides or {})
    records = []
    for d in demos:
        expected = len(d.phases)
        if expected < 1:
            raise LexibenchError(f"{d.task} env_seed {d.env_seed}: demo has no phases")
        rules = segment(d.state, cfg)
        prior = segment_with_prior(d.state, expected, cfg, max_retries=max_retries)
        ov = overrides.get((d.task, d.env_seed))
        try:
            final = prior if ov is None else segment_with_prior(d.state, expected, cfg, override=ov)
        except LexibenchError as exc:
            raise LexibenchError(f"override for {d.task} env_seed {d.env_seed}: {exc}") from None
        truth = d.truth
        records.append({
            "task": d.task, "env_seed": d.env_seed, "episode": d.index, "expected": expected,
            "truth": [a for a, _ in truth[1:]],
            "rules": {"boundaries": [a for a, _ in rules[1:]], "matched": len(rules) == expected,
                      **boundary_scores(rules, truth, tol)},
            "prior": {"boundaries": prior.boundaries, "matched": prior.matched, "attempts": prior.attempts,
                      "scale": prior.config.scale, **boundary_scores(prior.intervals, truth, tol)},
            "final": {"boundaries": final.boundaries, "matched": final.matched, "source": final.source,
                      **boundary_scores(final.intervals, truth, tol)},
        })

    def row(recs: list[dict]) -> dict:
        n = len(recs)
        tot = {k: {c: sum(r[k][c] for r in recs) for c in ("tp", "fp", "fn")} for k in ("rules", "final")}
        fin = scores_from_counts(**tot["final"])
        return {"demos": n,
                "count_rules": sum(r["rules"]["matched"] for r in recs) / n if n else None,
                "count_prior": sum(r["prior"]["matched"] for r in recs) / n if n else None,
                "count_final": sum(r["final"]["matched"] for r in recs) / n if n else None,
                "overrides": sum(r["final"]["source"] == "override" for r in recs),
                "retried": sum(r["prior"]["attempts"] > 1 for r in recs),
                "precision": fin["precision"], "recall": fin["recall"], "f1": fin["f1"],
                "f1_rules": scores_from_counts(**tot["rules"])["f1"], **tot["final"]}

    tasks: dict[str, list[dict]] = {}
    for r in records:
        tasks.setdefault(r["task"], []).append(r)
    mismatches = [{"task": r["task"], "env_seed": r["env_seed"], "boundaries": r["final"]["boundaries"],
                   "expected": r["expected"], "detected": len(r["final"]["boundaries"]) + 1,
                   "episode": r["episode"]} for r in records if not r["final"]["matched"]]
    return {"tol": tol, "config": {k: v for k, v in cfg.__dict__.items()}, "max_retries": max_retries,
            "tasks": {t: row(rs) for t, rs in sorted(tasks.items())}, "overall": row(records),
            "demos": records, "mismatches": mismatches}


def format_evaluation(result: Mapping) -> str:
    """The table ``lexibench dataset segment-eval`` prints."""
    from tabulate import tabulate

    def pct(x: float | None) -> str:
        return "-" if x is None else f"{100 * x:.1f}%"

    def num(x: float | None) -> str:
        return "-" if x is None else f"{x:.3f}"

    rows = []
    for name, r in [*result["tasks"].items(), ("OVERALL", result["overall"])]:
        rows.append([name, r["demos"], pct(r["count_rules"]), pct(r["count_prior"]), r["overrides"],
                     pct(r["count_final"]), num(r["precision"]), num(r["recall"]), num(r["f1"]),
                     num(r["f1_rules"])])
    tol = result["tol"]
    return tabulate(rows, headers=["task", "demos", "count (rules)", "count (prior)", "overrides",
                                   "count (final)", f"P (+-{tol})", f"R (+-{tol})", f"F1 (+-{tol})", "F1 (rules)"])

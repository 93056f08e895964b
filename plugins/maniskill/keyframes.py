"""PerAct's keyframe discovery heuristic for dense demonstrations.

PerAct (Shridhar et al., 2022; ``helpers/demo_loading_utils.py``: ``_is_stopped`` and
``keypoint_discovery``) turns a dense demonstration into the keyframes a keyframe policy
is trained on. A frame is a keyframe when

- the gripper state changes (open <-> closed), or
- it is the last frame, or
- the arm has stopped: every joint velocity is within ``stopping_delta`` of zero, the
  gripper state has not changed over the frames around it, and no stop was detected in
  the previous ``stopped_buffer`` frames (one stop yields one keyframe, not a run of
  them).

Finally, when the last two keyframes are adjacent frames, the earlier one is dropped
(a stop detected right before the end is the end).

This module reproduces that logic on arrays, so it works on any dense demo (ours from
``lexibench demos collect``, or converted from elsewhere), and gives the measure used to
check it against an expert's own keyframes (:func:`match_keyframes`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

#: PerAct's defaults.
STOPPING_DELTA = 0.1
STOPPED_BUFFER = 4


def _is_stopped(gripper_open: np.ndarray, joint_velocities: np.ndarray, i: int, stopped_buffer: int,
                delta: float) -> bool:
    """PerAct's ``_is_stopped`` for frame ``i`` (same conditions, same edge cases)."""
    n = len(gripper_open)
    next_is_not_final = i == n - 2
    gripper_state_no_change = (
        i < n - 2
        and gripper_open[i] == gripper_open[i + 1]
        and gripper_open[i] == gripper_open[i - 1]
        and gripper_open[i - 2] == gripper_open[i - 1]
    )
    small_delta = bool(np.allclose(joint_velocities[i], 0.0, atol=delta))
    return stopped_buffer <= 0 and small_delta and not next_is_not_final and gripper_state_no_change


def discover_keyframes(joint_velocities: np.ndarray, gripper_open: np.ndarray,
                       stopping_delta: float = STOPPING_DELTA,
                       stopped_buffer: int = STOPPED_BUFFER) -> list[int]:
    """Frame indices of the keyframes of one dense demo.

    ``joint_velocities`` is (T, n_joints) (the arm's joints, rad/s); ``gripper_open`` is
    (T,) the gripper command (or state) per frame, truthy when open. Frame 0 is never a
    keyframe (it is where the demo starts).
    """
    vel = np.asarray(joint_velocities, dtype=np.float64)
    grip = np.asarray(gripper_open).astype(bool).reshape(-1)
    if vel.ndim != 2 or len(vel) != len(grip):
        raise ValueError(f"joint_velocities must be (T, n) and gripper_open (T,); got {vel.shape} and {grip.shape}")
    n = len(grip)
    keyframes: list[int] = []
    if n == 0:
        return keyframes
    prev = grip[0]
    buffer = 0
    for i in range(n):
        stopped = _is_stopped(grip, vel, i, buffer, stopping_delta)
        buffer = stopped_buffer if stopped else buffer - 1
        last = i == n - 1
        if i != 0 and (grip[i] != prev or last or stopped):
            keyframes.append(i)
        prev = grip[i]
    if len(keyframes) > 1 and keyframes[-1] - 1 == keyframes[-2]:
        keyframes.pop(-2)
    return keyframes


def discover_from_trajectory(traj: Mapping[str, np.ndarray], **kwargs) -> list[int]:
    """:func:`discover_keyframes` on a lexibench dense trajectory (``StepResult.trajectory``
    fields, or a demo read by :func:`lexibench_plugins.maniskill.demos.load_demos`)."""
    vel = np.asarray(traj["joint_velocities"])
    closed = np.asarray(traj["gripper_closed"]).reshape(-1)
    return discover_keyframes(vel, closed < 0.5, **kwargs)


@dataclass(frozen=True)
class KeyframeMatch:
    """How well discovered keyframes recover reference ones."""

    matched: int  # reference keyframes with a discovered keyframe within the tolerance
    reference: int
    discovered: int
    max_offset: int  # largest |discovered - reference| among matched pairs (frames)

    @property
    def recall(self) -> float:
        """Fraction of reference keyframes recovered."""
        return self.matched / self.reference if self.reference else 1.0

    @property
    def precision(self) -> float:
        """Fraction of discovered keyframes that match a reference one."""
        return self.matched / self.discovered if self.discovered else 1.0


def match_keyframes(discovered: list[int], reference: list[int], tolerance: int) -> KeyframeMatch:
    """Match discovered to reference keyframes one-to-one, in order, within ``tolerance``
    frames (greedy on the sorted lists: keyframes are ordered in time)."""
    d = sorted(int(x) for x in discovered)
    r = sorted(int(x) for x in reference)
    i = j = matched = worst = 0
    while i < len(d) and j < len(r):
        off = d[i] - r[j]
        if abs(off) <= tolerance:
            matched += 1
            worst = max(worst, abs(off))
            i += 1
            j += 1
        elif off < 0:
            i += 1
        else:
            j += 1
    return KeyframeMatch(matched=matched, reference=len(r), discovered=len(d), max_offset=worst)

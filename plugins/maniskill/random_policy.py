"""The ``random`` backbone: uniform keyframes in the workspace, the floor of every table."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from lexibench.interfaces import EpisodeContext, KeyframeAction, Observation, Policy

#: Where random keyframes are drawn (metres, world frame): the table-top workspace of
#: ManiSkill's tasks, from 2 cm above the table top (a TCP lower than that would put the
#: fingers into the table).
DEFAULT_BOUNDS = ((-0.3, -0.35, 0.02), (0.3, 0.35, 0.45))

#: The TCP pointing straight down with ManiSkill's default Panda orientation (wxyz).
TOP_DOWN = np.array([0.0, 1.0, 0.0, 0.0])


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ])


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


class RandomPolicy(Policy):
    """Uniform random keyframes: position in ``bounds``, top-down orientation with a random
    yaw and a tilt of at most ``max_tilt_deg``, random gripper and collision flag.

    Seeded from the episode's ``env_seed`` (plus ``seed``), so an episode is reproducible.
    """

    def __init__(self, bounds: Sequence[Sequence[float]] = DEFAULT_BOUNDS, max_tilt_deg: float = 15.0,
                 seed: int = 0):
        b = np.asarray(bounds, dtype=np.float64)
        if b.shape != (2, 3) or np.any(b[0] > b[1]):
            raise ValueError("bounds must be [[xmin, ymin, zmin], [xmax, ymax, zmax]]")
        self.bounds = b
        self.max_tilt = float(np.radians(max_tilt_deg))
        self.seed = int(seed)
        self._rng = np.random.default_rng(self.seed)

    def reset(self, context: EpisodeContext) -> None:
        """Reseed from the episode's env seed."""
        self._rng = np.random.default_rng([self.seed, int(context.env_seed)])

    def act(self, observation: Observation) -> KeyframeAction:
        """A uniformly random keyframe."""
        rng = self._rng
        position = rng.uniform(self.bounds[0], self.bounds[1])
        yaw = rng.uniform(-np.pi, np.pi)
        tilt_axis_angle = rng.uniform(0.0, 2 * np.pi)
        tilt = rng.uniform(0.0, self.max_tilt)
        tilt_q = _axis_angle([np.cos(tilt_axis_angle), np.sin(tilt_axis_angle), 0.0], tilt)
        q = _quat_mul(tilt_q, _quat_mul(_axis_angle([0.0, 0.0, 1.0], yaw), TOP_DOWN))
        return KeyframeAction(position=position, quaternion=q, gripper_open=bool(rng.random() < 0.5),
                              ignore_collisions=bool(rng.random() < 0.5), info={"policy": "random"})

    def describe(self) -> dict[str, Any]:
        """Configuration for the manifest."""
        return {"backbone": "random", "bounds": self.bounds.tolist(),
                "max_tilt_deg": float(np.degrees(self.max_tilt)), "seed": self.seed}

"""Field-specific preprocessing of the 39-D encoder input (paper, Appendix "Action
Preprocessing and Normalization", Table "Preprocessing of the 39-dimensional encoder input").

Raw robot state (``plugins/maniskill/state.py`` fields) -> one (T, 39) float32 row per frame,
laid out as :data:`lexibench_plugins.lexicon.vqaa.LAYOUT`:

====================  ====  ==============================================================
field                 dim   preprocessing
====================  ====  ==============================================================
tcp_position           3    quantile: ``2 (s - Q01) / max(Q99 - Q01, eps) - 1`` (no clipping)
tcp_quaternion         6    wxyz quaternion -> rotation matrix -> first two columns (no statistics)
joint_positions        7    z-score: ``(s - mu) / max(sigma, eps)`` (population sigma)
joint_velocities       7    quantile
joint_torques          7    quantile
finger_positions       2    z-score
gripper_contact_forces 6    quantile
gripper_closed         1    as is (binary)
====================  ====  ==============================================================

``eps = 1e-6`` (the paper's epsilon_norm). Each scalar dimension gets its own statistics,
shared across all action categories. The statistics are computed once, at build time, over
the frames of the training split's samples (before padding) and stored with the dataset as
``normalization.json``; the paper computes them "from all indexable trajectories under the
dataset root". Using the training split only keeps the held-out episodes out of the
statistics; computing them over ``split="all"`` would restore the paper's choice.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from lexibench import atomic
from lexibench.errors import LexibenchError

#: The paper's epsilon_norm (lower bound of both denominators).
EPS_NORM = 1e-6

#: Raw state field -> preprocessing, in the order of the 39-D layout.
FIELD_METHODS: dict[str, str] = {
    "tcp_position": "quantile",
    "tcp_quaternion": "rot6d",
    "joint_positions": "zscore",
    "joint_velocities": "quantile",
    "joint_torques": "quantile",
    "finger_positions": "zscore",
    "gripper_contact_forces": "quantile",
    "gripper_closed": "binary",
}
#: Output width of each field after preprocessing.
FIELD_OUT_DIMS = {"tcp_position": 3, "tcp_quaternion": 6, "joint_positions": 7, "joint_velocities": 7,
                  "joint_torques": 7, "finger_positions": 2, "gripper_contact_forces": 6, "gripper_closed": 1}
INPUT_DIM = 39
STATS_VERSION = 1


def quat_to_rotmat(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of wxyz quaternions (..., 4); the quaternion is unit-normalized first."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.maximum(np.linalg.norm(q, axis=-1, keepdims=True), 1e-12)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3), dtype=np.float64)
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def quat_to_rot6d(q: np.ndarray) -> np.ndarray:
    """The paper's 6-D rotation (Eq. rotation-6d): the first column of R, then the second, (..., 6)."""
    R = quat_to_rotmat(q)
    return np.concatenate([R[..., :, 0], R[..., :, 1]], axis=-1)


def quantile_normalize(s: np.ndarray, q01: np.ndarray, q99: np.ndarray, eps: float = EPS_NORM) -> np.ndarray:
    """``2 (s - Q01) / max(Q99 - Q01, eps) - 1`` per dimension, unclipped."""
    q01 = np.asarray(q01, dtype=np.float64)
    q99 = np.asarray(q99, dtype=np.float64)
    return 2.0 * (np.asarray(s, dtype=np.float64) - q01) / np.maximum(q99 - q01, eps) - 1.0


def zscore_normalize(s: np.ndarray, mu: np.ndarray, sigma: np.ndarray, eps: float = EPS_NORM) -> np.ndarray:
    """``(s - mu) / max(sigma, eps)`` per dimension."""
    return (np.asarray(s, dtype=np.float64) - np.asarray(mu, dtype=np.float64)) / np.maximum(
        np.asarray(sigma, dtype=np.float64), eps)


def compute_stats(trajectories: Iterable[Mapping[str, np.ndarray]]) -> dict[str, Any]:
    """Per-dimension statistics of every quantile / z-score field over all frames of ``trajectories``.

    Quantiles use numpy's default (linear) interpolation; sigma is the population standard
    deviation (ddof = 0), as the paper states.
    """
    frames: dict[str, list[np.ndarray]] = {k: [] for k, m in FIELD_METHODS.items() if m in ("quantile", "zscore")}
    samples = 0
    for traj in trajectories:
        samples += 1
        for name in frames:
            if name not in traj:
                raise LexibenchError(f"trajectory lacks state field {name!r}")
            frames[name].append(np.asarray(traj[name], dtype=np.float64).reshape(len(traj[name]), -1))
    if samples == 0:
        raise LexibenchError("no trajectories to compute normalization statistics from")
    fields: dict[str, Any] = {}
    total = 0
    for name, method in FIELD_METHODS.items():
        if name not in frames:
            fields[name] = {"method": method}
            continue
        data = np.concatenate(frames[name], axis=0)
        total = len(data)
        if method == "quantile":
            fields[name] = {"method": method, "q01": np.quantile(data, 0.01, axis=0).tolist(),
                            "q99": np.quantile(data, 0.99, axis=0).tolist()}
        else:
            fields[name] = {"method": method, "mean": data.mean(axis=0).tolist(), "std": data.std(axis=0).tolist()}
    return {"version": STATS_VERSION, "eps": EPS_NORM, "fields": fields, "samples": samples, "frames": total}


class Normalizer:
    """Applies stored statistics: raw state dict -> (T, 39) float32 encoder input."""

    def __init__(self, stats: Mapping[str, Any]):
        try:
            self.eps = float(stats.get("eps", EPS_NORM))
            fields = stats["fields"]
            self._params: dict[str, tuple[str, np.ndarray | None, np.ndarray | None]] = {}
            for name, method in FIELD_METHODS.items():
                f = fields[name]
                if f["method"] != method:
                    raise ValueError(f"{name}: method {f['method']!r}, expected {method!r}")
                if method == "quantile":
                    self._params[name] = (method, np.asarray(f["q01"], float), np.asarray(f["q99"], float))
                elif method == "zscore":
                    self._params[name] = (method, np.asarray(f["mean"], float), np.asarray(f["std"], float))
                else:
                    self._params[name] = (method, None, None)
        except (KeyError, TypeError, ValueError) as exc:
            raise LexibenchError(f"malformed normalization statistics: {exc}") from None
        self.stats = dict(stats)

    def __call__(self, state: Mapping[str, np.ndarray]) -> np.ndarray:
        parts = []
        for name, (method, a, b) in self._params.items():
            s = np.asarray(state[name], dtype=np.float64)
            if method == "quantile":
                parts.append(quantile_normalize(s, a, b, self.eps))
            elif method == "zscore":
                parts.append(zscore_normalize(s, a, b, self.eps))
            elif method == "rot6d":
                parts.append(quat_to_rot6d(s))
            else:
                parts.append(s.reshape(len(s), 1))
        return np.concatenate(parts, axis=1).astype(np.float32)


def save_stats(path: str | Path, stats: Mapping[str, Any]) -> Path:
    """Write ``stats`` as JSON, atomically."""
    path = Path(path)
    atomic.write_json(path, stats, indent=1)
    return path


def load_stats(path: str | Path) -> dict[str, Any]:
    """Read a ``normalization.json`` (LexibenchError when missing or malformed)."""
    path = Path(path)
    try:
        stats = json.loads(path.read_text())
    except FileNotFoundError:
        raise LexibenchError(f"normalization statistics {path} not found") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise LexibenchError(f"cannot read normalization statistics {path}: {exc}") from None
    Normalizer(stats)  # validates
    return stats

"""Synthetic atomic-action segments with the AtomAction batch layout, for tests and smoke runs.

Each segment is one of several action types with a distinct end-effector path, rotation,
gripper pattern, contact-force profile and visual change, so a healthy VQAA separates the
types in its codes. Values are generated already normalized (positions roughly in [-1, 1],
6-D rotations from real rotation matrices, binary gripper state), and segments belong to
"tasks" that shift positions, object colors and speeds so that grouped cross-validation by
task is meaningful.

:func:`collate_segments` pads a list of items to the longest segment and builds the mask; the
real AtomAction dataset (issue 5) yields items of the same form.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
import torch
from torch.utils.data import Dataset

ACTION_TYPES = ("reach", "lift", "push", "rotate", "grasp", "place")


def _rot6d_yaw(yaw: np.ndarray, tilt: float) -> np.ndarray:
    """6-D rotation (first two columns of R) for a gripper pointing down, yawed by ``yaw`` (T,)."""
    c, s = np.cos(yaw), np.sin(yaw)
    ct, st = math.cos(math.pi + tilt), math.sin(math.pi + tilt)
    # R = Rz(yaw) @ Rx(pi + tilt): gripper facing down, slightly tilted
    col1 = np.stack([c, s, np.zeros_like(c)], axis=-1)
    col2 = np.stack([-s * ct, c * ct, np.full_like(c, st)], axis=-1)
    return np.concatenate([col1, col2], axis=-1)


def _smooth(p: np.ndarray) -> np.ndarray:
    return 3 * p ** 2 - 2 * p ** 3


class SyntheticSegments(Dataset):
    """``n`` synthetic segments over ``len(types)`` action types and ``num_tasks`` tasks (deterministic per seed)."""

    def __init__(self, n: int = 512, num_tasks: int = 8, types: Sequence[str] = ACTION_TYPES, min_len: int = 24,
                 max_len: int = 48, image_size: int = 128, images: bool = True, seed: int = 0):
        unknown = set(types) - set(ACTION_TYPES)
        if unknown:
            raise ValueError(f"unknown synthetic action types: {sorted(unknown)}")
        self.label_names = list(types)
        self.image_size, self.images = image_size, images
        self.normalization = {"kind": "synthetic", "note": "generated already normalized"}
        rng = np.random.default_rng(seed)
        # fixed "robot": joint readings are a nonlinear function of the pose (shared by all segments)
        self._W = rng.normal(0, 0.6, size=(9, 7))
        self._task_params = [
            {"offset": rng.uniform(-0.25, 0.25, size=3), "speed": rng.uniform(0.8, 1.2),
             "color": rng.uniform(0.3, 1.0, size=3), "background": rng.uniform(0.1, 0.4, size=3)}
            for _ in range(num_tasks)
        ]
        self.items: list[dict[str, Any]] = []
        for i in range(n):
            task = int(rng.integers(num_tasks))
            label = int(rng.integers(len(types)))
            self.items.append(self._make(rng, label, task, int(rng.integers(min_len, max_len + 1))))

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, i: int) -> dict[str, Any]:
        return self.item(i)

    def item(self, i: int, images: bool = True) -> dict[str, Any]:
        """Item ``i``; ``images=False`` skips the boundary images (as the AtomAction dataset does)."""
        item = self.items[i]
        out = {"x": torch.from_numpy(item["x"]), "label": item["label"], "task": item["task"]}
        if images and self.images:
            out["start_image"] = torch.from_numpy(self._render(item["scene"], end=False))
            out["end_image"] = torch.from_numpy(self._render(item["scene"], end=True))
        return out

    # ------------------------------------------------------------------ generation
    def _make(self, rng: np.random.Generator, label: int, task: int, T: int) -> dict[str, Any]:
        kind = self.label_names[label]
        tp = self._task_params[task]
        p = _smooth(np.linspace(0.0, 1.0, T))
        p0 = rng.uniform(-0.4, 0.4, size=3) + tp["offset"]
        yaw0 = rng.uniform(-1.0, 1.0)
        amp = tp["speed"] * rng.uniform(0.8, 1.2)
        delta = np.zeros(3)
        yaw = np.full(T, yaw0)
        closed = np.zeros(T)
        force = np.zeros((T, 6))
        if kind == "reach":
            delta = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), -0.6]) * 0.5 * amp
        elif kind == "lift":
            delta = np.array([0.0, 0.0, 0.7 * amp])
            closed[:] = 1
            force[:, [2, 5]] = 0.8
        elif kind == "push":
            direction = rng.choice([-1.0, 1.0])
            delta = np.array([0.8 * amp * direction, 0.0, 0.0])
            closed[:] = 1
            force[:, [0, 3]] = 0.6 * direction
        elif kind == "rotate":
            delta = rng.normal(0, 0.03, size=3)
            yaw = yaw0 + rng.choice([-1.0, 1.0]) * (math.pi / 2) * p * amp
            closed[:] = 1
            force[:, [1, 4]] = 0.4
        elif kind == "grasp":
            delta = np.array([0.0, 0.0, -0.25 * amp])
            closed[int(0.6 * T):] = 1
            force[int(0.6 * T):, [1, 4]] = 0.9
        elif kind == "place":
            delta = np.array([0.0, 0.0, -0.35 * amp])
            closed[: int(0.7 * T)] = 1
            force[: int(0.7 * T), [2, 5]] = 0.5
        pos = p0[None] + p[:, None] * delta[None] + rng.normal(0, 0.005, size=(T, 3))
        rot = _rot6d_yaw(yaw, tilt=rng.normal(0, 0.05))
        ee = np.concatenate([pos, rot], axis=1)
        qpos = np.tanh(ee @ self._W) + rng.normal(0, 0.01, size=(T, 7))
        qvel = np.gradient(qpos, axis=0) * T / 10.0
        torque = 0.5 * closed[:, None] * np.tanh(self._W[:7].sum(0))[None] + 0.2 * qvel + rng.normal(0, 0.02, (T, 7))
        # finger joints: open = +1, closed = -1 (z-scored), moving over a few steps after the state flips
        fingers = np.convolve(1 - 2 * closed, np.ones(3) / 3, mode="same")
        fingers[0], fingers[-1] = 1 - 2 * closed[0], 1 - 2 * closed[-1]
        grip_q = np.stack([fingers, fingers], axis=1) + rng.normal(0, 0.01, (T, 2))
        force = force + rng.normal(0, 0.02, (T, 6))
        x = np.concatenate([ee, qpos, qvel, torque, grip_q, force, closed[:, None]], axis=1).astype(np.float32)
        scene = {"kind": kind, "p0": p0, "p1": p0 + delta, "yaw0": float(yaw[0]), "yaw1": float(yaw[-1]),
                 "closed0": bool(closed[0]), "closed1": bool(closed[-1]), "color": tp["color"], "bg": tp["background"]}
        return {"x": x, "label": label, "task": f"task{task:02d}", "scene": scene}

    def _render(self, scene: dict[str, Any], end: bool) -> np.ndarray:
        """A top-down picture: background, the object (a square) and the gripper (a bar)."""
        S = self.image_size
        img = np.ones((3, S, S), np.float32) * scene["bg"][:, None, None].astype(np.float32)
        ee = scene["p1"] if end else scene["p0"]
        obj = scene["p0"].copy()
        kind = scene["kind"]
        if end and kind in ("lift", "push", "place"):
            obj = scene["p1"].copy()
        size = 0.12 + (0.06 * obj[2] if kind == "lift" and end else 0.0)

        def px(v: float) -> int:
            return int(np.clip((v + 1) / 2 * S, 0, S - 1))

        half = max(1, int(size * S / 2))
        cx, cy = px(obj[0]), px(obj[1])
        color = scene["color"].astype(np.float32)
        if kind == "rotate" and end:
            color = color[::-1].copy()  # a visibly different face after the rotation
        img[:, max(0, cy - half):cy + half, max(0, cx - half):cx + half] = color[:, None, None]
        # gripper bar, oriented by yaw and thicker when closed
        yaw = scene["yaw1"] if end else scene["yaw0"]
        closed = scene["closed1"] if end else scene["closed0"]
        gx, gy = px(ee[0]), px(ee[1])
        for t in np.linspace(-1, 1, 2 * S // 8):
            x = int(np.clip(gx + t * S / 10 * math.cos(yaw), 0, S - 1))
            y = int(np.clip(gy + t * S / 10 * math.sin(yaw), 0, S - 1))
            w = 3 if closed else 1
            img[:, max(0, y - w):y + w, max(0, x - w):x + w] = 1.0
        return img


def collate_segments(items: list[dict[str, Any]]) -> dict[str, Any]:
    """Pad segments to the longest one: x (B, T, 39), mask (B, T) bool, images, label (B,), task list."""
    lengths = [int(it["x"].shape[0]) for it in items]
    T = max(lengths)
    x = torch.zeros(len(items), T, items[0]["x"].shape[1], dtype=torch.float32)
    mask = torch.zeros(len(items), T, dtype=torch.bool)
    for i, (it, n) in enumerate(zip(items, lengths)):
        x[i, :n] = torch.as_tensor(it["x"], dtype=torch.float32)
        mask[i, :n] = True
    batch: dict[str, Any] = {"x": x, "mask": mask}
    for key in ("start_image", "end_image"):
        if all(key in it for it in items):
            batch[key] = torch.stack([torch.as_tensor(it[key], dtype=torch.float32) for it in items])
    if all("label" in it for it in items):
        batch["label"] = torch.as_tensor([int(it["label"]) for it in items], dtype=torch.long)
    if all("task" in it for it in items):
        batch["task"] = [str(it["task"]) for it in items]
    return batch

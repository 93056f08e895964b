"""The AtomAction PyTorch Dataset: normalized 39-D segments, boundary images, descriptions.

Items are dicts with the layout VQAA trains on (:func:`lexibench_plugins.lexicon.vqaa.synthetic.collate_segments`):

- ``x`` (T, 39) float32: the phase's state after the paper's field-specific preprocessing
  (:mod:`.normalize`, statistics from the dataset's ``normalization.json``)
- ``start_image`` / ``end_image`` (3, H, W) float32 in [0, 1]: the boundary views of one camera
  (``camera``, default ``front``), resized to ``image_size`` when given
- ``label`` (int index into :data:`label_names`, the 18 atomic actions in the paper's order),
  ``action`` (the label name), ``task``, ``id``, ``descriptions`` (style -> text)

:func:`collate` pads a list of items to the longest one with a validity mask.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np
import torch
from torch.utils.data import Dataset

from lexibench.errors import LexibenchError
from lexibench_plugins.maniskill.atomic_actions import ATOMIC_ACTIONS

from . import store
from .normalize import Normalizer, load_stats

#: Label index -> atomic action (the paper's 18 types, in ``ATOMIC_ACTIONS`` order).
label_names: list[str] = list(ATOMIC_ACTIONS)
SPLITS = ("train", "val", "all")
TASK_SPLITS = ("seen", "unseen", "extra")


def _as_list(value: str | Sequence[str] | None) -> list[str] | None:
    if value is None:
        return None
    if isinstance(value, str):
        return [v for v in value.split(",") if v]
    return list(value)


class AtomActionDataset(Dataset):
    """The segments of a built AtomAction dataset (``lexibench dataset build``), filtered.

    ``split``: "train" / "val" / "all": a deterministic hold-out by episode (task, env seed):
    an episode is in "val" when its hash fraction is below ``val_fraction`` (all its phases
    together, so no episode is on both sides). ``actions`` / ``tasks``: keep only these labels
    / tasks; ``task_split``: the suite tasks' split (seen, unseen, extra), one or several.
    ``images=False`` skips the image reads (``x`` only).
    """

    def __init__(self, dataset_dir: str | Path, split: str = "train", actions: Sequence[str] | None = None,
                 tasks: Sequence[str] | None = None, task_split: str | Sequence[str] | None = None,
                 image_size: int | None = None, images: bool = True, val_fraction: float = 0.1, seed: int = 0,
                 camera: str = "front"):
        self.root = store.check_dataset_dir(dataset_dir)
        if split not in SPLITS:
            raise LexibenchError(f"unknown split {split!r} (train, val or all)")
        if not 0.0 <= float(val_fraction) < 1.0:
            raise LexibenchError(f"val_fraction must be in [0, 1), got {val_fraction}")
        if image_size is not None and int(image_size) < 1:
            raise LexibenchError(f"image_size must be positive, got {image_size}")
        self.manifest = store.read_manifest(self.root)
        self.normalization = load_stats(self.root / "normalization.json")
        self._normalizer = Normalizer(self.normalization)
        self.label_names = list(label_names)
        self.split, self.val_fraction, self.seed = split, float(val_fraction), int(seed)
        self.image_size = None if image_size is None else int(image_size)
        self.images = bool(images)
        cams = self.manifest.get("cameras") or []
        if self.images and camera not in cams:
            raise LexibenchError(f"unknown camera {camera!r} (dataset has: {', '.join(cams) or 'none'})")
        self.camera = camera
        df = store.read_index(self.root)
        all_tasks = set(df["task"].unique())
        self.styles = [c[len("desc_"):] for c in store.description_columns(df)]

        acts = _as_list(actions)
        if acts is not None:
            unknown = sorted(set(acts) - set(self.label_names))
            if unknown:
                raise LexibenchError(f"unknown action(s) {', '.join(unknown)} (one of: {', '.join(self.label_names)})")
            df = df[df["action"].isin(acts)]
        tks = _as_list(tasks)
        if tks is not None:
            unknown = sorted(set(tks) - all_tasks)
            if unknown:
                raise LexibenchError(f"unknown task(s) {', '.join(unknown)} (not in {self.root})")
            df = df[df["task"].isin(tks)]
        tsp = _as_list(task_split)
        if tsp is not None:
            bad = sorted(set(tsp) - set(TASK_SPLITS))
            if bad:
                raise LexibenchError(f"unknown task split(s) {', '.join(bad)} (seen, unseen or extra)")
            df = df[df["split"].isin(tsp)]
        if split != "all":
            frac = np.array([store.holdout_fraction(t, s, self.seed) for t, s in zip(df["task"], df["env_seed"])])
            in_val = frac < self.val_fraction if len(df) else np.zeros(0, bool)
            df = df[in_val] if split == "val" else df[~in_val]
        self.index = df.reset_index(drop=True)
        self._rows = self.index.to_dict("records")
        self._reader = store.ShardReader(self.root)
        self._x_cache: dict[int, np.ndarray] = {}

    # ------------------------------------------------------------------ access
    def __len__(self) -> int:
        return len(self._rows)

    @property
    def ids(self) -> list[str]:
        """Sample ids in item order."""
        return [r["id"] for r in self._rows]

    def position(self, sample_id: str) -> int:
        """The item index of a sample id (LexibenchError when it is not in this selection)."""
        for i, r in enumerate(self._rows):
            if r["id"] == sample_id:
                return i
        raise LexibenchError(f"unknown sample id {sample_id!r}")

    def raw_state(self, i: int) -> dict[str, np.ndarray]:
        """The stored (unnormalized) state trajectory of item ``i``."""
        r = self._rows[i]
        return store.read_state(self._reader.group(r["shard"], r["group"]))

    def _image(self, g, which: int) -> torch.Tensor:
        rgb = store.read_view(g, self.camera, which, "rgb")
        img = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1).float().div_(255.0)
        if self.image_size is not None and tuple(img.shape[1:]) != (self.image_size, self.image_size):
            img = torch.nn.functional.interpolate(img[None], size=(self.image_size, self.image_size),
                                                  mode="bilinear", align_corners=False, antialias=True)[0]
            img = img.clamp_(0.0, 1.0)
        return img

    def __getitem__(self, i: int) -> dict[str, Any]:
        return self.item(i)

    def item(self, i: int, images: bool = True) -> dict[str, Any]:
        """Item ``i``; ``images=False`` skips the image reads for this item alone (VQAA's training
        does so for segments whose frozen visual features it already holds)."""
        if not -len(self) <= i < len(self):
            raise IndexError(i)
        i = i % len(self)
        r = self._rows[i]
        g = self._reader.group(r["shard"], r["group"])
        x = self._x_cache.get(i)
        if x is None:
            x = self._normalizer(store.read_state(g))
            self._x_cache[i] = x
        item: dict[str, Any] = {
            "x": torch.from_numpy(x), "label": int(r["label_index"]), "action": r["action"], "task": r["task"],
            "id": r["id"], "descriptions": {s: r[f"desc_{s}"] for s in self.styles},
        }
        if images and self.images:
            item["start_image"] = self._image(g, 0)
            item["end_image"] = self._image(g, 1)
        return item


def collate(items: list[dict[str, Any]]) -> dict[str, Any]:
    """Pad items to the longest segment (``x`` (B, T, 39), ``mask`` (B, T) True on valid steps), stack
    images and labels (:func:`~lexibench_plugins.lexicon.vqaa.synthetic.collate_segments`), and keep
    ``id``, ``action`` and ``descriptions`` as lists."""
    from lexibench_plugins.lexicon.vqaa.synthetic import collate_segments

    if not items:
        raise LexibenchError("cannot collate an empty batch")
    batch = collate_segments(items)
    batch["length"] = torch.as_tensor([int(it["x"].shape[0]) for it in items], dtype=torch.long)
    for key in ("id", "action", "descriptions"):
        if all(key in it for it in items):
            batch[key] = [it[key] for it in items]
    return batch

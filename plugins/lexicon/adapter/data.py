"""Adapter samples: demonstration segments, their frozen-encoder tokens, group splits,
and the samples of a built AtomAction dataset labelled by the frozen lexicon."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import torch

from lexibench.errors import LexibenchError
from .config import AdapterConfig


# -- data ------------------------------------------------------------------------------
@dataclass
class AdapterSample:
    """One demonstration segment as the adapter sees it (before encoding)."""

    images: dict[str, np.ndarray]  # camera -> (3, H, W) float in [0, 1] at the segment's start
    instructions: list[str]  # subtask phrasings (e.g. the segment's eight descriptions)
    global_index: int | None  # the frozen lexicon's labels
    detail_indices: list[int] | None
    group: str = ""  # held-out splits keep whole episodes together
    task: str = ""
    label: str = ""


@dataclass
class EncodedSet:
    """Cached frozen-encoder outputs of a list of samples."""

    visual: torch.Tensor  # (N, cameras, 64, C_v) float16
    text: torch.Tensor  # (U, 77, C_t) float16, one row per unique instruction
    text_valid: torch.Tensor  # (U, 77) bool
    text_choices: list[list[int]]  # per sample: rows of `text` it may use
    k_g: torch.Tensor  # (N,)
    k_d: torch.Tensor  # (N, N_d)
    groups: list[str]
    tasks: list[str] = field(default_factory=list)
    labels: list[str] = field(default_factory=list)


def encode_samples(samples: Sequence[AdapterSample], cfg: AdapterConfig, image_tokenizer=None, text_tokenizer=None,
                   batch: int = 32, progress: Callable[[int, int], None] | None = None) -> EncodedSet:
    """Run the frozen encoders once over ``samples`` (the adapter then trains on the cache)."""
    from ..encoders import FrozenImageTokenizer, FrozenTextTokenizer

    image_tokenizer = image_tokenizer or FrozenImageTokenizer(grid=int(math.isqrt(cfg.tokens_per_camera)))
    text_tokenizer = text_tokenizer or FrozenTextTokenizer(cfg.text_positions)
    vis = []
    for start in range(0, len(samples), batch):
        chunk = samples[start:start + batch]
        per_cam = []
        for cam in cfg.cameras:
            try:
                imgs = torch.stack([torch.as_tensor(s.images[cam], dtype=torch.float32) for s in chunk])
            except KeyError:
                raise LexibenchError(f"a segment has no {cam!r} image (the adapter needs {list(cfg.cameras)})") from None
            per_cam.append(image_tokenizer(imgs))
        vis.append(torch.stack(per_cam, 1).half())
        if progress:
            progress(min(start + batch, len(samples)), len(samples))
    strings: dict[str, int] = {}
    choices = []
    for s in samples:
        rows = []
        for text in s.instructions or [""]:
            rows.append(strings.setdefault(text, len(strings)))
        choices.append(rows)
    texts = list(strings)
    tok, valid = [], []
    for start in range(0, len(texts), 64):
        t, v = text_tokenizer(texts[start:start + 64])
        tok.append(t.half())
        valid.append(v)
    n_d = cfg.num_detail_codes
    return EncodedSet(
        visual=torch.cat(vis) if vis else torch.zeros(0, len(cfg.cameras), cfg.tokens_per_camera, cfg.visual_dim),
        text=torch.cat(tok) if tok else torch.zeros(0, cfg.text_positions, cfg.text_dim),
        text_valid=torch.cat(valid) if valid else torch.zeros(0, cfg.text_positions, dtype=torch.bool),
        text_choices=choices,
        k_g=torch.as_tensor([s.global_index if s.global_index is not None else -1 for s in samples], dtype=torch.long),
        k_d=torch.as_tensor([s.detail_indices if s.detail_indices is not None else [-1] * n_d for s in samples],
                            dtype=torch.long).reshape(len(samples), n_d),
        groups=[s.group for s in samples], tasks=[s.task for s in samples], labels=[s.label for s in samples])


def split_by_group(groups: Sequence[str], val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic held-out split keeping each group (episode) on one side."""
    names = sorted(set(groups))
    rng = np.random.RandomState(seed)
    rng.shuffle(names)
    n_val = int(round(len(names) * val_fraction)) if len(names) > 1 else 0
    val = set(names[:n_val])
    idx = np.arange(len(groups))
    is_val = np.array([g in val for g in groups], dtype=bool)
    return idx[~is_val], idx[is_val]


def _batch(enc: EncodedSet, rows: np.ndarray, rng: np.random.RandomState | None):
    text_rows = [enc.text_choices[i][rng.randint(len(enc.text_choices[i]))] if rng is not None
                 else enc.text_choices[i][0] for i in rows]
    return (enc.visual[rows].float(), enc.text[text_rows].float(), enc.text_valid[text_rows],
            enc.k_g[rows], enc.k_d[rows])




# -- AtomAction -> adapter samples -------------------------------------------------------
def samples_from_dataset(dataset_dir: str | Path, lexicon: Any, cfg: AdapterConfig, split: str = "all",
                         batch: int = 64, **filters: Any) -> list[AdapterSample]:
    """Adapter samples from a built AtomAction dataset, labelled by the frozen lexicon.

    Each segment gives the start views of ``cfg.cameras``, its eight descriptions as the
    subtask phrasings (one drawn per step in training, as a planner's wording varies), and
    the global / detail indices the frozen VQAA encoder assigns to its trajectory.
    Episodes (task + env seed) group the held-out split.
    """
    from ..dataset.loader import AtomActionDataset, collate

    views = {cam: AtomActionDataset(dataset_dir, split=split, camera=cam, **filters) for cam in cfg.cameras}
    first = views[cfg.cameras[0]]
    if not len(first):
        raise LexibenchError(f"no AtomAction segments in {dataset_dir} for this selection")
    out: list[AdapterSample] = []
    for start in range(0, len(first), batch):
        rows = range(start, min(start + batch, len(first)))
        items = {cam: [views[cam][i] for i in rows] for cam in cfg.cameras}
        base = items[cfg.cameras[0]]
        g_idx, d_idx, _, _ = lexicon.encode(collate(base))
        for j, it in enumerate(base):
            episode = it["id"].rsplit("/", 1)[0]  # "<task>/v<variation>/e<episode>"
            out.append(AdapterSample(
                images={cam: items[cam][j]["start_image"].numpy() for cam in cfg.cameras},
                instructions=[t for t in it["descriptions"].values() if t],
                global_index=None if g_idx is None else int(g_idx[j]),
                detail_indices=None if d_idx is None else [int(v) for v in d_idx[j]],
                group=episode, task=it["task"], label=it["action"]))
    return out

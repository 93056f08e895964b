"""VQAA checkpoints: a directory with the weights (safetensors), the metadata (JSON) and the optimizer.

``model.safetensors``
    every parameter and buffer of the model (codebooks and their usage counters included)
``checkpoint.json``
    format tag, the full config, the training step, the normalization statistics (or their
    reference) the weights expect, the dataset it was trained on, and the loss history
``optimizer.pt``
    optimizer, learning-rate schedule and RNG states (only for ``--resume``), read with
    ``torch.load(weights_only=True)``: tensors and plain containers only, no code runs

Any missing or unreadable part raises one :class:`~lexibench.errors.LexibenchError` line.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from lexibench import atomic
from lexibench.errors import LexibenchError

FORMAT = "lexibench-vqaa"
VERSION = 1
WEIGHTS, META, OPTIM = "model.safetensors", "checkpoint.json", "optimizer.pt"
#: config options added after checkpoints were written, with the behaviour those checkpoints had
#: (NSVQ's re-seeding rule, no feature norm, an encoder and codebooks that train to the end,
#: no settle pass)
OPTIONS_BEFORE = {"replace_from": "used", "code_norm": False, "freeze_codes_fraction": 1.0, "settle_passes": 0}


def checkpoint_dir(path: str | Path) -> Path:
    """Accept the checkpoint directory or any file inside it."""
    p = Path(path)
    return p.parent if p.is_file() else p


def save_checkpoint(path: str | Path, model, meta: dict[str, Any], training_state: dict[str, Any] | None = None) -> Path:
    """Write weights, metadata (with the model's config) and the optional training state atomically."""
    import torch
    from safetensors.torch import save_model

    d = Path(path)
    d.mkdir(parents=True, exist_ok=True)
    meta = {"format": FORMAT, "version": VERSION, "config": model.config.to_dict(), **meta}
    with atomic.atomic_path(d / WEIGHTS) as tmp:
        save_model(model, str(tmp))
    if training_state is not None:
        with atomic.atomic_path(d / OPTIM) as tmp:
            torch.save(training_state, tmp)
    atomic.write_json(d / META, meta, indent=2, default=str)  # last: a checkpoint.json means the weights beside it are complete
    return d


def read_meta(path: str | Path) -> dict[str, Any]:
    d = checkpoint_dir(path)
    f = d / META
    if not d.exists():
        raise LexibenchError(f"checkpoint {d} does not exist")
    if not f.exists():
        raise LexibenchError(f"{d} is not a VQAA checkpoint (no {META})")
    try:
        meta = json.loads(f.read_text())
    except (OSError, ValueError) as exc:
        raise LexibenchError(f"corrupt VQAA checkpoint {d}: cannot read {META} ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT or "config" not in meta:
        raise LexibenchError(f"corrupt VQAA checkpoint {d}: {META} is not a {FORMAT} record")
    if isinstance(meta["config"], dict):  # options a checkpoint written before them was trained without
        for key, value in OPTIONS_BEFORE.items():
            meta["config"].setdefault(key, value)
    return meta


def load_checkpoint(path: str | Path, map_location: str = "cpu"):
    """(model, meta) from a checkpoint directory; the model is in eval mode."""
    from safetensors import SafetensorError
    from safetensors.torch import load_model

    from .config import VQAAConfig
    from .model import VQAA

    d = checkpoint_dir(path)
    meta = read_meta(d)
    try:
        config = VQAAConfig.from_dict(meta["config"])
    except TypeError as exc:
        raise LexibenchError(f"corrupt VQAA checkpoint {d}: bad config ({exc})") from None
    if not (d / WEIGHTS).exists():
        raise LexibenchError(f"corrupt VQAA checkpoint {d}: {WEIGHTS} is missing")
    model = VQAA(config)
    try:
        missing, unexpected = load_model(model, str(d / WEIGHTS), strict=False, device=map_location)
    except RuntimeError as exc:  # shapes that do not match the config
        detail = " ".join(str(exc).split())[:200]
        raise LexibenchError(f"corrupt VQAA checkpoint {d}: weights do not match its config ({detail} ...)") from None
    except (SafetensorError, OSError, ValueError) as exc:
        detail = " ".join(str(exc).split())[:200]
        raise LexibenchError(f"corrupt VQAA checkpoint {d}: cannot read {WEIGHTS} ({detail})") from None
    if missing or unexpected:
        names = ", ".join(list(missing)[:3] + list(unexpected)[:3])
        raise LexibenchError(f"corrupt VQAA checkpoint {d}: weights do not match its config ({names} ...)")
    model.eval()
    return model, meta


def load_training_state(path: str | Path) -> dict[str, Any]:
    import torch

    f = checkpoint_dir(path) / OPTIM
    if not f.exists():
        raise LexibenchError(f"cannot resume from {f.parent}: {OPTIM} is missing")
    import warnings

    try:  # weights_only: tensors, numbers, strings and containers; a pickled object never runs
        with warnings.catch_warnings():  # torch warns about a raw pickle before refusing it: one line is ours
            warnings.simplefilter("ignore")
            return torch.load(f, map_location="cpu", weights_only=True)
    except Exception as exc:  # pickle/zip errors of a truncated file, or a forbidden global
        raise LexibenchError(f"cannot resume from {f.parent}: {OPTIM} is corrupt or holds more than tensors "
                             f"({type(exc).__name__})") from None

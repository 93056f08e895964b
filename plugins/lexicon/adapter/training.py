"""Training and evaluating the adapter, and its safetensors checkpoints."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch

from lexibench import atomic
from lexibench.errors import LexibenchError
from .config import CONFIG_FILE, META_FILE, WEIGHTS_FILE, AdapterConfig
from .data import EncodedSet, _batch, split_by_group
from .model import SceneAwareAdapter, adapter_loss


def evaluate(model: SceneAwareAdapter, enc: EncodedSet, rows: np.ndarray) -> dict[str, float]:
    """Top-1 accuracy of the global and detail indices on ``rows`` (first phrasing of each)."""
    model.eval()
    out = {"segments": int(len(rows))}
    if not len(rows):
        return out
    hits_g = hits_d = total_d = 0
    for start in range(0, len(rows), 256):
        v, t, tv, kg, kd = _batch(enc, rows[start:start + 256], None)
        gl, dl = model(v, t, tv)
        if gl is not None:
            hits_g += int((gl.argmax(-1) == kg).sum())
        if dl is not None:
            hits_d += int((dl.argmax(-1) == kd).sum())
            total_d += kd.numel()
    if model.f_g is not None:
        out["global_top1"] = hits_g / len(rows)
    if model.f_d is not None:
        out["detail_top1"] = hits_d / max(1, total_d)
    return out


def majority_baseline(enc: EncodedSet, train_rows: np.ndarray, val_rows: np.ndarray) -> dict[str, float]:
    """Accuracy of always predicting the most frequent training index (what top-1 must beat)."""
    out = {}
    if len(val_rows) and (enc.k_g[train_rows] >= 0).all():
        mode = torch.mode(enc.k_g[train_rows]).values
        out["global_top1_majority"] = float((enc.k_g[val_rows] == mode).float().mean())
    if len(val_rows) and (enc.k_d[train_rows] >= 0).all():
        modes = torch.mode(enc.k_d[train_rows], dim=0).values
        out["detail_top1_majority"] = float((enc.k_d[val_rows] == modes[None]).float().mean())
    return out


def train_adapter(enc: EncodedSet, cfg: AdapterConfig, out_dir: str | Path | None = None,
                  progress: Callable[[int, int, float], None] | None = None,
                  meta: dict[str, Any] | None = None) -> tuple[SceneAwareAdapter, dict[str, Any]]:
    """Train on cached encodings; returns the model and a report (held-out top-1 accuracies)."""
    torch.manual_seed(cfg.seed)
    rng = np.random.RandomState(cfg.seed)
    train_rows, val_rows = split_by_group(enc.groups, cfg.val_fraction, cfg.seed)
    if not len(train_rows):
        raise LexibenchError("no segments to train the adapter on")
    model = SceneAwareAdapter(cfg)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    steps_per_epoch = max(1, math.ceil(len(train_rows) / cfg.batch_size))
    total = steps_per_epoch * cfg.epochs
    warmup = steps_per_epoch * cfg.warmup_epochs

    def lr_at(step: int) -> float:
        if step < warmup:
            return (step + 1) / warmup
        t = (step - warmup) / max(1, total - warmup)
        return 0.5 * (1 + math.cos(math.pi * min(1.0, t)))

    sched = torch.optim.lr_scheduler.LambdaLR(opt, lr_at)
    t0 = time.perf_counter()
    step = 0
    loss_value = float("nan")
    for _epoch in range(cfg.epochs):
        model.train()
        perm = rng.permutation(train_rows)
        for start in range(0, len(perm), cfg.batch_size):
            v, t, tv, kg, kd = _batch(enc, perm[start:start + cfg.batch_size], rng)
            gl, dl = model(v, t, tv)
            loss = adapter_loss(cfg, gl, dl, kg, kd)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            step += 1
            loss_value = float(loss.detach())
            if progress:
                progress(step, total, loss_value)
    report = {"steps": step, "epochs": cfg.epochs, "seconds": time.perf_counter() - t0, "final_loss": loss_value,
              "train_segments": int(len(train_rows)), "val": evaluate(model, enc, val_rows),
              "train": evaluate(model, enc, train_rows), **majority_baseline(enc, train_rows, val_rows)}
    if out_dir is not None:
        save_adapter(out_dir, model, {**(meta or {}), "report": report})
    return model, report


# -- checkpoints -----------------------------------------------------------------------
def save_adapter(out_dir: str | Path, model: SceneAwareAdapter, meta: dict[str, Any]) -> Path:
    """Write config, weights (safetensors) and metadata; each file atomically."""
    from safetensors.torch import save_file

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    atomic.write_json(out / CONFIG_FILE, model.config.to_dict(), indent=2)
    atomic.write_json(out / META_FILE, meta, indent=2, default=str)
    with atomic.atomic_path(out / WEIGHTS_FILE) as tmp:
        save_file({k: v.contiguous() for k, v in model.state_dict().items()}, str(tmp))
    return out


def load_adapter(path: str | Path) -> tuple[SceneAwareAdapter, dict[str, Any]]:
    """Load what :func:`save_adapter` wrote (LexibenchError on a missing or corrupt checkpoint)."""
    from safetensors.torch import load_file

    p = Path(path)
    for name in (CONFIG_FILE, WEIGHTS_FILE):
        if not (p / name).is_file():
            raise LexibenchError(f"no adapter checkpoint at {p} (missing {name}); train one with "
                                 "`lexibench train adapter`")
    try:
        cfg = AdapterConfig.from_dict(json.loads((p / CONFIG_FILE).read_text()))
        model = SceneAwareAdapter(cfg)
        model.load_state_dict(load_file(str(p / WEIGHTS_FILE)))
        meta = json.loads((p / META_FILE).read_text()) if (p / META_FILE).is_file() else {}
    except LexibenchError:
        raise
    except Exception as exc:  # safetensors/json/shape errors all mean the same to a user
        raise LexibenchError(f"corrupt adapter checkpoint at {p}: {type(exc).__name__}: {exc}") from None
    return model.eval(), meta

"""Training VQAA (``lexibench train codebook``): the loop, its schedules, checkpoints and loss curves.

Schedules (fractions of the total steps, from the config):

- ``lambda_future`` ramps linearly from 0 to its final value over ``future_ramp_fraction``;
- the visual encoder's LoRA trains until ``freeze_visual_fraction``, after which it is frozen
  and ``lambda_AG`` is 0 (the paper's rule), so the action-grounding branch is skipped;
- dead codes are replaced every ``replace_every`` steps until ``replace_stop_fraction``, so the
  last part of training settles the final codebooks without reassignment;
- the trajectory encoder and the codebooks train until ``freeze_codes_fraction`` (default 0.8;
  1.0: to the end); from there the NSVQ usage counters restart and dead-code replacement is the only
  change to the code assignment, so a replacement after the freeze sees the final features: a
  code it finds in use keeps its segments, a re-seeded codeword keeps the one it was seeded from;
- with ``settle_passes`` (default 10), the last replacement after the freeze (or the freeze
  itself, if no replacement follows it) is followed by passes over the whole training set that
  re-seed every codeword no segment selects (:func:`settle_codes`).

Once the visual encoder is frozen its features are kept per segment (:class:`FrozenVisualFeatures`).

Batches are drawn from a per-epoch permutation seeded by (seed, epoch), so a resumed run
continues the exact batch order.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any, Iterator

import torch

from lexibench.errors import LexibenchError

from .checkpoint import load_checkpoint, load_training_state, read_meta, save_checkpoint
from .config import VQAAConfig
from .model import VQAA
from .synthetic import collate_segments

LOSS_KEYS = ("L_VQAA", "L_AA", "L_pos", "L_rot", "L_grip", "L_sep", "L_AG", "L_future")
STAT_KEYS = ("perplexity_global", "perplexity_detail")  # plotted; quant_error_* is logged too


def lambda_future_at(cfg: VQAAConfig, step: int) -> float:
    ramp = cfg.future_ramp_fraction * cfg.steps
    return cfg.lambda_future if ramp <= 0 else cfg.lambda_future * min(1.0, step / ramp)


def visual_trainable_at(cfg: VQAAConfig, step: int) -> bool:
    return step < cfg.freeze_visual_fraction * cfg.steps


def codes_trainable_at(cfg: VQAAConfig, step: int) -> bool:
    return step < cfg.freeze_codes_fraction * cfg.steps


def freeze_codes(model: VQAA, restart_usage: bool) -> None:
    """Stop the trajectory encoder and the codebooks learning (the optimizer skips parameters
    without gradients); ``restart_usage`` zeroes the NSVQ usage counters, at the freeze itself."""
    books = [vq for vq in (model.global_vq, model.detail_vq) if vq is not None]
    for p in [*model.encoder.parameters(), *(vq.codebook for vq in books)]:
        p.requires_grad = False
    if restart_usage:
        for vq in books:
            vq.restart_usage()


def settle_step(cfg: VQAAConfig) -> int | None:
    """The step after which the settle pass runs (None: none): the last dead-code replacement if
    the codes are frozen by then, else the first frozen step; no pass when the codes never freeze
    or ``settle_passes`` is 0."""
    if not cfg.settle_passes:
        return None
    first = next((s for s in range(cfg.steps) if not codes_trainable_at(cfg, s)), None)
    if first is None:
        return None
    return max((s for s in range(first, cfg.steps) if replace_due(cfg, s)), default=first)


def _item(dataset, i: int, images: bool) -> dict[str, Any]:
    """Item ``i``, with its boundary images only if ``images``: unread where the dataset offers
    ``item(i, images=...)`` (the AtomAction and synthetic ones), else dropped after the read."""
    fetch = getattr(dataset, "item", None)
    it = fetch(i, images=images) if fetch is not None else dataset[i]
    if not images:
        it.pop("start_image", None)
        it.pop("end_image", None)
    return it


@torch.no_grad()
def settle_codes(model: VQAA, dataset, max_passes: int, noise: float, batch_size: int = 256) -> dict[str, Any]:
    """:meth:`NSVQ.settle` on the features of every training segment (the trajectories alone):
    per codebook, codes re-seeded and codes still unused, and the passes allowed."""
    was_training = model.training
    model.eval()
    feats: dict[str, list[torch.Tensor]] = {"global": [], "detail": []}
    try:
        for start in range(0, len(dataset), batch_size):
            b = collate_segments([_item(dataset, i, images=False)
                                  for i in range(start, min(start + batch_size, len(dataset)))])
            enc = model.encoder(b["x"], b["mask"].bool())
            feats["global"].append(enc.u_global)
            feats["detail"].append(enc.u_detail)
    finally:
        model.train(was_training)
    out: dict[str, Any] = {"passes": max_passes}
    for name, vq in (("global", model.global_vq), ("detail", model.detail_vq)):
        if vq is not None:
            reseeded, unused = vq.settle(torch.cat(feats[name]), max_passes, noise)
            out[name] = {"reseeded": reseeded, "unused": unused}
            vq.restart_usage()
    return out


def lambda_ag_at(cfg: VQAAConfig, step: int) -> float:
    return cfg.lambda_ag if visual_trainable_at(cfg, step) else 0.0


def replace_due(cfg: VQAAConfig, step: int) -> bool:
    """Dead-code replacement after ``step`` (0-based) completes: on the period, before the stop."""
    done = step + 1
    return cfg.replace_every > 0 and done % cfg.replace_every == 0 and done <= cfg.replace_stop_fraction * cfg.steps


def lr_factor(cfg: VQAAConfig, step: int) -> float:
    """Linear warm-up, then cosine decay to 10% of the peak learning rate."""
    if step < cfg.warmup_steps:
        return (step + 1) / cfg.warmup_steps
    t = (step - cfg.warmup_steps) / max(1, cfg.steps - cfg.warmup_steps)
    return 0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * min(1.0, t)))


def batch_indices(n: int, batch_size: int, seed: int, start_step: int = 0) -> Iterator[list[int]]:
    """Endless batches of item indices from per-epoch permutations; ``start_step`` skips batches
    already trained on."""
    if n == 0:
        raise LexibenchError("the training dataset holds no segments")
    bs = min(batch_size, n)
    per_epoch = n // bs
    epoch, skip = divmod(start_step, per_epoch)
    while True:
        g = torch.Generator().manual_seed(seed * 1_000_003 + epoch)
        perm = torch.randperm(n, generator=g).tolist()
        for b in range(skip, per_epoch):
            yield perm[b * bs:(b + 1) * bs]
        skip, epoch = 0, epoch + 1


def batches(dataset, batch_size: int, seed: int, start_step: int = 0) -> Iterator[dict[str, Any]]:
    """The collated batches of :func:`batch_indices`."""
    for idx in batch_indices(len(dataset), batch_size, seed, start_step):
        yield collate_segments([dataset[i] for i in idx])


class FrozenVisualFeatures:
    """The frozen visual encoder's patch features of each segment's start and end images, kept.

    Once frozen, the encoder (base and LoRA in eval mode, no gradients) gives a segment the same
    features at every epoch, so they are computed once, in the segment's first batch after the
    freeze, and its later batches skip both the visual encoder and, where the dataset offers
    ``item(i, images=False)``, the image reads. What a step computes is unchanged (up to float
    rounding of a convolution over a different batch). Memory: 2 x num_patches x feature_dim
    floats per segment (EfficientNet-Lite0 at 128 px: 160 KiB, 0.7 GiB for 4,500 segments).
    """

    def __init__(self, model: VQAA, dataset):
        self.model, self.dataset = model, dataset
        self.store: dict[int, tuple[torch.Tensor, torch.Tensor]] = {}

    def batch(self, idx: list[int]) -> dict[str, Any]:
        """The collated batch of items ``idx`` with ``start_features``/``end_features`` instead of images."""
        missing = [k for k, i in enumerate(idx) if i not in self.store]
        items = [_item(self.dataset, i, images=i not in self.store) for i in idx]
        if missing:
            images = [torch.as_tensor(items[k].pop(key), dtype=torch.float32)
                      for key in ("start_image", "end_image") for k in missing]
            feats = self.model.visual_features(torch.stack(images), trainable=False)
            m = len(missing)
            for j, k in enumerate(missing):
                self.store[idx[k]] = (feats[j], feats[m + j])
        batch = collate_segments(items)
        batch["start_features"] = torch.stack([self.store[i][0] for i in idx])
        batch["end_features"] = torch.stack([self.store[i][1] for i in idx])
        return batch


def build_optimizer(model: VQAA, cfg: VQAAConfig):
    """AdamW over every parameter that can train (LoRA included, frozen base excluded).

    The parameter set never changes: freezing the visual encoder later only stops its gradients,
    so the optimizer state saved before and after the freeze has the same layout.
    """
    # Codebooks get no weight decay: it would pull every codeword toward the origin, away from
    # the encoder outputs they quantize (and NSVQ has no codebook loss pulling them back).
    books = {id(vq.codebook) for vq in (model.global_vq, model.detail_vq) if vq is not None}
    params = [p for p in model.parameters() if p.requires_grad]
    decay = [p for p in params if p.dim() >= 2 and id(p) not in books]
    no_decay = [p for p in params if p.dim() < 2 and id(p) not in books]
    codebooks = [p for p in params if id(p) in books]
    opt = torch.optim.AdamW([{"params": decay, "weight_decay": cfg.weight_decay},
                             {"params": no_decay, "weight_decay": 0.0},
                             {"params": codebooks, "weight_decay": 0.0, "lr": cfg.lr * cfg.codebook_lr_mult}],
                            lr=cfg.lr)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: lr_factor(cfg, s))
    return opt, sched


def codebook_usage(model: VQAA) -> dict[str, Any]:
    """Codes used since the last replacement (counters of the NSVQ buffers)."""
    out = {}
    for name, vq in (("global", model.global_vq), ("detail", model.detail_vq)):
        if vq is not None:
            out[name] = {"size": vq.num_codes, "in_use": int((vq.usage > 0).sum())}
    return out


def plot_history(history: list[dict[str, Any]], path: Path) -> None:
    """Loss curves and codebook perplexities as one PNG (matplotlib, Agg backend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not history:
        return
    steps = [h["step"] for h in history]
    keys = [k for k in LOSS_KEYS if any(h.get(k) for h in history)]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for k in keys:
        axes[0].plot(steps, [h.get(k, float("nan")) for h in history], label=k)
    axes[0].set_yscale("log")
    axes[0].set_xlabel("step")
    axes[0].set_title("VQAA losses")
    axes[0].legend(fontsize=8)
    for k in STAT_KEYS:
        if any(k in h for h in history):
            axes[1].plot(steps, [h.get(k, float("nan")) for h in history], label=k.replace("perplexity_", ""))
    axes[1].set_xlabel("step")
    axes[1].set_title("codebook perplexity (batch)")
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _progress(enabled: bool):
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    return Progress(TextColumn("train codebook"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("{task.fields[info]}"), TimeElapsedColumn(), TimeRemainingColumn(),
                    console=Console(stderr=True), disable=not enabled)


def train_codebook(config: VQAAConfig | None, dataset, out_dir: str | Path, steps: int | None = None,
                   resume: bool = False, show_progress: bool = True, dataset_ref: Any = None,
                   normalization: Any = None, until: int | None = None,
                   cache_visual: bool = True) -> dict[str, Any]:
    """Train (or resume) a VQAA model on ``dataset``; writes the checkpoint, curves and a summary to ``out_dir``.

    ``steps`` is the planned total (schedules are fractions of it); ``until`` stops this run at
    that step with a checkpoint, to be continued with ``resume=True``. Ctrl-C also leaves a
    checkpoint at the last finished step. ``cache_visual`` keeps the frozen visual encoder's
    features per segment (:class:`FrozenVisualFeatures`) instead of recomputing them every epoch.
    Returns the summary (steps, wall time, segments per second, last losses, codebook usage).
    """
    out = Path(out_dir)
    start_step, history, state = 0, [], None
    replaced = {"global": 0, "detail": 0}  # codes replaced over the whole run, kept across --resume
    settled: dict[str, Any] = {}  # what the settle pass at the last replacement did (settle_passes)
    if resume and (out / "checkpoint.json").exists():
        meta = read_meta(out)
        saved = VQAAConfig.from_dict(meta["config"])
        if config is not None and {**config.to_dict(), "steps": saved.steps} != saved.to_dict():
            raise LexibenchError(f"{out} holds a run with another config; resume it without --config, "
                                 "or train into a new --out")
        cfg = saved
        if steps is not None:
            cfg.steps = steps
        model, _ = load_checkpoint(out)
        model.config = cfg
        state = load_training_state(out)
        start_step, history = int(meta["step"]), list(meta.get("history", []))
        replaced.update(meta.get("replaced", {}))
        settled.update(meta.get("settled", {}))
    else:
        if (out / "checkpoint.json").exists():
            raise LexibenchError(f"{out} already holds a checkpoint; add --resume to continue it, or choose another --out")
        cfg = config or VQAAConfig()
        if steps is not None:
            cfg.steps = steps
        torch.manual_seed(cfg.seed)
        model = VQAA(cfg)
    if cfg.use_v3a and len(dataset) and "start_image" not in dataset[0]:
        raise LexibenchError("V3A needs start_image/end_image in the dataset items; train the no-v3a variant")
    opt, sched = build_optimizer(model, cfg)
    if state is not None:
        opt.load_state_dict(state["optimizer"])
        sched.load_state_dict(state["scheduler"])
        torch.set_rng_state(state["torch_rng"])
    model.train()
    frozen = not visual_trainable_at(cfg, start_step)
    if model.visual is not None and frozen:
        model.visual.set_trainable(False)
    codes_frozen = False  # one_step freezes them at the first step past the fraction (resumed runs too)

    def save(step: int) -> None:
        meta = {"step": step, "normalization": normalization, "dataset": dataset_ref,
                "history": history, "usage": codebook_usage(model), "replaced": dict(replaced),
                "settled": dict(settled)}
        save_checkpoint(out, model, meta, {"optimizer": opt.state_dict(), "scheduler": sched.state_dict(),
                                           "torch_rng": torch.get_rng_state()})

    window: dict[str, list[float]] = {}
    t0, seen = time.perf_counter(), 0
    order = batch_indices(len(dataset), cfg.batch_size, cfg.seed, start_step)
    settle_at = settle_step(cfg)
    cache = FrozenVisualFeatures(model, dataset) if cache_visual and model.visual is not None else None
    end = cfg.steps if until is None else max(start_step, min(until, cfg.steps))
    done = start_step

    def one_step(step: int) -> None:
        nonlocal frozen, codes_frozen, seen
        if model.visual is not None and not frozen and not visual_trainable_at(cfg, step):
            model.visual.set_trainable(False)  # from here on lambda_AG = 0
            frozen = True
        if not codes_frozen and not codes_trainable_at(cfg, step):
            # the counters restart only at the freeze step itself: a run resumed later keeps them
            freeze_codes(model, restart_usage=codes_trainable_at(cfg, step - 1))
            codes_frozen = True
        idx = next(order)
        batch = cache.batch(idx) if cache is not None and frozen else collate_segments([dataset[i] for i in idx])
        losses = model(batch, lambda_ag=lambda_ag_at(cfg, step), lambda_future=lambda_future_at(cfg, step),
                       train_visual=not frozen)
        loss = losses["L_VQAA"]
        if not torch.isfinite(loss):
            raise LexibenchError(f"training diverged at step {step} (L_VQAA = {float(loss)}); "
                                 "lower lr or check the input normalization")
        opt.zero_grad(set_to_none=True)
        loss.backward()
        if cfg.grad_clip:
            torch.nn.utils.clip_grad_norm_([p for g in opt.param_groups for p in g["params"]], cfg.grad_clip)
        opt.step()
        sched.step()
        seen += batch["x"].shape[0]
        for k, v in losses.items():
            window.setdefault(k, []).append(float(v.detach()))
        if replace_due(cfg, step):
            for name, vq in (("global", model.global_vq), ("detail", model.detail_vq)):
                if vq is not None:
                    replaced[name] += vq.replace_dead_codes(cfg.replace_threshold, cfg.replace_noise, cfg.replace_from)
        if step == settle_at:  # after the last replacement (or at the freeze): every code in use
            settled.update(settle_codes(model, dataset, cfg.settle_passes, cfg.replace_noise), step=step + 1)
            for name in ("global", "detail"):
                replaced[name] += settled.get(name, {}).get("reseeded", 0)

    with _progress(show_progress) as progress:
        task = progress.add_task("train", total=cfg.steps, completed=start_step, info="")
        try:
            for step in range(start_step, end):
                one_step(step)
                done = step + 1
                if done % cfg.log_every == 0 or done == cfg.steps:
                    entry = {"step": done, "lr": sched.get_last_lr()[0], "lambda_future": lambda_future_at(cfg, step),
                             "lambda_ag": lambda_ag_at(cfg, step), "replaced_global": replaced["global"],
                             "replaced_detail": replaced["detail"],
                             **{k: sum(v) / len(v) for k, v in window.items()}}
                    history.append(entry)
                    window.clear()
                    progress.update(task, info=f"L_VQAA {entry['L_VQAA']:.3f}  L_AA {entry['L_AA']:.3f}")
                progress.update(task, advance=1)
                if done % cfg.save_every == 0 and done < end:
                    save(done)
        except KeyboardInterrupt:
            save(done)  # the finished steps are kept; --resume continues from here
            raise
    wall = time.perf_counter() - t0
    save(done)
    plot_history(history, out / "loss_curves.png")
    summary = {"checkpoint": str(out), "steps": done, "planned_steps": cfg.steps, "resumed_from": start_step,
               "wall_s": round(wall, 1), "segments_per_s": round(seen / wall, 2) if wall > 0 and seen else None,
               "variant": cfg.variant, "last": history[-1] if history else {}, "replaced": replaced, "settled": settled,
               "usage": codebook_usage(model)}
    (out / "train_summary.json").write_text(json.dumps(summary, indent=2, default=str))
    return summary

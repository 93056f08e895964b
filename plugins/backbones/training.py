"""The shared training loop and checkpoints of every trainable backbone.

Checkpoint directory (written atomically, file by file, ``checkpoint.json`` last):

- ``model.safetensors``: the weights;
- ``optimizer.safetensors``: AdamW's moment tensors and the torch random-number state
  (``rng.torch``: the stage-2 noise of the RVT-2 family draws from it), so a resumed run
  continues bit for bit;
- ``checkpoint.json``: ``format``, ``backbone``, ``config``, ``injector`` (or null), ``train``
  (seed, batch size, learning rate, step reached, step/time budget, elapsed seconds,
  sample count, demos per task, suite, training-set key, whether subtask codes were used)
  and the optimizer's scalar state.

Sample order is fixed by the seed: epoch ``e`` visits ``default_rng([seed, e]).permutation``
in batches (last partial batch dropped), and the augmentation of step ``t`` draws from
``default_rng([seed, 1, t])``; so a resumed run continues the same sequence, and two arms
(base and lexicon) trained with the same seed and budget see the same samples in the same
order with the same augmentations.
"""

from __future__ import annotations

import contextlib
import json
import math
import signal
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from lexibench import atomic
from lexibench.errors import LexibenchError

from .injector import InjectorConfig
from .samples import Conditioning, SampleSet, history_indices, make_batch

CHECKPOINT_FORMAT = "lexibench-backbone/1"
FILES = ("model.safetensors", "optimizer.safetensors", "checkpoint.json")


@dataclass
class TrainOptions:
    """Optimisation settings. Exactly one budget (``steps`` or ``minutes``) should be set;
    the learning rate follows a cosine decay to 10% of it after a linear warm-up (:func:`lr_at`)."""

    steps: int | None = None
    minutes: float | None = None
    batch_size: int = 16
    lr: float = 5e-4
    weight_decay: float = 1e-4
    warmup_steps: int = 100
    seed: int = 0
    augment: bool = True
    save_every: int = 250
    threads: int = 1
    device: str = "cpu"


def resolve_device(device: str) -> str:
    """``auto`` -> ``cuda`` when torch sees a GPU, else ``cpu``; ``cuda`` without one is an error."""
    import torch

    device = str(device or "cpu").lower()
    if device not in ("auto", "cpu", "cuda"):
        raise LexibenchError(f"--device must be auto, cpu or cuda, not {device!r}")
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if device == "cuda" and not torch.cuda.is_available():
        raise LexibenchError("--device cuda: torch sees no CUDA device here (use --device auto or cpu)")
    return device


def lr_at(step: int, opts: TrainOptions, elapsed_s: float = 0.0) -> float:
    """Learning rate of optimizer step ``step`` (0-based): linear warm-up, then cosine decay
    to 10% over the step budget, or over the time budget (by elapsed seconds) when only
    ``minutes`` is set. A time budget is therefore not bit-reproducible across machines:
    compare arms with ``steps``."""
    warm = min(1.0, (step + 1) / max(1, opts.warmup_steps))
    if opts.steps:
        frac = min(1.0, step / max(1, opts.steps))
    elif opts.minutes:
        frac = min(1.0, elapsed_s / (60.0 * opts.minutes))
    else:
        return opts.lr * warm
    return opts.lr * warm * (0.1 + 0.9 * 0.5 * (1.0 + math.cos(math.pi * frac)))


def batch_indices(num_samples: int, batch_size: int, seed: int, step: int) -> np.ndarray:
    """The sample indices of training step ``step`` (fixed by ``seed``)."""
    per_epoch = max(1, num_samples // batch_size)
    epoch, j = divmod(step, per_epoch)
    perm = np.random.default_rng([seed, epoch]).permutation(num_samples)
    if num_samples < batch_size:  # tiny sets (tests): cycle through the permutation
        return np.resize(perm, batch_size)
    return perm[j * batch_size:(j + 1) * batch_size]


# -- checkpoints -----------------------------------------------------------------------
RNG_KEY = "rng.torch"


def save_checkpoint(out_dir: Path, model: Any, optimizer: Any, meta: Mapping[str, Any],
                    rng_state: Any = None) -> None:
    """Write the three checkpoint files (each atomically; the JSON last marks completion).
    ``rng_state``: the torch CPU generator's state (``torch.get_rng_state()``) to resume from."""
    from safetensors.torch import save as st_save

    out_dir.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().contiguous().clone() for k, v in model.state_dict().items()}
    atomic.write_bytes(out_dir / "model.safetensors", st_save(state))
    opt_tensors, opt_scalars = {}, {}
    if optimizer is not None:
        sd = optimizer.state_dict()
        for pid, st in sd["state"].items():
            for k, v in st.items():
                if hasattr(v, "detach"):
                    opt_tensors[f"{pid}.{k}"] = v.detach().cpu().contiguous().clone()
                else:
                    opt_scalars[f"{pid}.{k}"] = float(v)
    if rng_state is not None:
        opt_tensors[RNG_KEY] = rng_state.detach().cpu().contiguous().clone()
    atomic.write_bytes(out_dir / "optimizer.safetensors", st_save(opt_tensors))
    body = {**meta, "format": CHECKPOINT_FORMAT, "optimizer_scalars": opt_scalars}
    atomic.write_bytes(out_dir / "checkpoint.json", json.dumps(body, indent=2).encode())


def read_meta(ckpt_dir: str | Path) -> dict[str, Any]:
    """The checkpoint's JSON (LexibenchError when missing or malformed)."""
    d = Path(ckpt_dir)
    p = d / "checkpoint.json"
    if not p.exists():
        raise LexibenchError(f"no backbone checkpoint at {d} (checkpoint.json missing)")
    try:
        meta = json.loads(p.read_text())
    except (OSError, ValueError) as exc:
        raise LexibenchError(f"corrupt backbone checkpoint {p}: {type(exc).__name__}") from None
    if not isinstance(meta, dict) or meta.get("format") != CHECKPOINT_FORMAT or "backbone" not in meta:
        raise LexibenchError(f"corrupt backbone checkpoint {p}: not a {CHECKPOINT_FORMAT} file")
    return meta


def build_model(name: str, config: Mapping[str, Any] | Any, injector: Mapping[str, Any] | InjectorConfig | None):
    """A fresh model of backbone ``name`` from config dicts or dataclasses."""
    from .registry import model_class

    cls = model_class(name)
    cfg = config if not isinstance(config, Mapping) else cls.config_cls.from_dict(dict(config))
    inj = injector if injector is None or isinstance(injector, InjectorConfig) else InjectorConfig.from_dict(injector)
    model = cls(cfg, inj)
    if inj is not None and getattr(model, "injector", None) is None:
        raise LexibenchError(f"backbone {name!r} cannot take codes: its __init__ never calls "
                             "self.build_injector(width) (CONTRIBUTING, 'Taking codes')")
    return model


def check_codes_read(model: Any, batch: Mapping[str, Any]) -> None:
    """After a forward pass over ``batch``: a model trained with codes must have passed its
    tokens through the injector, else it would train (and be evaluated) on codes it ignores."""
    if model.injection_active(batch) and not getattr(model, "codes_read", False):
        raise LexibenchError(f"backbone {model.name!r} cannot take codes: it builds an injector but its forward "
                             "never calls self.inject_tokens(tokens, batch) (CONTRIBUTING, 'Taking codes')")


def load_checkpoint(ckpt_dir: str | Path, optimizer: Any = None, model: Any = None, restore_rng: bool = False):
    """``(model, meta)`` from a checkpoint directory; corrupt or missing -> LexibenchError.
    With ``optimizer`` its state is restored too, and with ``restore_rng`` the torch CPU
    generator continues from the saved state (exact resume)."""
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    d = Path(ckpt_dir)
    meta = read_meta(d)
    try:
        if model is None:
            model = build_model(meta["backbone"], meta["config"], meta.get("injector"))
        state = load_file(str(d / "model.safetensors"))
        model.load_state_dict(state, strict=True)
        if optimizer is not None:
            tensors = load_file(str(d / "optimizer.safetensors"))
            rng = tensors.pop(RNG_KEY, None)
            if restore_rng and rng is not None:
                import torch

                torch.set_rng_state(rng)
            sd = optimizer.state_dict()
            new_state: dict[int, dict[str, Any]] = {}
            for key, v in tensors.items():
                pid, name = key.split(".", 1)
                new_state.setdefault(int(pid), {})[name] = v
            for key, v in meta.get("optimizer_scalars", {}).items():
                pid, name = key.split(".", 1)
                new_state.setdefault(int(pid), {})[name] = v
            sd["state"] = new_state
            optimizer.load_state_dict(sd)
    except LexibenchError:
        raise
    except (SafetensorError, OSError, RuntimeError, ValueError, KeyError, TypeError) as exc:
        msg = f"{type(exc).__name__}: {exc}".splitlines()[0][:200]
        raise LexibenchError(f"corrupt backbone checkpoint {d}: {msg}") from None
    model.eval()
    return model, meta


def load_base_weights(model: Any, ckpt_dir: str | Path) -> int:
    """Load a trained checkpoint's weights into ``model`` (same backbone and config, or one of
    the model's ``init_bases`` with the config ``config_from_base`` maps it to; ``model`` may add
    an injector, and an extension of the base its ``extension_parameters``: those keep their
    initialisation); returns the checkpoint's step. Anything else that does not match is a
    one-line LexibenchError."""
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    d = Path(ckpt_dir)
    meta = read_meta(d)
    cls = type(model)
    if not cls.starts_from(meta["backbone"]):
        raise LexibenchError(f"--init-from {d} holds a {meta['backbone']!r} backbone, not {model.name!r}")
    fresh = ("injector.",) + (cls.extension_parameters if meta["backbone"] != model.name else ())
    try:
        same = cls.config_from_base(dict(meta.get("config") or {})).to_dict() == model.config.to_dict()
    except (TypeError, ValueError):
        same = False
    if not same:
        raise LexibenchError(f"--init-from {d} was trained with another {model.name} config; drop --option "
                             "overrides (the base checkpoint's config is used)")
    try:
        state = load_file(str(d / "model.safetensors"))
        result = model.load_state_dict(state, strict=False)
    except (SafetensorError, OSError, RuntimeError) as exc:
        raise LexibenchError(f"corrupt backbone checkpoint {d}: {str(exc).splitlines()[0][:200]}") from None
    bad_missing = [k for k in result.missing_keys if not k.startswith(fresh)]
    if bad_missing or result.unexpected_keys:
        names = ", ".join((bad_missing + list(result.unexpected_keys))[:4])
        raise LexibenchError(f"--init-from {d} does not fit this model ({names} ...)")
    return int(meta.get("train", {}).get("step", 0))


# -- the loop ----------------------------------------------------------------------------
def checkpoint_label(path: str | Path) -> str:
    """How a checkpoint is named in metadata that travels: ``zoo:NAME`` for a zoo entry
    (never the checkout's path on this machine), else the path as given."""
    from lexibench import zoo

    try:
        rel = Path(path).resolve().relative_to(zoo.zoo_root().resolve())
    except ValueError:
        return str(path)
    return f"zoo:{rel.parts[0]}" if rel.parts else str(path)


def train(name: str, samples: SampleSet, config: Any, out_dir: str | Path, options: TrainOptions,
          injector: InjectorConfig | None = None, conditioning: Conditioning | None = None,
          lang: np.ndarray | None = None, resume: bool = False, extra_meta: Mapping[str, Any] | None = None,
          progress: bool = True, log: Callable[[str], None] = print, stop_after: int | None = None,
          stop_after_minutes: float | None = None, init_from: str | Path | None = None) -> dict[str, Any]:
    """Train backbone ``name`` on ``samples`` into ``out_dir``; returns the final meta.

    ``lang`` is the (n_instructions, 384) embedding table of ``samples.instructions``.
    With ``resume`` an existing checkpoint in ``out_dir`` is continued (its config wins).
    ``stop_after`` ends this stint after that many steps, ``stop_after_minutes`` after that
    much wall-clock time (SIGTERM and Ctrl-C likewise): each leaves an unfinished checkpoint
    that ``resume`` continues as if never stopped (the schedule follows the step alone).
    ``options.device``: ``cpu``, ``cuda`` (bf16 autocast) or ``auto``. ``init_from``: a trained
    checkpoint of the same backbone and config whose weights start a fresh run (the injector's
    parameters, absent there, keep their identity initialisation; see :func:`load_base_weights`).
    """
    import torch

    torch.set_num_threads(max(1, int(options.threads)))
    device = resolve_device(options.device)
    out = Path(out_dir)
    if options.steps is None and options.minutes is None:
        raise LexibenchError("give a training budget: --steps N or --minutes M")
    if lang is None:
        from .language import encode

        lang = encode(samples.instructions)
    torch.manual_seed(options.seed)
    model = build_model(name, config, injector)
    optim = torch.optim.AdamW(model.parameters(), lr=options.lr, weight_decay=options.weight_decay)
    step, elapsed = 0, 0.0
    if resume and (out / "checkpoint.json").exists():
        model, meta = load_checkpoint(out, optimizer=optim, model=model, restore_rng=True)
        step = int(meta["train"]["step"])
        elapsed = float(meta["train"].get("elapsed_s", 0.0))
        if meta["train"].get("init_from"):  # a fine-tuning run keeps saying what it started from
            extra_meta = {**dict(extra_meta or {})}
            extra_meta["train"] = {**dict(extra_meta.get("train", {})), "init_from": meta["train"]["init_from"]}
        log(f"resuming {out} at step {step} ({elapsed:.0f} s trained)")
    elif (out / "checkpoint.json").exists() and not resume:
        raise LexibenchError(f"{out} already holds a checkpoint; pass --resume to continue it or choose another --out")
    elif init_from is not None:
        base_step = load_base_weights(model, init_from)
        extra_meta = {**dict(extra_meta or {})}
        extra_meta["train"] = {**dict(extra_meta.get("train", {})),
                               "init_from": {"checkpoint": checkpoint_label(init_from), "step": base_step}}
        log(f"initialised from {init_from} (step {base_step})")
    if hasattr(model, "bind_samples"):  # models with a per-sample memory bank (bridgevla_pp)
        model.bind_samples(samples)
    history = (history_indices(samples, conditioning.max_history, conditioning.segment_start)
               if conditioning is not None else None)
    meta_base = {
        "backbone": name, "config": model.config.to_dict(),
        "injector": asdict(injector) if injector is not None else None,
        **(dict(extra_meta or {})),
    }

    def meta_now(final: bool) -> dict[str, Any]:
        return {**meta_base, "train": {
            **dict((extra_meta or {}).get("train", {})),
            "seed": options.seed, "batch_size": options.batch_size, "lr": options.lr,
            "weight_decay": options.weight_decay, "warmup_steps": options.warmup_steps,
            "augment": options.augment, "step": step, "steps_budget": options.steps,
            "minutes_budget": options.minutes, "elapsed_s": round(elapsed, 1), "samples": len(samples),
            "parameters": model.num_parameters(), "finished": final, "last_metrics": last,
        }}

    first_step = step
    t_start = time.monotonic()

    def done() -> bool:
        if stop_after is not None and step - first_step >= stop_after:
            return True
        if stop_after_minutes is not None and time.monotonic() - t_start >= 60.0 * stop_after_minutes:
            return True
        if options.steps is not None and step >= options.steps:
            return True
        return options.minutes is not None and elapsed >= 60.0 * options.minutes

    last: dict[str, float] = {}
    if device != "cpu":
        model.to(device)
        _optimizer_to(optim, device)
    model.train()
    autocast = (torch.autocast("cuda", dtype=torch.bfloat16) if device == "cuda"
                else contextlib.nullcontext())

    previous = _stop_on_sigterm()
    bar = None
    if progress:
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        bar = Progress(TextColumn("[bold]train {task.fields[name]}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                       TextColumn("{task.fields[info]}"), TimeElapsedColumn(), transient=False)
        total = options.steps if options.steps is not None else int(options.minutes * 60)
        tid = bar.add_task("train", total=total, name=name, info="", completed=step if options.steps else elapsed)
        bar.start()
    t_last = time.perf_counter()
    try:
        while not done():
            idx = batch_indices(len(samples), options.batch_size, options.seed, step)
            rng = np.random.default_rng([options.seed, 1, step]) if options.augment else None
            batch = make_batch(samples, idx, model.config, lang, rng, conditioning, history)
            if device != "cpu":
                batch = _to_device(batch, device)
            for g in optim.param_groups:
                g["lr"] = lr_at(step, options, elapsed)
            with autocast:
                out_t = model(batch)
                loss, metrics = model.compute_loss(batch, out_t)
            if step == first_step:
                check_codes_read(model, batch)
            optim.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 5.0)
            optim.step()
            step += 1
            now = time.perf_counter()
            elapsed += now - t_last
            t_last = now
            last = {k: round(float(v), 4) for k, v in metrics.items()}
            if bar is not None:
                bar.update(tid, completed=step if options.steps else min(elapsed, options.minutes * 60),
                           info=" ".join(f"{k}={v:.3f}" for k, v in last.items()))
            if options.save_every and step % options.save_every == 0:
                save_checkpoint(out, model, optim, meta_now(False), torch.get_rng_state())
                t_last = time.perf_counter()  # checkpoint writes do not eat the budget
    except KeyboardInterrupt:
        save_checkpoint(out, model, optim, meta_now(False), torch.get_rng_state())
        if bar is not None:
            bar.stop()
        raise LexibenchError(f"training interrupted at step {step}; checkpoint saved to {out} (resume with --resume)")
    finally:
        if bar is not None:
            bar.stop()
        _restore_sigterm(previous)
    finished = (options.steps is not None and step >= options.steps) or (
        options.minutes is not None and elapsed >= 60.0 * options.minutes)
    meta = meta_now(finished)
    save_checkpoint(out, model, optim, meta, torch.get_rng_state())
    if not finished:
        log(f"stopped at step {step}; continue with --resume")
    return meta


def _to_device(batch: Mapping[str, Any], device: str) -> dict[str, Any]:
    return {k: (v.to(device, non_blocking=True) if hasattr(v, "to") and hasattr(v, "device") else v)
            for k, v in batch.items()}


def _optimizer_to(optimizer: Any, device: str) -> None:
    """Move a (resumed) optimizer's moment tensors to ``device`` (``step`` stays on the CPU)."""
    for st in optimizer.state.values():
        for k, v in st.items():
            if hasattr(v, "to") and k != "step":
                st[k] = v.to(device)


def _stop_on_sigterm():
    """SIGTERM becomes a KeyboardInterrupt (checkpoint saved) while the loop runs; returns the
    previous handler (None off the main thread, where signals cannot be set)."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None

    def handler(signum, frame):
        raise KeyboardInterrupt

    return signal.signal(signal.SIGTERM, handler)


def _restore_sigterm(previous) -> None:
    if previous is not None:
        signal.signal(signal.SIGTERM, previous)

"""Click commands of the VQAA lexicon: ``lexibench train codebook`` and ``lexibench analyze codebook``.

The ``train`` and ``analyze`` groups are singletons other lexicon modules extend
(``train_group().add_command(...)``, e.g. ``train adapter``); :func:`attach` adds them to the
``lexibench`` group only if no other module did already. This module imports only click:
torch and the model load when a command runs.
"""

from __future__ import annotations

import json
from pathlib import Path

import click

from lexibench.errors import LexibenchError

_GROUPS: dict[str, click.Group] = {}


def _group(name: str, help_text: str) -> click.Group:
    if name not in _GROUPS:
        _GROUPS[name] = click.Group(name=name, help=help_text)
    return _GROUPS[name]


def train_group() -> click.Group:
    """The ``lexibench train`` group (one instance per process)."""
    return _group("train", "Train lexicon components (codebook, ...).")


def analyze_group() -> click.Group:
    """The ``lexibench analyze`` group (one instance per process)."""
    return _group("analyze", "Analyze trained lexicon components (codebook, ...).")


def _threads_option(f):
    return click.option("--threads", type=click.IntRange(min=1), default=None,
                        help="CPU threads for torch and scikit-learn (default: half the cores, at least 1; "
                             "oversubscribed cores slow torch down many times).")(f)


def _set_threads(n: int | None) -> int:
    import os

    import torch

    n = n or max(1, (os.cpu_count() or 2) // 2)
    torch.set_num_threads(n)
    return n


def _dataset(dataset_dir: str | None, synthetic: bool, n: int, image_size: int, images: bool, split: str, seed: int):
    from .vqaa.data import dataset_normalization, load_segments, synthetic_segments

    if bool(dataset_dir) == bool(synthetic):
        raise LexibenchError("give exactly one of --dataset DIR or --synthetic")
    if synthetic:
        ds = synthetic_segments(n=n, image_size=image_size, images=images, seed=seed)
        return ds, {"kind": "synthetic", "segments": n, "seed": seed}, dataset_normalization(ds)
    # the loader reads (and resizes) the start/end images only when the model uses them (V3A);
    # ``seed`` stays the loader's own: it fixes the train/val split, which must not move
    ds = load_segments(dataset_dir, split=split, image_size=image_size, images=images)
    return ds, {"kind": "atomaction", "path": str(dataset_dir), "split": split}, dataset_normalization(ds)


@click.command("codebook")
@click.option("--dataset", "dataset_dir", type=click.Path(file_okay=False), help="AtomAction dataset directory.")
@click.option("--synthetic", is_flag=True, help="Train on synthetic segments (smoke runs).")
@click.option("--synthetic-segments", type=click.IntRange(min=8), default=512, show_default=True,
              help="How many synthetic segments.")
@click.option("--config", "config_file", type=click.Path(dir_okay=False), help="YAML/JSON file of VQAA config fields.")
@click.option("--variant", default=None, help="Ablation variant: default, no-global, no-detail, no-v3a, "
              "size-x0.25, size-x0.5, size-x1, size-x2.")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE", help="Override a config field (repeatable).")
@click.option("--out", type=click.Path(file_okay=False), help="Checkpoint directory (default: ARTIFACTS/vqaa/VARIANT under the artifacts root, "
                   "$LEXIBENCH_ARTIFACTS or the checkout's artifacts/).")
@click.option("--steps", type=click.IntRange(min=1), help="Total training steps (overrides the config).")
@click.option("--resume", is_flag=True, help="Continue the checkpoint in --out (trains from step 0 when --out holds none).")
@click.option("--quiet", is_flag=True, help="No progress display.")
@_threads_option
def train_codebook_cmd(dataset_dir, synthetic, synthetic_segments, config_file, variant, overrides, out, steps,
                       resume, quiet, threads):
    """Train the VQAA global and detail codebooks (Atomic Action-NSVQ + V3A)."""
    _set_threads(threads)
    import yaml

    from .codes import default_lexicon_dir

    from .vqaa.config import VQAAConfig, make_variant
    from .vqaa.train import train_codebook

    fields = {}
    for item in overrides:
        if "=" not in item:
            raise click.BadParameter(f"expected KEY=VALUE, got {item!r}", param_hint="--set")
        k, v = item.split("=", 1)
        try:
            fields[k.strip()] = yaml.safe_load(v)
        except yaml.YAMLError:
            raise click.BadParameter(f"cannot parse the value of {k!r}: {v!r}", param_hint="--set") from None
    config = None
    if config_file or variant or fields:
        if config_file:
            base = VQAAConfig.from_file(config_file).to_dict()
            if variant:
                base.pop("variant")
                config = make_variant(variant, **{**_diff_from_default(base), **fields})
            else:
                config = VQAAConfig.from_dict({**base, **fields})
        else:
            config = make_variant(variant or "default", **fields)
    name = (config.variant if config else (variant or "default"))
    out_dir = Path(out) if out else default_lexicon_dir(name)
    cfg_for_data = config or VQAAConfig()
    if resume and (out_dir / "checkpoint.json").exists():
        from .vqaa.checkpoint import read_meta

        cfg_for_data = VQAAConfig.from_dict(read_meta(out_dir)["config"])
    ds, ref, norm = _dataset(dataset_dir, synthetic, synthetic_segments, cfg_for_data.image_size,
                             cfg_for_data.use_v3a, "train", cfg_for_data.seed)
    summary = train_codebook(config, ds, out_dir, steps=steps, resume=resume, show_progress=not quiet,
                             dataset_ref=ref, normalization=norm)
    last = summary["last"]
    usage = ", ".join(f"{k} {v['in_use']}/{v['size']}" for k, v in summary["usage"].items())
    click.echo(f"trained {summary['steps']} steps in {summary['wall_s']} s ({summary['segments_per_s']} segments/s); "
               f"L_VQAA {last.get('L_VQAA', float('nan')):.4f}, L_AA {last.get('L_AA', float('nan')):.4f}; "
               f"codes in use (since last replacement): {usage}")
    settled = summary.get("settled") or {}
    if "step" in settled:
        click.echo(f"settle pass at step {settled['step']}: " + ", ".join(
            f"{k} {v['reseeded']} re-seeded, {v['unused']} unused"
            for k, v in settled.items() if isinstance(v, dict)))
    click.echo(f"checkpoint: {out_dir}  (loss curves: {out_dir / 'loss_curves.png'})")


def _diff_from_default(d: dict) -> dict:
    from .vqaa.config import VQAAConfig

    default = VQAAConfig().to_dict()
    return {k: v for k, v in d.items() if k != "variant" and default.get(k) != v}


@click.command("codebook")
@click.argument("ckpt", type=click.Path())
@click.option("--dataset", "dataset_dir", type=click.Path(file_okay=False), help="AtomAction dataset directory.")
@click.option("--synthetic", is_flag=True, help="Analyze on synthetic segments.")
@click.option("--synthetic-segments", type=click.IntRange(min=8), default=512, show_default=True)
@click.option("--split", default="train", show_default=True, help="Dataset split to analyze.")
@click.option("--out", type=click.Path(file_okay=False), help="Output directory (default: CKPT/analysis).")
@click.option("--euler-steps", type=click.IntRange(min=1), help="Euler steps for reconstruction (default: config).")
@click.option("--no-tsne", is_flag=True, help="Skip the t-SNE pictures.")
@click.option("--json", "as_json", is_flag=True, help="Print the JSON instead of tables.")
@_threads_option
def analyze_codebook_cmd(ckpt, dataset_dir, synthetic, synthetic_segments, split, out, euler_steps, no_tsne, as_json,
                         threads):
    """Codebook health: codes in use, normalized perplexity, t-SNE, held-out-task linear probe, reconstruction."""
    from threadpoolctl import threadpool_limits

    from .vqaa.analyze import analyze_codebook, render_tables
    from .vqaa.checkpoint import checkpoint_dir, read_meta
    from .vqaa.config import VQAAConfig

    cfg = VQAAConfig.from_dict(read_meta(ckpt)["config"])  # checks the checkpoint before building data
    n_threads = _set_threads(threads)  # before the first torch op, as in training
    # a different seed from training's default, so synthetic analysis segments are fresh samples
    ds, _, _ = _dataset(dataset_dir, synthetic, synthetic_segments, cfg.image_size, False, split, cfg.seed + 1)
    out_dir = Path(out) if out else checkpoint_dir(ckpt) / "analysis"
    with threadpool_limits(limits=n_threads):  # scikit-learn's OpenMP/BLAS pools too
        result = analyze_codebook(ckpt, ds, out_dir, euler_steps=euler_steps, tsne=not no_tsne)
    if as_json:
        click.echo(json.dumps(result, indent=2))
    else:
        click.echo(render_tables(result))
        click.echo(f"written: {out_dir / 'analysis.json'}" + "".join(f", {f}" for f in result["figures"]))


train_group().add_command(train_codebook_cmd)
analyze_group().add_command(analyze_codebook_cmd)


def attach(cli: click.Group) -> None:
    """Add ``train``/``analyze`` to the ``lexibench`` group, or our subcommands to groups already there."""
    for group, cmd in ((train_group(), train_codebook_cmd), (analyze_group(), analyze_codebook_cmd)):
        existing = cli.commands.get(group.name)
        if existing is None:
            cli.add_command(group)
        elif existing is not group and isinstance(existing, click.Group) and "codebook" not in existing.commands:
            existing.add_command(cmd)

"""``lexibench train adapter``: the scene-aware adapter on AtomAction segments labelled by a frozen VQAA.

Imports only click at module level; torch and the encoders load when the command runs.
"""

from __future__ import annotations

import json
from pathlib import Path

import click



@click.command("adapter")
@click.option("--dataset", "dataset_dir", required=True, type=click.Path(file_okay=False),
              help="AtomAction dataset directory (`lexibench dataset build`).")
@click.option("--lexicon", "lexicon_dir", required=True, type=click.Path(file_okay=False),
              help="Frozen VQAA checkpoint (`lexibench train codebook`) whose code indices are the labels.")
@click.option("--out", type=click.Path(file_okay=False), help="Checkpoint directory (default: LEXICON/adapter).")
@click.option("--epochs", type=click.IntRange(min=1), help="Training epochs (default: the config's).")
@click.option("--paper-size", is_flag=True, help="The paper's 4-layer, 512-d, 8-head Transformer and 100 epochs.")
@click.option("--task-split", default=None, help="Only segments of tasks of this split (seen, unseen, extra).")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--threads", type=click.IntRange(min=1), default=None, help="torch threads (default: half the cores).")
@click.option("--quiet", is_flag=True)
def train_adapter_cmd(dataset_dir, lexicon_dir, out, epochs, paper_size, task_split, seed, threads, quiet):
    """Train the scene-aware adapter; reports held-out top-1 accuracy of global and detail indices."""
    import os

    import torch

    from .adapter import AdapterConfig, encode_samples, samples_from_dataset, train_adapter
    from .vqaa.api import FrozenLexicon

    torch.set_num_threads(threads or max(1, (os.cpu_count() or 2) // 2))
    lexicon = FrozenLexicon.load(lexicon_dir)
    lc = lexicon.config
    sizes = dict(global_codebook_size=lc.global_codebook_size, detail_codebook_size=lc.detail_codebook_size,
                 num_detail_codes=lc.num_detail_codes, use_global=lc.use_global_codebook,
                 use_detail=lc.use_detail_codebook, seed=seed)
    cfg = AdapterConfig.paper(**sizes) if paper_size else AdapterConfig(**sizes)
    if epochs:
        cfg.epochs = epochs
    filters = {"task_split": task_split} if task_split else {}
    say = (lambda *a: None) if quiet else (lambda msg: click.echo(msg, err=True))
    samples = samples_from_dataset(dataset_dir, lexicon, cfg, **filters)
    say(f"{len(samples)} segments; encoding them with the frozen image and text encoders (once) ...")
    enc = encode_samples(samples, cfg)

    def progress(step, total, loss):
        if not quiet and (step % 50 == 0 or step == total):
            click.echo(f"  step {step}/{total}  loss {loss:.4f}", err=True)

    out_dir = Path(out) if out else Path(lexicon_dir) / "adapter"
    _, report = train_adapter(enc, cfg, out_dir, progress=progress,
                              meta={"lexicon": str(lexicon_dir), "dataset": str(dataset_dir), "filters": filters})
    val = report["val"]
    parts = [f"held-out segments {val['segments']}"]
    for key in ("global_top1", "detail_top1"):
        if key in val:
            parts.append(f"{key} {100 * val[key]:.1f}% (majority {100 * report.get(key + '_majority', 0):.1f}%)")
    click.echo(f"trained {report['steps']} steps in {report['seconds']:.0f} s; " + ", ".join(parts))
    click.echo(f"checkpoint: {out_dir}")
    (out_dir / "report.json").write_text(json.dumps(report, indent=2))


def attach(cli: click.Group) -> None:
    """Add ``train adapter`` to the shared ``train`` group."""
    from lexibench.cli import ensure_group

    group = ensure_group(cli, "train", "Train lexicon components and policies.")
    if "adapter" not in group.commands:
        group.add_command(train_adapter_cmd)

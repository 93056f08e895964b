"""``lexibench train policy``: train a keyframe backbone on a suite's demos."""

from __future__ import annotations

import hashlib
import json
import os
import time
from pathlib import Path

import click

from lexibench.options import FiniteFloatRange


def _default_demos(suite_name: str) -> str:
    """``$LEXIBENCH_DEMOS``, else where ``lexibench demos collect --suite SUITE`` writes by
    default: ``<artifacts>/demos/<suite>`` (``lexibench.paths.artifacts_root``)."""
    from lexibench.paths import artifacts_root
    from lexibench.suite import resolve_suite

    env = os.environ.get("LEXIBENCH_DEMOS")
    return env if env else str(artifacts_root() / "demos" / resolve_suite(suite_name).name)


def training_tasks(suite) -> list[str]:
    """The tasks a policy trains on: the suite's seen ones (its unseen tasks are what it is
    evaluated on without training)."""
    from lexibench.errors import LexibenchError

    names = [t.name for t in suite.tasks if t.split != "unseen"]
    if not names:
        raise LexibenchError(f"suite {suite.name!r} has no seen tasks to train on (every task is split: unseen)")
    return names


@click.command("policy")
@click.option("--backbone", required=True, help="Trainable backbone (rvt, rvt2, ...).")
@click.option("--suite", "suite_name", default="seen", show_default=True, help="Suite whose tasks to train on.")
@click.option("--demos", "demos_dir", default=None,
              help="Directory of <task>.h5 demo files [default: $LEXIBENCH_DEMOS, else <artifacts>/demos/SUITE, where "
                   "`demos collect --suite SUITE` writes].")
@click.option("--per-task", type=click.IntRange(min=1), default=None, help="Demos per task (default: all).")
@click.option("--steps", type=click.IntRange(min=1), default=None, help="Optimizer steps (cosine learning-rate decay).")
@click.option("--minutes", type=FiniteFloatRange(min=0.01), default=None, help="Training time budget (LR decays by elapsed time; use --steps to compare arms).")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Checkpoint directory [default: <artifacts>/policies/<backbone>/<suite>-<hash>; the artifacts "
                   "root: $LEXIBENCH_ARTIFACTS, else the checkout's artifacts/].")
@click.option("--resume", is_flag=True, help="Continue the checkpoint in the output directory.")
@click.option("--subtask-codes", is_flag=True,
              help="Train the LexiconVLA arm: subtask instructions + frozen VQAA codes through the injector.")
@click.option("--lexicon", "lexicon_dir", default=None,
              help="Frozen lexicon checkpoint for --subtask-codes [default: the lexicon plugin's default codebook; "
                   "with --adapter, the codebook the adapter was trained on].")
@click.option("--codes", "codes_file", type=click.Path(dir_okay=False), default=None,
              help="Precomputed per-sample codes (.npz) for --subtask-codes instead of running the lexicon.")
@click.option("--subtask-only", is_flag=True, help="With --subtask-codes: the subtask-only control (no codes).")
@click.option("--adapter", "adapter_dir", type=click.Path(file_okay=False), default=None,
              help="With --subtask-codes: codes retrieved by this frozen scene-aware adapter at each subtask "
                   "boundary, as at evaluation (the paper's protocol); without it the VQAA encoder codes the "
                   "demo segment itself (teacher-forced).")
@click.option("--wording", type=click.Choice(["planner", "label"]), default="planner", show_default=True,
              help="With --subtask-codes: subtask instructions as the reference planner words them (its eight "
                   "description styles, one drawn per sample and step) or as '<label> the <object>'.")
@click.option("--segments", type=click.Choice(["scheduled", "keyframe"]), default="scheduled", show_default=True,
              help="With --subtask-codes: which subtask conditions each keyframe: the one the scheduler holds "
                   "when it is chosen at evaluation (replayed on the demo; codes retrieved where the subtask "
                   "began) or the keyframe's own phase.")
@click.option("--scheduler-option", "scheduler_options", multiple=True, metavar="KEY=VALUE",
              help="With --segments scheduled: a scheduler setting of the evaluation arm to replay "
                   "(e.g. heartbeat_keyframes=1; repeatable).")
@click.option("--batch-size", type=click.IntRange(min=1), default=16, show_default=True)
@click.option("--lr", type=FiniteFloatRange(min=0, min_open=True), default=5e-4, show_default=True)
@click.option("--seed", type=int, default=0, show_default=True, help="Sample order, augmentation and init seed.")
@click.option("--no-augment", is_flag=True, help="Disable SE(3) augmentation.")
@click.option("--option", "options", multiple=True, metavar="KEY=VALUE", help="Backbone config override (repeatable).")
@click.option("--threads", type=click.IntRange(min=1), default=1, show_default=True, help="torch threads.")
@click.option("--device", type=click.Choice(["auto", "cpu", "cuda"]), default="cpu", show_default=True,
              help="Where the training loop runs (cuda: bf16 autocast; auto: cuda when torch sees one).")
@click.option("--stop-after", "stop_after", type=FiniteFloatRange(min=0.01), default=None, metavar="MIN",
              help="Save and exit cleanly after MIN minutes of this stint (the schedule follows the step: "
                   "--resume continues it exactly).")
@click.option("--zoo", "zoo_entry", default=None, metavar="NAME",
              help="Train into the model-zoo entry NAME (zoo/NAME: resumed when it holds a checkpoint) and "
                   "record this stint in its card.yaml.")
@click.option("--init-from", "init_from", default=None, metavar="CKPT",
              help="Start from this trained checkpoint (a directory, or zoo:NAME) of the same backbone or "
                   "one it extends (bridgevla_pp from bridgevla): its weights and config; with "
                   "--subtask-codes the injector is added as an exact identity and the whole model "
                   "fine-tunes at --lr.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def train_policy(backbone, suite_name, demos_dir, per_task, steps, minutes, out_dir, resume, subtask_codes,
                 lexicon_dir, codes_file, subtask_only, adapter_dir, wording, segments, scheduler_options, batch_size,
                 lr, seed, no_augment, options, threads, device, stop_after, zoo_entry, init_from, quiet):
    """Train a keyframe backbone on the suite's demos (resumable; checkpoints in safetensors)."""
    from lexibench.cli import input_error, parse_options
    from lexibench.errors import LexibenchError

    try:
        _train(backbone, suite_name, demos_dir or _default_demos(suite_name), per_task, steps, minutes, out_dir, resume,
               subtask_codes, lexicon_dir, codes_file, subtask_only, adapter_dir, wording, batch_size, lr, seed,
               not no_augment, parse_options(options), threads, quiet, device=device, stop_after=stop_after,
               zoo_entry=zoo_entry, init_from=init_from, segments=segments,
               scheduler_options=parse_options(scheduler_options))
    except LexibenchError as exc:
        raise input_error(exc) from None


def _train(backbone, suite_name, demos_dir, per_task, steps, minutes, out_dir, resume, subtask_codes, lexicon_dir,
           codes_file, subtask_only, adapter_dir, wording, batch_size, lr, seed, augment, overrides, threads, quiet,
           device="cpu", stop_after=None, zoo_entry=None, init_from=None, segments="scheduled",
           scheduler_options=None):
    from dataclasses import asdict, fields, replace

    import torch

    from lexibench.errors import LexibenchError
    from lexibench.suite import resolve_suite

    from . import registry
    from .conditioning import code_conditioning
    from .language import encode
    from .policy import policies_dir
    from .samples import artifacts_root, build_samples, demo_files
    from .training import TrainOptions, read_meta, train

    torch.set_num_threads(threads)
    if steps is None and minutes is None:
        raise LexibenchError("give a training budget: --steps N or --minutes M")
    if steps is not None and minutes is not None:
        raise LexibenchError("give one training budget, --steps or --minutes, not both")
    if (subtask_only or codes_file or adapter_dir) and not subtask_codes:
        raise LexibenchError("--subtask-only, --codes and --adapter go with --subtask-codes")
    if adapter_dir and (codes_file or subtask_only):
        raise LexibenchError("--adapter retrieves the codes: it goes with neither --codes nor --subtask-only")
    if adapter_dir and wording != "planner":
        raise LexibenchError("--adapter retrieves codes for the planner's wording: drop --wording label")
    if scheduler_options and not subtask_codes:
        raise LexibenchError("--scheduler-option shapes the subtask segments: it goes with --subtask-codes")
    if zoo_entry is not None:
        if out_dir is not None:
            raise LexibenchError("--zoo NAME trains into zoo/NAME: drop --out")
        if minutes is not None:
            raise LexibenchError("a zoo entry trains on a fixed schedule: give --steps (the planned total) "
                                 "and --stop-after MIN for this stint, not --minutes")
        from lexibench import zoo

        out_dir = str(zoo.entry_dir(zoo_entry))
        if (Path(out_dir) / zoo.CARD).is_file() and zoo.load_card(zoo_entry)["status"] == "final":
            raise LexibenchError(f"zoo/{zoo_entry} is final: its schedule is done and it keeps no optimizer "
                                 "state; train a new entry (--zoo NEW_NAME, --init-from zoo:" + zoo_entry + ")")
        resume = resume or (Path(out_dir) / "checkpoint.json").exists()
    from .training import resolve_device

    device = resolve_device(device)
    cls = registry.model_class(backbone)
    cfg = cls.config_cls()
    init_dir = None
    if init_from is not None:
        from .policy import resolve_checkpoint

        init_dir, _ = resolve_checkpoint(backbone, init_from, suite_name)
        base = read_meta(init_dir)
        if not cls.starts_from(base["backbone"]):
            raise LexibenchError(f"--init-from {init_from} holds a {base['backbone']!r} backbone, not "
                                 + " or ".join(repr(b) for b in (backbone, *cls.init_bases)))
        if overrides:
            raise LexibenchError("--init-from takes the base checkpoint's config: drop --option")
        try:
            cfg = cls.config_from_base(base["config"])
        except (TypeError, ValueError) as exc:
            raise LexibenchError(f"--init-from {init_from}: unusable config ({exc})") from None
    known = {f.name for f in fields(cfg)}
    bad = sorted(set(overrides) - known)
    if bad:
        raise LexibenchError(f"unknown {backbone} option(s) {bad}; known: {sorted(known)}")
    try:
        cfg = replace(cfg, **{k: tuple(v) if isinstance(v, list) else v for k, v in overrides.items()})
    except (TypeError, ValueError) as exc:
        raise LexibenchError(f"bad {backbone} option: {exc}") from None
    suite = resolve_suite(suite_name)
    # the codes come from the plugin that provides them (the lexicon's); a missing or corrupt
    # adapter/lexicon fails here, before minutes of sample building
    codes = code_conditioning() if subtask_codes else None
    if codes is not None:
        scheduler_options = codes.check_segments(segments, scheduler_options or {})
    opened = codes.open_retrieval(adapter_dir, lexicon_dir) if adapter_dir else None
    files, missing = demo_files(demos_dir, training_tasks(suite))
    log = (lambda s: None) if quiet else click.echo
    if not files:
        raise LexibenchError(f"no demo files for suite {suite.name!r} in {demos_dir} (expected <task>.h5)")
    if missing:
        click.echo(f"warning: no demos for {len(missing)} task(s) of {suite.name}: {', '.join(missing)}", err=True)
    if zoo_entry is not None:
        from lexibench.zoo import commit_id

        commit = commit_id()  # the code this stint runs, before minutes of sample building
        demos_digest = _check_demos(zoo_entry, files)
    else:
        commit = demos_digest = None
    cache = artifacts_root() / "cache" / "backbone-samples"
    samples = build_samples(files, cfg.cameras, cfg.num_points, per_task, cache, log)
    lang = encode(samples.instructions, cache / "text-embeddings.npz")
    opts = TrainOptions(steps=steps, minutes=minutes, batch_size=batch_size, lr=lr, seed=seed, augment=augment,
                        threads=threads, device=device)
    injector, conditioning = None, None
    if subtask_codes:
        conditioning, injector = codes.training_conditioning(
            samples, adapter_dir=adapter_dir, lexicon_dir=lexicon_dir, codes_file=codes_file,
            subtask_only=subtask_only, wording=wording, log=log, opened=opened, segments=segments,
            scheduler_options=scheduler_options)
    ident = json.dumps({**({"init_from": str(init_from)} if init_from else {}),
                        "samples": samples.meta.get("key"), "config": cfg.to_dict(),
                        "injector": asdict(injector) if injector else None, "seed": seed, "batch": batch_size,
                        "lr": lr, "augment": augment, "codes": Path(codes_file).name if codes_file else None,
                        "adapter": str(adapter_dir) if adapter_dir else None,
                        "wording": wording if subtask_codes else None,
                        **({"segments": segments, "scheduler": scheduler_options} if subtask_codes else {})},
                       sort_keys=True)
    digest = hashlib.sha256(ident.encode()).hexdigest()[:10]
    out = Path(out_dir) if out_dir else policies_dir(backbone) / f"{suite.name}-{digest}"
    if resume and (out / "checkpoint.json").exists():
        read_meta(out)  # a corrupt checkpoint fails here with one line
    extra = {"train": {"suite": suite.name, "demos": "DEMOS" if zoo_entry else str(demos_dir), "per_task": per_task,
                       "demos_per_task": samples.meta.get("demos_per_task"), "key": samples.meta.get("key"),
                       "subtask_codes": bool(subtask_codes), "subtask_only": bool(subtask_only),
                       "adapter": str(adapter_dir) if adapter_dir else None,
                       "wording": wording if subtask_codes else None,
                       "segments": segments if subtask_codes else None,
                       "scheduler_options": scheduler_options if subtask_codes else None,
                       "missing_tasks": missing}}
    log(f"training {backbone} on {len(samples)} samples ({len(samples.tasks)} tasks) -> {out}")
    start_step = int(read_meta(out)["train"]["step"]) if resume and (out / "checkpoint.json").exists() else 0
    t0 = time.time()
    try:
        meta = train(backbone, samples, cfg, out, opts, injector=injector, conditioning=conditioning, lang=lang,
                     resume=resume, extra_meta=extra, progress=not quiet, log=log, stop_after_minutes=stop_after,
                     init_from=init_dir)
    finally:
        if zoo_entry is not None and (out / "checkpoint.json").exists():
            _record_stint(zoo_entry, out, start_step, time.time() - t0, threads, device, suite, samples, per_task,
                          commit, demos_digest)
    t = meta["train"]
    click.echo(f"trained {backbone}: {t['step']} steps in {t['elapsed_s']:.0f} s, {t['samples']} samples, "
               f"{t['parameters']} parameters -> {out}")


def _check_demos(entry: str, files: list[Path]) -> str:
    """The content digest of this stint's demos; a warning line when the entry was trained on
    other demos (its card's ``training.data.digest``)."""
    from lexibench import zoo
    from lexibench_plugins.maniskill.demos import demo_set_digest

    digest = demo_set_digest(files)
    card_file = zoo.entry_dir(entry) / zoo.CARD
    if card_file.is_file():
        known = (zoo.load_card(zoo.entry_dir(entry)).get("training", {}).get("data", {}) or {}).get("digest")
        if known and known != digest:
            click.echo(f"warning: these demos (digest {digest}) are not the ones zoo/{entry} was trained on "
                       f"({known}); the stint goes on, and its card line names the new digest", err=True)
    return digest


def _record_stint(entry: str, out: Path, start_step: int, wall_s: float, threads: int, device: str, suite,
                  samples, per_task, commit: str | None = None, demos_digest: str | None = None) -> None:
    """Write this training stint (and the entry's data and schedule) into the zoo card."""
    import sys

    from lexibench import zoo

    from .training import read_meta

    meta = read_meta(out)
    t = meta["train"]
    argv = ["lexibench", *_portable(sys.argv[1:])] if sys.argv and sys.argv[0].endswith("lexibench") else None
    per = t.get("demos_per_task")
    counts = sorted(set(per.values())) if isinstance(per, dict) else [per]
    by_task = {"demos_by_task": dict(per)} if isinstance(per, dict) and len(counts) > 1 else {}
    zoo.record_training_stint(
        entry, kind="policy", backbone=meta["backbone"], suite=suite.name,
        data={"suite": suite.name, "tasks": list(samples.tasks),
              "demos_per_task": int(counts[0]) if len(counts) == 1 and counts[0] is not None else None, **by_task,
              "per_task": per_task, "samples": int(t["samples"]),
              **({"digest": demos_digest} if demos_digest else {}),
              "regenerate": f"lexibench demos collect --suite {suite.name} --per-task "
                            f"{per_task or (counts[-1] if counts[-1] is not None else 20)} --workers 2 --out DEMOS"},
        schedule={"steps_planned": t.get("steps_budget"), "steps_done": int(t["step"]),
                  "batch_size": t["batch_size"], "lr": t["lr"], "weight_decay": t["weight_decay"],
                  "warmup_steps": t["warmup_steps"], "decay": "cosine to 10% over steps_planned",
                  "seed": t["seed"], "augment": t["augment"],
                  **({"init_from": dict(t["init_from"])} if t.get("init_from") else {})},
        stint={"start_step": int(start_step), "end_step": int(t["step"]), "wall_s": round(wall_s, 1),
               "device": device, "threads": int(threads), "commit": commit, "demos_digest": demos_digest,
               "command": " ".join(argv) if argv else None},
        finished=bool(t.get("finished")), config=meta.get("config"))


def _portable(args: list[str]) -> list[str]:
    """A command line for a card: the demo directory as ``DEMOS``, other absolute paths as ``PATH``."""
    out, placeholder = [], None
    for a in args:
        if placeholder:
            out.append(placeholder)
            placeholder = None
        elif a == "--demos":
            out.append(a)
            placeholder = "DEMOS"
        elif a.startswith("--demos="):
            out.append("--demos=DEMOS")
        else:
            out.append("PATH" if a.startswith("/") else a)
    return out


def attach(cli) -> None:
    """Add ``train policy`` to the shared ``train`` group."""
    from lexibench.cli import ensure_group

    ensure_group(cli, "train", "Train codebooks, adapters and policies.").add_command(train_policy)

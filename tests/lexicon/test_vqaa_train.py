"""VQAA training, checkpoints, the frozen API, the analyses and the commands (tiny configs, synthetic data)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
import torch
from click.testing import CliRunner

from lexibench.errors import LexibenchError
from lexibench_plugins.lexicon.vqaa.api import FrozenLexicon
from lexibench_plugins.lexicon.vqaa.checkpoint import load_checkpoint, save_checkpoint
from lexibench_plugins.lexicon.vqaa.data import load_segments
from lexibench_plugins.lexicon.vqaa.synthetic import SyntheticSegments
from lexibench_plugins.lexicon.vqaa.train import train_codebook

from .vqaa_helpers import tiny_batch, tiny_config

torch.set_num_threads(1)


def _dataset(n=48, seed=0):
    return SyntheticSegments(n=n, num_tasks=6, min_len=10, max_len=20, images=False, seed=seed)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A tiny no-V3A model trained briefly on synthetic segments."""
    out = tmp_path_factory.mktemp("vqaa") / "ckpt"
    cfg = tiny_config("no-v3a", steps=80, replace_every=20, replace_stop_fraction=0.5, save_every=1000)
    summary = train_codebook(cfg, _dataset(), out, show_progress=False, dataset_ref={"kind": "synthetic"},
                             normalization={"kind": "synthetic"})
    return out, summary


def test_a_short_training_lowers_the_loss(trained):
    out, summary = trained
    meta = json.loads((out / "checkpoint.json").read_text())
    hist = meta["history"]
    assert meta["step"] == 80 and len(hist) == 16
    first, last = hist[0]["L_AA"], sum(h["L_AA"] for h in hist[-3:]) / 3
    assert last < 0.7 * first
    assert (out / "loss_curves.png").stat().st_size > 1000
    assert summary["segments_per_s"] > 0
    assert meta["normalization"] == {"kind": "synthetic"}


def test_checkpoint_round_trip_gives_identical_outputs(trained, tmp_path):
    out, _ = trained
    model, meta = load_checkpoint(out)
    batch = tiny_batch(n=5, seed=7)
    again = tmp_path / "copy"
    save_checkpoint(again, model, {"step": meta["step"]})
    model2, _ = load_checkpoint(again)
    a, b = model.quantize(batch["x"], batch["mask"]), model2.quantize(batch["x"], batch["mask"])
    assert torch.equal(a.global_idx, b.global_idx) and torch.equal(a.detail_idx, b.detail_idx)
    assert torch.equal(a.z_global, b.z_global) and torch.equal(a.z_detail, b.z_detail)
    da = model.decode(a.z_global, a.z_detail, batch["mask"], generator=torch.Generator().manual_seed(0))
    db = model2.decode(b.z_global, b.z_detail, batch["mask"], generator=torch.Generator().manual_seed(0))
    assert torch.equal(da["ee"], db["ee"]) and torch.equal(da["gripper"], db["gripper"])
    for k, v in model.state_dict().items():  # codebooks and their usage buffers included
        assert torch.equal(v, model2.state_dict()[k]), k


def test_frozen_lexicon_api(trained):
    out, _ = trained
    lex = FrozenLexicon.load(out)
    cfg = lex.config
    batch = tiny_batch(n=4, seed=3)
    gi, di, gc, dc = lex.encode(batch)
    assert gi.shape == (4,) and di.shape == (4, cfg.num_detail_codes)
    assert gc.shape == (4, cfg.code_dim) and dc.shape == (4, cfg.num_detail_codes, cfg.code_dim)
    g_book, d_book = lex.codebooks()
    assert g_book.shape == (cfg.global_codebook_size, cfg.code_dim)
    assert torch.equal(gc, g_book[gi]) and torch.equal(dc, d_book[di])  # hard codewords
    assert all(not p.requires_grad for p in lex.model.parameters())
    rec = lex.decode(gc, dc, 12)
    assert rec["ee"].shape == (4, 12, 9) and rec["gripper"].shape == (4, 12)
    assert torch.equal(lex.decode(gc, dc, 12)["ee"], rec["ee"])  # seeded: deterministic
    lengths = lex.decode(gc, dc, torch.tensor([5, 12, 8, 3]))
    assert (lengths["ee"][0, 5:] == 0).all() and lengths["mask"].sum() == 28
    assert lex.normalization == {"kind": "synthetic"}


def test_resume_continues_exactly_where_it_stopped(tmp_path):
    cfg = dict(steps=20, replace_every=5, replace_stop_fraction=0.8, save_every=1000, log_every=5)
    ds = _dataset(n=24)
    straight = tmp_path / "straight"
    train_codebook(tiny_config("no-v3a", **cfg), ds, straight, show_progress=False)
    split = tmp_path / "split"
    train_codebook(tiny_config("no-v3a", **cfg), ds, split, until=10, show_progress=False)
    with pytest.raises(LexibenchError, match="--resume"):
        train_codebook(tiny_config("no-v3a", **cfg), ds, split, show_progress=False)
    resumed = train_codebook(None, ds, split, steps=20, resume=True, show_progress=False)
    a, meta_a = load_checkpoint(straight)
    b, meta = load_checkpoint(split)
    assert meta["step"] == 20 and [h["step"] for h in meta["history"]] == [5, 10, 15, 20]
    # the replacement counters cover the whole run, not only the resumed part
    assert meta["replaced"] == meta_a["replaced"] == resumed["replaced"]
    assert [h["replaced_detail"] for h in meta["history"]] == [h["replaced_detail"] for h in meta_a["history"]]
    for k, v in a.state_dict().items():
        assert torch.allclose(v, b.state_dict()[k], atol=1e-6), k


class _CountedImages(SyntheticSegments):
    """Synthetic segments with images that record which items were read with their images."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.image_reads: list[int] = []

    def item(self, i, images=True):
        out = super().item(i, images)
        if "start_image" in out:
            self.image_reads.append(i)
        return out


@pytest.fixture(scope="module")
def v3a_runs(tmp_path_factory):
    """A tiny V3A run (32 segments, 4 batches an epoch) frozen at step 12 of 24, with and without
    the cache of frozen visual features; per run: the model, its history, the image reads and the
    images the frozen visual encoder saw."""
    from lexibench_plugins.lexicon.vqaa.model import VQAA

    runs, seen = {}, []
    real = VQAA.visual_features

    def counted(self, images, trainable):
        if not trainable:
            seen.append(images.shape[0])
        return real(self, images, trainable)

    mp = pytest.MonkeyPatch()
    mp.setattr(VQAA, "visual_features", counted)
    try:
        for cache in (False, True):
            seen.clear()
            ds = _CountedImages(n=32, num_tasks=4, min_len=8, max_len=14, image_size=32, images=True, seed=0)
            cfg = tiny_config("default", image_size=32, steps=24, freeze_visual_fraction=0.5, replace_every=6,
                              replace_stop_fraction=0.5, future_ramp_fraction=0.2, save_every=1000, log_every=4)
            out = tmp_path_factory.mktemp("v3a") / f"cache-{cache}"
            train_codebook(cfg, ds, out, show_progress=False, cache_visual=cache)
            model, meta = load_checkpoint(out)
            runs[cache] = {"model": model, "history": meta["history"], "reads": list(ds.image_reads),
                           "frozen_images": sum(seen)}
    finally:
        mp.undo()
    return runs


def test_after_the_visual_freeze_each_segment_is_read_and_encoded_once(v3a_runs):
    # the first read is train_codebook's check that the items hold images
    cached, plain = v3a_runs[True]["reads"][1:], v3a_runs[False]["reads"][1:]
    # 12 steps of 8 before the freeze read their images; after it only a segment's first batch does
    assert len(cached) == 12 * 8 + 32 and sorted(cached[96:]) == list(range(32))
    assert v3a_runs[True]["frozen_images"] == 2 * 32  # start and end image of each segment, once
    assert len(plain) == 24 * 8 and v3a_runs[False]["frozen_images"] == 2 * 12 * 8


def test_the_cached_visual_features_train_the_model_the_encoder_would(v3a_runs):
    cached, plain = v3a_runs[True], v3a_runs[False]
    for a, b in zip(cached["history"], plain["history"]):
        assert a["step"] == b["step"]
        for k in ("L_VQAA", "L_future", "L_AA"):
            assert a[k] == pytest.approx(b[k], rel=1e-3, abs=1e-5), (a["step"], k)
    assert cached["history"][-1]["L_future"] > 0  # the future loss ran on the cached features
    for k, v in plain["model"].state_dict().items():
        assert torch.allclose(v, cached["model"].state_dict()[k], atol=1e-4, rtol=1e-3), k


def _train_in_pieces(out, cfg: dict, stops: list, n: int = 24) -> list:
    """Train a tiny no-V3A run to each step of ``stops`` (None: the end), resuming in between;
    (model, meta) at each stop."""
    ds, pieces = _dataset(n=n), []
    for i, until in enumerate(stops):
        train_codebook(None if i else tiny_config("no-v3a", **cfg), ds, out, until=until, resume=i > 0,
                       show_progress=False)
        pieces.append(load_checkpoint(out))
    return pieces


def test_the_encoder_and_codebooks_stop_learning_at_the_freeze_and_stay_frozen_on_resume(tmp_path):
    """freeze_codes_fraction: encoder and codebooks fixed from that step on, the decoder trains on
    (without the settle pass, which would re-seed codewords at the freeze: tested on its own)."""
    cfg = dict(steps=20, replace_every=5, replace_stop_fraction=0.5, freeze_codes_fraction=0.5,
               settle_passes=0, save_every=1000, log_every=5)
    (at_freeze, _), _, (final, meta) = _train_in_pieces(tmp_path / "run", cfg, [10, 15, None])
    assert meta["step"] == 20
    for k, v in at_freeze.encoder.state_dict().items():
        assert torch.equal(v, final.encoder.state_dict()[k]), k
    assert torch.equal(at_freeze.detail_vq.codebook, final.detail_vq.codebook)
    assert torch.equal(at_freeze.global_vq.codebook, final.global_vq.codebook)
    assert not torch.equal(at_freeze.decoder.state_dict()["out.weight"], final.decoder.state_dict()["out.weight"])
    # without the option the encoder and codebooks keep learning over the same steps
    [(moved, _)] = _train_in_pieces(tmp_path / "free", {**cfg, "freeze_codes_fraction": 1.0}, [None])
    assert any(not torch.equal(v, moved.encoder.state_dict()[k]) for k, v in at_freeze.encoder.state_dict().items())
    assert not torch.equal(at_freeze.detail_vq.codebook, moved.detail_vq.codebook)


def test_the_usage_counters_restart_at_the_freeze_once_and_a_resumed_run_matches_a_straight_one(tmp_path):
    """A replacement after the freeze counts only frozen features; resuming later does not restart them again."""
    cfg = dict(steps=20, replace_every=4, replace_stop_fraction=0.8, freeze_codes_fraction=0.5,
               save_every=1000, log_every=5)
    (at_11, _), (at_14, _), (b, meta_b) = _train_in_pieces(tmp_path / "split", cfg, [11, 14, None])
    # replacement after step 8, freeze (and restart) at step 10: one batch counted since
    assert int(at_11.detail_vq.batches) == 1 and int(at_11.global_vq.batches) == 1
    assert int(at_14.detail_vq.batches) == 2  # replaced after step 12, then steps 12 and 13
    [(a, meta_a)] = _train_in_pieces(tmp_path / "straight", cfg, [None])
    assert meta_a["replaced"] == meta_b["replaced"]
    for k, v in a.state_dict().items():
        assert torch.allclose(v, b.state_dict()[k], atol=1e-6), k


@pytest.mark.parametrize("value", [1.5, -0.1, "half", True])
def test_a_fraction_out_of_range_is_one_clear_error(value):
    with pytest.raises(LexibenchError, match="freeze_codes_fraction must be a fraction between 0 and 1"):
        tiny_config("no-v3a", freeze_codes_fraction=value)


@pytest.mark.parametrize("value", [-1, 2.5, True])
def test_settle_passes_that_are_not_a_count_are_one_clear_error(value):
    with pytest.raises(LexibenchError, match="settle_passes must be a whole number >= 0"):
        tiny_config("no-v3a", settle_passes=value)


def _codes_in_use(model, ds):
    from lexibench_plugins.lexicon.vqaa.synthetic import collate_segments

    b = collate_segments([ds[i] for i in range(len(ds))])
    q = model.quantize(b["x"], b["mask"])
    return len(q.global_idx.unique()), len(q.detail_idx.unique())


def test_the_settle_pass_leaves_every_code_in_use_on_the_training_set(tmp_path):
    """settle_passes: at the last replacement (step 30 of 40, codes frozen from 20) every codeword
    no training segment selects is re-seeded; without it codes stay unused (measured: 39-44 of 48)."""
    ds = SyntheticSegments(n=48, num_tasks=6, min_len=10, max_len=20, images=False, seed=2)
    cfg = dict(steps=40, replace_every=5, replace_stop_fraction=0.75, freeze_codes_fraction=0.5, save_every=1000,
               global_codebook_size=12, detail_codebook_size=48, seed=2)
    used = {}
    for passes in (0, 5):
        out = tmp_path / f"settle-{passes}"
        summary = train_codebook(tiny_config("no-v3a", settle_passes=passes, **cfg), ds, out, show_progress=False)
        model, meta = load_checkpoint(out)
        used[passes] = _codes_in_use(model, ds)
        assert meta["settled"] == summary["settled"]
    assert used[0][1] < 48 and used[5] == (12, 48)
    settled = summary["settled"]
    assert settled["step"] == 30 and settled["detail"]["unused"] == 0 and settled["detail"]["reseeded"] >= 48 - used[0][1]
    assert summary["replaced"]["detail"] >= settled["detail"]["reseeded"]


@pytest.mark.parametrize("damage", ["missing", "garbage_weights", "garbage_json", "no_weights", "wrong_config"])
def test_a_corrupt_checkpoint_is_one_clear_error(trained, tmp_path, damage):
    import shutil

    src, _ = trained
    ckpt = tmp_path / "ckpt"
    if damage != "missing":
        shutil.copytree(src, ckpt)
    if damage == "garbage_weights":
        (ckpt / "model.safetensors").write_bytes(b"\x00garbage" * 10)
    elif damage == "garbage_json":
        (ckpt / "checkpoint.json").write_text("{not json")
    elif damage == "no_weights":
        (ckpt / "model.safetensors").unlink()
    elif damage == "wrong_config":
        meta = json.loads((ckpt / "checkpoint.json").read_text())
        meta["config"]["hidden_dim"] = 64
        (ckpt / "checkpoint.json").write_text(json.dumps(meta))
    with pytest.raises(LexibenchError) as err:
        FrozenLexicon.load(ckpt)
    msg = str(err.value)
    assert "\n" not in msg and str(ckpt) in msg
    assert ("does not exist" in msg) if damage == "missing" else ("corrupt VQAA checkpoint" in msg)


def test_the_dataset_loader_says_it_is_not_available_yet(tmp_path, monkeypatch):
    import importlib

    real = importlib.import_module

    def no_dataset(name, *a, **k):
        if name == "lexibench_plugins.lexicon.dataset":
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return real(name, *a, **k)

    monkeypatch.setattr(importlib, "import_module", no_dataset)
    with pytest.raises(LexibenchError, match=r"AtomAction dataset loader not available yet \(issue 5\)"):
        load_segments(tmp_path)


def test_analysis_reports_usage_perplexity_probe_and_reconstruction(trained, tmp_path):
    from lexibench_plugins.lexicon.vqaa.analyze import analyze_codebook, render_tables

    out, _ = trained
    res = analyze_codebook(out, _dataset(n=60, seed=5), tmp_path / "analysis", batch_size=32, euler_steps=4)
    cfg = FrozenLexicon.load(out).config
    g, d = res["codebooks"]["global"], res["codebooks"]["detail"]
    assert g["size"] == cfg.global_codebook_size and 1 <= g["in_use"] <= g["size"]
    assert 0 < g["normalized_perplexity"] <= 1 and 0 < d["normalized_perplexity"] <= 1
    assert sum(g["counts"]) == 60 and sum(d["counts"]) == 60 * cfg.num_detail_codes
    for name in ("global", "detail"):
        p = res["probe"][name]
        assert p["folds"] == 5 and p["n"] == 60 and 0 <= p["accuracy"] <= 1 and 0 <= p["majority"] <= 1
    assert set(res["reconstruction"]["per_type"]) <= set(SyntheticSegments.__init__.__defaults__[2])
    assert (tmp_path / "analysis" / "tsne_global.png").stat().st_size > 1000
    assert (tmp_path / "analysis" / "tsne_detail.png").exists()
    saved = json.loads((tmp_path / "analysis" / "analysis.json").read_text())
    assert saved["codebooks"]["global"]["in_use"] == g["in_use"]
    table = render_tables(res)
    assert "norm. perplexity" in table and "reach" in table


def test_linear_probe_beats_the_majority_on_separable_codes():
    import numpy as np

    from lexibench_plugins.lexicon.vqaa.analyze import linear_probe

    rng = np.random.default_rng(0)
    y = rng.integers(0, 3, 120)
    X = np.eye(3)[y] + rng.normal(0, 0.1, (120, 3))
    groups = np.array([f"t{i % 6}" for i in range(120)])
    res = linear_probe(X, y, groups)
    assert res["accuracy"] > 0.95 and res["majority"] < 0.5
    assert "skipped" in linear_probe(X, y, np.array(["one"] * 120))


# ----------------------------------------------------------------------------- commands
def _cli(args):
    from lexibench.cli import cli

    return CliRunner().invoke(cli, args, catch_exceptions=True)


def test_the_commands_are_attached_to_shared_groups():
    import click

    from lexibench_plugins.lexicon.commands_vqaa import analyze_group, attach, train_group

    assert train_group() is train_group() and "codebook" in train_group().commands
    assert "codebook" in analyze_group().commands
    root = click.Group("root")
    other = click.Group("train")  # a group another module attached first
    other.add_command(click.Command("adapter"))
    root.add_command(other)
    attach(root)
    assert set(root.commands["train"].commands) == {"adapter", "codebook"}
    assert "codebook" in root.commands["analyze"].commands


def test_train_and_analyze_commands_end_to_end(tmp_path):
    out = tmp_path / "ck"
    sets = sum((["--set", f"{k}={v}"] for k, v in dict(hidden_dim=32, group_dim=16, code_dim=16, num_heads=2,
               encoder_layers=1, decoder_layers=1, global_codebook_size=6, detail_codebook_size=12,
               num_detail_codes=3, batch_size=8, log_every=2).items()), [])
    r = _cli(["train", "codebook", "--synthetic", "--synthetic-segments", "24", "--variant", "no-v3a", *sets,
              "--steps", "4", "--out", str(out), "--quiet", "--threads", "1"])
    assert r.exit_code == 0, r.output
    assert "trained 4 steps" in r.output and (out / "model.safetensors").exists()
    r = _cli(["analyze", "codebook", str(out), "--synthetic", "--synthetic-segments", "24", "--no-tsne", "--json",
              "--threads", "1", "--euler-steps", "2"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.output)["codebooks"]["global"]["size"] == 6


def test_command_errors_are_one_line_without_traceback(tmp_path, capsys):
    from lexibench.cli import main

    for args in (["train", "codebook", "--out", str(tmp_path / "x")],
                 ["train", "codebook", "--synthetic", "--variant", "bogus", "--out", str(tmp_path / "y")],
                 ["analyze", "codebook", str(tmp_path / "y"), "--synthetic"]):
        with pytest.raises(SystemExit) as exit_:
            main(args)
        err = capsys.readouterr().err.strip()
        assert exit_.value.code == 2, (args, err)
        assert err.startswith("Error: ") and "\n" not in err and "Traceback" not in err, err
    # the real entry point, in its own process, on a missing checkpoint
    proc = subprocess.run([sys.executable, "-m", "lexibench", "analyze", "codebook", str(tmp_path / "nope"),
                           "--synthetic"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"Error: checkpoint {tmp_path / 'nope'} does not exist"


def test_linear_probe_counts_unconverged_folds_instead_of_warning(recwarn):
    import numpy as np

    from lexibench_plugins.lexicon.vqaa.analyze import linear_probe

    rng = np.random.default_rng(0)
    X = rng.normal(size=(60, 200))  # more dimensions than samples: separable folds
    y = np.repeat(np.arange(3), 20)
    groups = np.tile(np.arange(6), 10)
    with pytest.MonkeyPatch.context() as mp:
        import sklearn.linear_model

        real = sklearn.linear_model.LogisticRegression
        mp.setattr(sklearn.linear_model, "LogisticRegression", lambda **kw: real(**{**kw, "max_iter": 1}))
        res = linear_probe(X, y, groups)
    assert res["unconverged_folds"] == 5 and 0 <= res["accuracy"] <= 1
    assert not [w for w in recwarn if "converge" in str(w.message)]


def test_a_checkpoint_from_before_an_option_loads_with_the_behaviour_it_was_trained_with(trained, tmp_path):
    """replace_from, code_norm, freeze_codes_fraction, settle_passes: missing keys mean NSVQ's rule,
    no norm, no freeze, no settle pass."""
    import shutil

    from lexibench_plugins.lexicon.vqaa.checkpoint import OPTIONS_BEFORE, read_meta
    from lexibench_plugins.lexicon.vqaa.config import VQAAConfig

    assert VQAAConfig().replace_from == "data"  # a default unlike the old behaviour: the fallback is visible
    src, _ = trained
    old = tmp_path / "old"
    shutil.copytree(src, old)
    meta = json.loads((old / "checkpoint.json").read_text())
    for key in OPTIONS_BEFORE:
        del meta["config"][key]
    (old / "checkpoint.json").write_text(json.dumps(meta))
    assert OPTIONS_BEFORE == {"replace_from": "used", "code_norm": False, "freeze_codes_fraction": 1.0,
                              "settle_passes": 0}
    config = load_checkpoint(old)[0].config
    for key, value in OPTIONS_BEFORE.items():
        assert read_meta(old)["config"][key] == value and getattr(config, key) == value, key


class _Planted:
    """A pickle that, when loaded, creates a file: what a crafted optimizer.pt could do."""

    target = ""

    def __reduce__(self):
        import os

        return (os.mkdir, (self.target,))


def test_a_crafted_optimizer_pickle_does_not_run(trained, tmp_path):
    import shutil

    from lexibench_plugins.lexicon.vqaa.checkpoint import OPTIM, load_training_state

    src, _ = trained
    ckpt = tmp_path / "ckpt"
    shutil.copytree(src, ckpt)
    # the real training state loads (tensors and plain containers)
    state = load_training_state(ckpt)
    assert {"optimizer", "scheduler", "torch_rng"} <= set(state)
    planted = _Planted()
    planted.target = str(tmp_path / "pwned")
    torch.save({"optimizer": planted}, ckpt / OPTIM)
    with pytest.raises(LexibenchError, match="holds more than tensors"):
        load_training_state(ckpt)
    assert not (tmp_path / "pwned").exists()
    with pytest.raises(LexibenchError, match="holds more than tensors"):
        train_codebook(None, _dataset(), ckpt, steps=90, show_progress=False,
                       resume=True, dataset_ref={"kind": "synthetic"}, normalization={"kind": "synthetic"})
    assert not (tmp_path / "pwned").exists()

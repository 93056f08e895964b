"""Checkpoint round trips, corrupt checkpoints, a tiny end-to-end training run and the policy."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from lexibench.errors import LexibenchError
from lexibench.interfaces import EpisodeContext, Observation, TaskSpec
from lexibench_plugins.backbones.policy import BackbonePolicy, default_checkpoint
from lexibench_plugins.backbones.samples import make_batch
from lexibench_plugins.backbones.training import TrainOptions, batch_indices, load_checkpoint, train


def _train(tmp_path, cfg, samples, lang, steps=3, **kw):
    return train("rvt", samples, cfg, tmp_path / "ckpt", TrainOptions(steps=steps, batch_size=4, save_every=0),
                 lang=lang, progress=False, log=lambda s: None, **kw)


def test_tiny_training_runs_and_reduces_the_loss(tmp_path, tiny_rvt_config, synthetic, lang_table):
    from lexibench_plugins.backbones.rvt import RVT

    torch.manual_seed(0)
    fresh = RVT(tiny_rvt_config)
    batch = make_batch(synthetic, np.arange(8), tiny_rvt_config, lang_table)
    with torch.no_grad():
        before = float(fresh.compute_loss(batch, fresh(batch))[0])
    meta = train("rvt", synthetic, tiny_rvt_config, tmp_path / "ckpt",
                 TrainOptions(steps=40, batch_size=8, lr=3e-3, warmup_steps=5, augment=False, save_every=0),
                 lang=lang_table, progress=False, log=lambda s: None)
    assert meta["train"]["step"] == 40 and meta["train"]["finished"]
    model, _ = load_checkpoint(tmp_path / "ckpt")
    with torch.no_grad():
        after = float(model.compute_loss(batch, model(batch))[0])
    assert after < before - 0.5


def test_checkpoint_round_trip_same_outputs(tmp_path, tiny_rvt_config, synthetic, lang_table):
    _train(tmp_path, tiny_rvt_config, synthetic, lang_table)
    m1, meta = load_checkpoint(tmp_path / "ckpt")
    m2, _ = load_checkpoint(tmp_path / "ckpt")
    batch = make_batch(synthetic, np.arange(3), tiny_rvt_config, lang_table)
    p1, p2 = m1.predict(batch), m2.predict(batch)
    assert all(torch.equal(p1[k], p2[k]) for k in p1)
    assert meta["config"]["resolution"] == 16 and meta["backbone"] == "rvt"


def test_resume_continues_exactly(tmp_path, tiny_rvt_config, synthetic, lang_table):
    # 2 + 2 resumed steps end in the same weights as 4 straight steps
    a, b = tmp_path / "a", tmp_path / "b"
    opts = dict(batch_size=4, save_every=0, warmup_steps=2)
    train("rvt", synthetic, tiny_rvt_config, a, TrainOptions(steps=4, **opts), lang=lang_table, progress=False,
          log=lambda s: None)
    train("rvt", synthetic, tiny_rvt_config, b, TrainOptions(steps=4, **opts), lang=lang_table, progress=False,
          log=lambda s: None, stop_after=2)
    assert not json.loads((b / "checkpoint.json").read_text())["train"]["finished"]
    with pytest.raises(LexibenchError, match="--resume"):
        train("rvt", synthetic, tiny_rvt_config, b, TrainOptions(steps=4, **opts), lang=lang_table, progress=False,
              log=lambda s: None)
    train("rvt", synthetic, tiny_rvt_config, b, TrainOptions(steps=4, **opts), lang=lang_table, progress=False,
          resume=True, log=lambda s: None)
    ma, _ = load_checkpoint(a)
    mb, meta = load_checkpoint(b)
    assert meta["train"]["step"] == 4
    sa, sb = ma.state_dict(), mb.state_dict()
    assert all(torch.allclose(sa[k], sb[k], atol=1e-6) for k in sa)


def test_sample_order_is_fixed_by_the_seed():
    a = [batch_indices(100, 16, 7, s).tolist() for s in range(10)]
    b = [batch_indices(100, 16, 7, s).tolist() for s in range(10)]
    c = [batch_indices(100, 16, 8, s).tolist() for s in range(10)]
    assert a == b and a != c
    assert sorted(sum(a[:6], [])) == sorted(set(sum(a[:6], [])))  # one epoch: no repeats


@pytest.mark.parametrize("damage", ["json", "weights", "missing", "format"])
def test_corrupt_checkpoint_is_one_line_error(tmp_path, tiny_rvt_config, synthetic, lang_table, damage):
    _train(tmp_path, tiny_rvt_config, synthetic, lang_table, steps=1)
    d = tmp_path / "ckpt"
    if damage == "json":
        (d / "checkpoint.json").write_text("{not json")
    elif damage == "weights":
        (d / "model.safetensors").write_bytes(b"\x00garbage" * 10)
    elif damage == "missing":
        (d / "checkpoint.json").unlink()
    else:
        meta = json.loads((d / "checkpoint.json").read_text())
        meta["format"] = "something-else"
        (d / "checkpoint.json").write_text(json.dumps(meta))
    with pytest.raises(LexibenchError) as err:
        load_checkpoint(d)
    assert "\n" not in str(err.value) and str(d) in str(err.value)


def _obs(samples, i, cameras=("front", "wrist")):
    pts = samples.points[i].astype(np.float32)[: samples.counts[i]]
    return Observation(instruction="reach the red blob", keyframe_index=0, point_cloud=pts,
                       cameras={c: {} for c in cameras},
                       proprio={"gripper_open": True, "finger_positions": np.full(2, 0.04, np.float32),
                                "tcp_position": np.zeros(3, np.float32),
                                "tcp_quaternion": np.array([0, 1, 0, 0], np.float32), "keyframe_index": 0})


def test_policy_acts_and_batches_alike(tmp_path, tiny_rvt_config, synthetic, lang_table, monkeypatch):
    import lexibench_plugins.backbones.language as language

    monkeypatch.setattr(language, "encode", lambda texts, cache_file=None: np.repeat(lang_table, len(list(texts)), 0))
    _train(tmp_path, tiny_rvt_config, synthetic, lang_table)
    model, meta = load_checkpoint(tmp_path / "ckpt")
    pol = BackbonePolicy(model, meta, tmp_path / "ckpt")
    ctx = EpisodeContext(task=TaskSpec("t", "T-v1", "seen"), instruction="", env_seed=0, episode_key="k", max_keyframes=3)
    pol.reset(ctx)
    a = pol.act(_obs(synthetic, 0))
    pol.reset_batch([ctx, ctx])
    b = pol.act_batch([_obs(synthetic, 0), None])
    assert b[1] is None
    assert np.allclose(a.position, b[0].position) and np.allclose(a.quaternion, b[0].quaternion)
    assert pol.describe()["backbone"] == "rvt" and pol.describe()["train"]["step"] == 3
    with pytest.raises(LexibenchError, match="cameras"):
        pol.act(_obs(synthetic, 0, cameras=("front",)))


def test_missing_default_checkpoint_names_the_train_command(tmp_path, monkeypatch):
    monkeypatch.setenv("LEXIBENCH_ARTIFACTS", str(tmp_path))
    with pytest.raises(LexibenchError, match="lexibench train policy --backbone rvt --suite seen"):
        default_checkpoint("rvt", "seen")


def _cli(*args, env=None):
    from click.testing import CliRunner

    from lexibench.cli import cli

    return CliRunner().invoke(cli, list(args), env=env, catch_exceptions=False)


def test_train_cli_errors_are_one_line(tmp_path):
    env = {"LEXIBENCH_ARTIFACTS": str(tmp_path)}
    r = _cli("train", "policy", "--backbone", "rvt", "--demos", str(tmp_path / "nowhere"), "--steps", "1", env=env)
    assert r.exit_code != 0 and "does not exist" in r.output and "Traceback" not in r.output
    r = _cli("train", "policy", "--backbone", "nope", "--demos", str(tmp_path), "--steps", "1", env=env)
    assert r.exit_code != 0 and "unknown trainable backbone" in r.output
    r = _cli("train", "policy", "--backbone", "rvt", "--demos", str(tmp_path), env=env)
    assert r.exit_code != 0 and "--steps N or --minutes M" in r.output
    r = _cli("train", "policy", "--backbone", "rvt", "--demos", str(tmp_path), "--steps", "1", "--option",
             "bogus=1", env=env)
    assert r.exit_code != 0 and "unknown rvt option(s) ['bogus']" in r.output
    r = _cli("train", "policy", "--backbone", "rvt", "--demos", str(tmp_path), "--steps", "1", "--adapter",
             str(tmp_path), env=env)
    assert r.exit_code != 0 and "go with --subtask-codes" in r.output
    r = _cli("train", "policy", "--backbone", "rvt", "--demos", str(tmp_path), "--steps", "1", "--subtask-codes",
             "--subtask-only", "--adapter", str(tmp_path), env=env)
    assert r.exit_code != 0 and "neither --codes nor --subtask-only" in r.output
    # the adapter is checked before the demos are read (an empty demo folder would fail later)
    r = _cli("train", "policy", "--backbone", "rvt", "--demos", str(tmp_path), "--steps", "1", "--subtask-codes",
             "--adapter", str(tmp_path / "no-adapter"), env=env)
    assert r.exit_code != 0 and "no adapter checkpoint" in r.output and "Traceback" not in r.output


@pytest.mark.slow
def test_run_without_checkpoint_names_the_train_command(tmp_path):
    from tests.helpers import lexibench

    env = {**__import__("os").environ, "LEXIBENCH_ARTIFACTS": str(tmp_path)}
    r = lexibench("run", "--suite", "seen", "--backbone", "rvt", "--seeds", "0", "--episodes", "1",
                  "--out", str(tmp_path / "run"), env=env)
    assert r.returncode != 0 and "lexibench train policy --backbone rvt" in r.stderr
    assert "Traceback" not in r.stderr


def test_default_checkpoint_prefers_finished_runs(tmp_path, monkeypatch, tiny_rvt_config, synthetic, lang_table):
    monkeypatch.setenv("LEXIBENCH_ARTIFACTS", str(tmp_path))
    root = tmp_path / "policies" / "rvt"
    opts = dict(batch_size=4, save_every=0)
    train("rvt", synthetic, tiny_rvt_config, root / "seen-aaa", TrainOptions(steps=1, **opts), lang=lang_table,
          progress=False, log=lambda s: None, extra_meta={"train": {"suite": "seen"}})
    train("rvt", synthetic, tiny_rvt_config, root / "seen-bbb", TrainOptions(steps=3, **opts), lang=lang_table,
          progress=False, log=lambda s: None, stop_after=1)  # newer but unfinished
    assert default_checkpoint("rvt", "seen") == root / "seen-aaa"
    with pytest.raises(LexibenchError, match="--subtask-codes"):
        default_checkpoint("rvt", "seen", subtask_codes=True)


def test_train_policy_trains_on_the_seen_tasks_only():
    from lexibench.errors import LexibenchError
    from lexibench.suite import resolve_suite
    from lexibench_plugins.backbones.commands import training_tasks

    assert training_tasks(resolve_suite("smoke")) == ["pick_cube", "stack_cube"]  # not push_cube (unseen)
    assert len(training_tasks(resolve_suite("seen"))) == 18
    with pytest.raises(LexibenchError, match="no seen tasks"):
        training_tasks(resolve_suite("unseen"))

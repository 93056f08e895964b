"""A trainable keyframe backbone in its own package (examples/lexibench-example-keyframe):
pip-installed, registered through ``register_keyframe_models``, trained with
``lexibench train policy`` on real demos and run with ``lexibench run``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from lexibench.plugins import load_plugin_manager as _LOAD

from ..helpers import lexibench

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "lexibench-example-keyframe"


@pytest.fixture(scope="module")
def keyframe_site(tmp_path_factory):
    target = tmp_path_factory.mktemp("site-keyframe")
    r = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
                        "--disable-pip-version-check", "--target", str(target), str(EXAMPLE)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return target


def _env(site: Path, tmp_path: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")])
    env.pop("LEXIBENCH_PLUGINS", None)
    env["LEXIBENCH_RESULTS"] = str(tmp_path / "results")
    env["LEXIBENCH_ARTIFACTS"] = str(tmp_path / "artifacts")
    return env


def test_registered_model_is_a_backbone_and_a_trainable_model(keyframe_site, tmp_path):
    env = _env(keyframe_site, tmp_path)
    r = lexibench("plugins", "--json", env=env)
    assert r.returncode == 0, r.stderr
    info = {p["name"]: p for p in json.loads(r.stdout)}
    assert info["twoview"]["distribution"] == "lexibench-example-keyframe"
    assert "register_keyframe_models" in info["twoview"]["hooks"]
    # listed under the package that registered the model, not under the backbones plugin
    assert info["twoview"]["registered"]["backbone"] == ["twoview"]
    assert "twoview" not in info["backbones"]["registered"]["backbone"]
    r = lexibench("train", "policy", "--help", env=env)
    assert r.returncode == 0
    # an untrained model is a clear one-line error naming the train command
    r = lexibench("run", "--suite", "smoke", "--backbone", "twoview", "--episodes", "1", env=env)
    assert r.returncode != 0 and "lexibench train policy --backbone twoview" in r.stderr
    assert "Traceback" not in r.stderr


def _registry_with(monkeypatch, **hooks):
    """The backbones registry seeing one extra plugin (and no other entry points)."""
    import types

    from lexibench import plugins
    from lexibench.hookspecs import hookimpl
    from lexibench_plugins.backbones import registry

    plugin = types.SimpleNamespace(**{k: hookimpl(v) for k, v in hooks.items()})
    monkeypatch.setenv("LEXIBENCH_PLUGINS", "")
    monkeypatch.setattr(plugins, "load_plugin_manager", lambda: _LOAD(extra_plugins=[("extra", plugin)]))
    registry.third_party.cache_clear()
    return registry


@pytest.fixture
def clean_registry():
    from lexibench_plugins.backbones import registry

    yield
    registry.third_party.cache_clear()


def test_keyframe_model_registration_errors(monkeypatch, clean_registry):
    from lexibench.errors import LexibenchError
    from lexibench_plugins.backbones.rvt import RVT

    def dup(register):
        register("rvt", RVT)

    reg = _registry_with(monkeypatch, register_keyframe_models=dup)
    with pytest.raises(LexibenchError, match="registered twice"):
        reg.names()

    def bad_spec(register):
        register("mine", 42)

    reg = _registry_with(monkeypatch, register_keyframe_models=bad_spec)
    with pytest.raises(LexibenchError, match="give the model class"):
        reg.names()

    def missing(register):
        register("gone", "no_such_module_xyz:Model")

    reg = _registry_with(monkeypatch, register_keyframe_models=missing)
    assert "gone" in reg.names()
    with pytest.raises(LexibenchError, match="cannot be loaded"):
        reg.model_class("gone")

    def not_a_model(register):
        register("plain", dict)

    reg = _registry_with(monkeypatch, register_keyframe_models=not_a_model)
    with pytest.raises(LexibenchError, match="not a KeyframeBackbone"):
        reg.model_class("plain")

    def fine(register):
        register("rvt_copy", RVT, "a second name for RVT")

    reg = _registry_with(monkeypatch, register_keyframe_models=fine)
    assert reg.model_class("rvt_copy") is RVT and reg.descriptions()["rvt_copy"] == "a second name for RVT"


@pytest.mark.slow
def test_third_party_model_trains_on_real_demos_and_runs(keyframe_site, tmp_path):
    env = _env(keyframe_site, tmp_path)
    suite = tmp_path / "mini.yaml"
    suite.write_text(yaml.safe_dump({
        "name": "mini", "simulator": "maniskill", "seeds": [0], "episodes": 1, "max_keyframes": 4,
        "simulator_options": {"cameras": ["front", "wrist"], "image_size": 64},
        "tasks": [{"name": "pick_cube", "sim_task": "PickCube-v1", "split": "seen",
                   "instruction": "pick up the red cube"}],
    }))
    demos = tmp_path / "demos"
    r = lexibench("demos", "collect", "--suite", str(suite), "--per-task", "2", "--out", str(demos), env=env,
                  timeout=300)
    assert r.returncode == 0, r.stderr
    ckpt = tmp_path / "ckpt"
    r = lexibench("train", "policy", "--backbone", "twoview", "--suite", str(suite), "--demos", str(demos),
                  "--steps", "12", "--out", str(ckpt), "--quiet", env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    meta = json.loads((ckpt / "checkpoint.json").read_text())
    assert meta["backbone"] == "twoview" and meta["train"]["step"] == 12 and meta["train"]["finished"]
    assert meta["config"]["resolution"] == 32
    out = tmp_path / "run"
    r = lexibench("run", "--suite", str(suite), "--backbone", "twoview", "--backbone-option",
                  f"checkpoint={ckpt}", "--out", str(out), "--json", env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["completed"] == 1
    manifest = json.loads((out / "manifest.json").read_text())
    assert "twoview" in json.dumps(manifest)

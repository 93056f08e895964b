"""The repository's model zoo: every card validates, every entry loads into its model, and a
zoo entry is what `lexibench run` evaluates from a clone that trained nothing."""

from __future__ import annotations

import json
import os

import pytest

from lexibench import zoo

from ..helpers import lexibench

pytestmark = pytest.mark.real_zoo


def _policy_entries():
    return [c for c in zoo.entries() if c["kind"] == "policy"]


def test_the_repository_has_zoo_entries():
    assert zoo.zoo_root().name == "zoo" and _policy_entries(), "zoo/ holds no policy entry"


@pytest.mark.parametrize("card", _policy_entries(), ids=lambda c: c["name"])
def test_every_policy_entry_validates_and_loads(card):
    from lexibench_plugins.backbones.training import load_checkpoint

    d = zoo.entry_dir(card["name"])
    model, meta = load_checkpoint(d)
    assert meta["backbone"] == card["backbone"] == model.name
    assert int(meta["train"]["step"]) == card["training"]["schedule"]["steps_done"]
    assert meta["train"]["suite"] == card["suite"]
    stints = card["training"]["stints"]
    assert stints and stints[-1]["end_step"] == card["training"]["schedule"]["steps_done"]
    if card.get("evaluation"):
        assert card["evaluation"]["step"] <= card["training"]["schedule"]["steps_done"]
    # the optimizer state is what an exact resume needs: kept while training, dropped once final
    assert (d / "optimizer.safetensors").exists() == (card["status"] != "final"), card["status"]
    size = sum(f.stat().st_size for f in d.iterdir())
    assert size < 10 * 2**20, f"zoo/{card['name']} is {size / 2**20:.1f} MiB (at most 10 MiB per entry)"


@pytest.mark.slow
def test_a_fresh_clone_evaluates_the_zoo_entry(tmp_path):
    card = zoo.find("policy", backbone="bridgevla", suite="seen", subtask_codes=False)[1]  # what a run picks
    env = {**os.environ, "LEXIBENCH_ARTIFACTS": str(tmp_path / "artifacts"), "LEXIBENCH_WORKERS": "1"}
    out = tmp_path / "run"
    r = lexibench("run", "--suite", card["suite"], "--backbone", "bridgevla", "--tasks", "open_drawer",
                  "--seeds", "0", "--episodes", "1", "--out", str(out), env=env, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    announced = [line for line in r.stderr.splitlines() if "using zoo/" in line]
    assert len(announced) == 1 and f"zoo/{card['name']}" in announced[0], r.stderr[-2000:]
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(records) == 1 and records[0]["reason"] != "policy_error", records
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["config"]["arms"][0]["backbone_options"] == {"checkpoint": f"zoo:{card['name']}"}

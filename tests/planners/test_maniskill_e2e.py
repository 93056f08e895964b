"""LexiconVLA with the privileged monitor on real ManiSkill scenes (slow: builds two task scenes)."""

from __future__ import annotations

import json

import pytest
import yaml

from tests.helpers import lexibench


@pytest.mark.slow
def test_privileged_monitor_runs_on_maniskill(tmp_path):
    abl = tmp_path / "abl.yaml"
    abl.write_text(yaml.safe_dump({"name": "privileged-e2e", "backbone": "random", "arms": [
        {"name": "LexiconVLA (random)", "lexicon": True, "planner": "privileged",
         "planner_options": {"error_rate": 0.2}, "wrapper_options": {"no_codebooks": True}}]}))
    out = tmp_path / "run"
    r = lexibench("ablate", "--suite", "rlbench26", "--tasks", "lamp_on,open_drawer", "--seeds", "0",
                  "--episodes", "1", "--ablation", str(abl), "--out", str(out), "--quiet", timeout=600)
    assert r.returncode == 0, r.stderr
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(records) == 2
    for rec in records:
        assert rec["reason"] in ("success", "timeout", "execution_failed"), rec.get("error")
        plan = rec["steps"][0]["info"]["plan"]
        assert plan and all(p["action"] for p in plan)
        for s in rec["steps"]:
            assert {"subtask", "monitor", "scheduler"} <= set(s["info"])

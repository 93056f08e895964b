"""The simulator's spec: CONTRIBUTING.md documents every field, and a real observation matches it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lexibench.interfaces import KeyframeAction, Observation

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def spec():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    return ManiSkillSimulator(image_size=[64, 48], cameras=("front", "wrist")).spec()


def _section(text: str, title: str) -> str:
    start = text.index(title)
    end = text.find("\n## ", start + len(title))
    return text[start:end]


def test_contributing_documents_every_field_of_the_spec(spec):
    doc = _section((ROOT / "CONTRIBUTING.md").read_text(), "## What a policy receives and returns")
    obs, act = spec["observation"], spec["action"]
    names = (list(obs) + list(obs["proprio"]) + list(obs["cameras"]["per_camera"]) + list(act)
             + list(spec["execution"]) + [k for k in spec["execution"]["reachable_region"] if k != "note"]
             + ["enabled"])
    missing = [n for n in names if f"`{n}`" not in doc]
    assert not missing, f"CONTRIBUTING.md does not document {missing}"
    # and the spec names exactly the dataclasses' fields
    import dataclasses

    assert set(obs) == {f.name for f in dataclasses.fields(Observation)}
    assert set(act) == {f.name for f in dataclasses.fields(KeyframeAction)}
    assert spec["execution"]["max_steps_per_keyframe"] == 300 and "300" in doc


def test_docs_spec_page_is_the_smoke_suites_spec():
    """docs/spec.md holds, character for character, what `lexibench spec --suite smoke` prints."""
    from lexibench.cli import spec_text
    from lexibench.suite import resolve_suite
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    sim = ManiSkillSimulator(**resolve_suite("smoke").simulator_options)
    try:
        text = spec_text(sim.spec())
    finally:
        sim.close()
    page = (ROOT / "docs" / "spec.md").read_text()
    block = page.split("```yaml\n", 1)[1].split("\n```", 1)[0]
    assert block == text, "docs/spec.md is stale: regenerate it from `lexibench spec --suite smoke`"


def test_the_cli_prints_the_spec_as_json():
    import json
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "lexibench", "spec", "--suite", "smoke", "--sim-option", "image_size=64",
                        "--json"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["observation"]["cameras"]["per_camera"]["rgb"]["shape"] == [64, 64, 3]


def test_a_real_observation_matches_the_spec(spec):
    from lexibench.suite import resolve_suite
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    sim = ManiSkillSimulator(image_size=[64, 48], cameras=("front", "wrist"))
    try:
        task = resolve_suite("smoke").tasks[0]
        obs = sim.reset(task, 7, task.instruction)
        sim_spec = sim.spec()
    finally:
        sim.close()
    assert isinstance(obs, Observation)
    per_camera = sim_spec["observation"]["cameras"]["per_camera"]
    assert sorted(obs.cameras) == sorted(sim_spec["observation"]["cameras"]["names"])
    for images in obs.cameras.values():
        for key, field in per_camera.items():
            assert list(images[key].shape) == field["shape"] and images[key].dtype == np.dtype(field["dtype"]), key
    pc = obs.point_cloud
    lo, hi = sim_spec["execution"]["workspace_bounds"]["low"], sim_spec["execution"]["workspace_bounds"]["high"]
    assert pc.dtype == np.float32 and pc.shape[1] == 6 and len(pc) > 0
    assert np.all(pc[:, :3] >= np.array(lo) - 1e-4) and np.all(pc[:, :3] <= np.array(hi) + 1e-4)
    assert pc[:, 3:].min() >= 0.0 and pc[:, 3:].max() <= 1.0
    for key, field in sim_spec["observation"]["proprio"].items():
        value = obs.proprio[key]
        if "shape" in field:
            assert list(np.shape(value)) == field["shape"] and np.asarray(value).dtype == np.dtype(field["dtype"]), key
        else:
            assert isinstance(value, {"bool": bool, "int": int}[field["dtype"]]), key
    assert set(obs.proprio) == set(sim_spec["observation"]["proprio"])

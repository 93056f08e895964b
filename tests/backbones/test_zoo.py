"""The model zoo: card schema, lookup order, the zoo commands."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
import yaml

from lexibench import zoo
from lexibench.errors import LexibenchError


def _stint(name="bridgevla-seen", backbone="bridgevla", start=0, end=100, finished=False):
    return zoo.record_training_stint(
        name, kind="policy", backbone=backbone, suite="seen",
        data={"suite": "seen", "tasks": ["a", "b"], "demos_per_task": 20,
              "regenerate": "lexibench demos collect --suite seen --per-task 20 --workers 2 --out DEMOS"},
        schedule={"steps_planned": 1000, "steps_done": end, "batch_size": 16},
        stint={"start_step": start, "end_step": end, "wall_s": 12.5, "device": "cpu", "threads": 1,
               "command": "lexibench train policy --backbone bridgevla --zoo bridgevla-seen --steps 1000"},
        finished=finished)


def test_stints_accumulate_in_a_valid_card():
    _stint(end=100)
    card = _stint(start=100, end=250)
    assert [(s["start_step"], s["end_step"]) for s in card["training"]["stints"]] == [(0, 100), (100, 250)]
    assert card["training"]["schedule"]["steps_done"] == 250 and card["status"] == "training"
    assert "CPU cores" in card["training"]["stints"][0]["machine"]
    assert zoo.load_card("bridgevla-seen") == card
    assert zoo.find("policy", backbone="bridgevla", suite="seen")[1]["name"] == "bridgevla-seen"
    assert zoo.find("policy", backbone="bridgevla", suite="unseen") is None
    assert zoo.find("policy", backbone="bridgevla", suite="seen", subtask_codes=True) is None
    assert "250/1,000 steps" in zoo.summary(card) and "not evaluated" in zoo.summary(card)


def test_of_several_entries_the_best_measured_on_its_suite_is_found():
    for name in ("bridgevla-seen", "bridgevla-seen-100", "bridgevla-seen-b"):
        _stint(name)
    assert zoo.find("policy", backbone="bridgevla", suite="seen")[1]["name"] == "bridgevla-seen"  # none measured

    def measured(name, seen, unseen):
        zoo.record_evaluation(name, {"step": 100, "command": "lexibench run ...", "date": "2026-12-25",
                                     "plan": {"suite": "seen+unseen", "seeds": [0], "episodes": 5, "tasks": 2},
                                     "groups": {"seen": {"mean": seen, "std": None},
                                                "unseen": {"mean": unseen, "std": None}}, "tasks": {}})

    measured("bridgevla-seen", 46.7, 33.3)
    measured("bridgevla-seen-100", 52.0, 20.0)  # better on its suite, worse elsewhere
    assert zoo.find("policy", backbone="bridgevla", suite="seen")[1]["name"] == "bridgevla-seen-100"
    measured("bridgevla-seen-b", 52.0, 40.0)  # a tie goes to the first name
    assert zoo.find("policy", backbone="bridgevla", suite="seen")[1]["name"] == "bridgevla-seen-100"


@pytest.mark.parametrize("damage,match", [
    (lambda c: c.pop("training"), "training"),
    (lambda c: c.update(status="done"), "status"),
    (lambda c: c["training"]["stints"][0].update(end_step=-1), "stints/0/end_step"),
    (lambda c: c.update(name="Other Name"), "name"),
])
def test_invalid_cards_are_one_line_errors(damage, match):
    _stint()
    path = zoo.entry_dir("bridgevla-seen") / zoo.CARD
    card = yaml.safe_load(path.read_text())
    damage(card)
    path.write_text(yaml.safe_dump(card))
    with pytest.raises(LexibenchError, match=match) as exc:
        zoo.load_card("bridgevla-seen")
    assert "\n" not in str(exc.value)
    assert zoo.find("policy", backbone="bridgevla") is None  # a damaged entry is never loaded


def test_bad_entry_names():
    for bad in ("../x", "A", "", "a/b"):
        with pytest.raises(LexibenchError, match="zoo entry name"):
            zoo.entry_dir(bad)


def test_checkpoint_resolution_order(tmp_path, monkeypatch, tiny_rvt_config, synthetic, lang_table):
    from lexibench_plugins.backbones.policy import resolve_checkpoint
    from lexibench_plugins.backbones.training import TrainOptions, train

    monkeypatch.setenv("LEXIBENCH_ARTIFACTS", str(tmp_path / "art"))
    quiet = dict(lang=lang_table, progress=False, log=lambda s: None)
    with pytest.raises(LexibenchError, match="no zoo entry"):
        resolve_checkpoint("rvt", None, "seen")
    entry = zoo.entry_dir("rvt-seen")
    train("rvt", synthetic, tiny_rvt_config, entry, TrainOptions(steps=1, batch_size=4, save_every=0), **quiet)
    _stint("rvt-seen", "rvt", end=1)
    assert resolve_checkpoint("rvt", None, "seen") == (entry, "zoo")
    assert resolve_checkpoint("rvt", "zoo:rvt-seen", "seen") == (entry, "zoo")
    own = tmp_path / "art" / "policies" / "rvt" / "seen-abc"
    train("rvt", synthetic, tiny_rvt_config, own, TrainOptions(steps=1, batch_size=4, save_every=0), **quiet)
    assert resolve_checkpoint("rvt", None, "seen") == (own, "trained")
    assert resolve_checkpoint("rvt", str(tmp_path / "x"), "seen") == (tmp_path / "x", "explicit")
    with pytest.raises(LexibenchError, match="no zoo entry 'nope'"):
        resolve_checkpoint("rvt", "zoo:nope", "seen")


def test_a_run_of_a_suite_the_user_trained_on_uses_that_training(tmp_path, monkeypatch, tiny_rvt_config, synthetic,
                                                                  lang_table):
    """`train policy --suite smoke` then `run --suite smoke`: the run picks the smoke training, naming it."""
    from lexibench.protocol import ArmConfig
    from lexibench.suite import resolve_suite
    from lexibench_plugins.backbones.plugin import prepare_arms
    from lexibench_plugins.backbones.training import TrainOptions, train

    monkeypatch.setenv("LEXIBENCH_ARTIFACTS", str(tmp_path / "art"))
    own = tmp_path / "art" / "policies" / "rvt" / "smoke-abc"
    train("rvt", synthetic, tiny_rvt_config, own, TrainOptions(steps=1, batch_size=4, save_every=0),
          lang=lang_table, progress=False, log=lambda s: None)
    lines: list[str] = []
    arm = ArmConfig(name="rvt", backbone="rvt")
    prepare_arms([arm], resolve_suite("smoke"), None, lines.append)
    assert arm.backbone_options["suite"] == "smoke" and "trained with --suite smoke" in lines[0]
    # a seen-suite run keeps looking for a seen training (and finds none here)
    other = ArmConfig(name="rvt", backbone="rvt")
    prepare_arms([other], resolve_suite("seen"), None, lines.append)
    assert "suite" not in other.backbone_options


def _cli(*args, env=None):
    return subprocess.run([sys.executable, "-m", "lexibench", *args], capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, timeout=120)


def test_zoo_commands():
    empty = _cli("zoo", "list")
    assert empty.returncode == 0 and "no zoo entries" in empty.stdout
    _stint()
    listed = _cli("zoo", "list")
    assert listed.returncode == 0, listed.stderr
    assert "bridgevla-seen" in listed.stdout and "100/1,000" in listed.stdout
    shown = _cli("zoo", "show", "bridgevla-seen")
    assert shown.returncode == 0 and yaml.safe_load(shown.stdout)["name"] == "bridgevla-seen"
    missing = _cli("zoo", "show", "nope")
    assert missing.returncode == 2 and missing.stderr.count("\n") == 1 and "no zoo entry" in missing.stderr
    assert _cli("zoo", "validate").returncode == 0
    (zoo.entry_dir("bridgevla-seen") / zoo.CARD).write_text("format: [")
    bad = _cli("zoo", "validate")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "invalid YAML in the zoo card" in bad.stderr


def test_zoo_record_writes_the_measured_evaluation(td_env, tmp_path):
    from ..helpers import lexibench, write_suite

    write_suite(tmp_path / "suites", episodes=2, seeds=(0, 1))
    runs = []
    for name, tasks in (("a", "reach"), ("b", "grasp")):  # e.g. a seen and an unseen run of one arm
        out = tmp_path / name
        r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--backbone-option",
                      "checkpoint=zoo:oracle-seen", "--tasks", tasks, "--out", str(out), "--quiet", env=td_env)
        assert r.returncode == 0, r.stderr
        runs.append(str(out))
    _stint("oracle-seen", "oracle", end=100)
    _stint(end=100)
    wrong = lexibench("zoo", "record", "bridgevla-seen", *runs, env=td_env)  # runs of another entry
    assert wrong.returncode == 2 and "evaluated backbone 'oracle'" in wrong.stderr
    r = lexibench("zoo", "record", "oracle-seen", *runs, "--note", "first", env=td_env)
    assert r.returncode == 0, r.stderr
    card = zoo.load_card("oracle-seen")
    ev = card["evaluation"]
    assert ev["step"] == 100 and ev["plan"] == {"suite": "tiny", "seeds": [0, 1], "episodes": 2, "tasks": 2}
    assert set(ev["groups"]) == {"seen", "unseen", "overall"} and set(ev["tasks"]) == {"reach", "grasp"}
    assert ev["command"].startswith("lexibench run --suite tiny --backbone oracle")
    assert card["history"][-1]["note"] == "first" and "seen" in card["history"][-1]["evaluation"]
    own = tmp_path / "own"  # a run that named no checkpoint loaded one of its own, not the entry
    assert lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--tasks", "reach", "--out", str(own),
                     "--quiet", env=td_env).returncode == 0
    r = lexibench("zoo", "record", "oracle-seen", str(own), env=td_env)
    assert r.returncode == 2 and "did not evaluate entry 'oracle-seen'" in r.stderr
    incomplete = tmp_path / "c"
    (incomplete).mkdir()
    r = lexibench("zoo", "record", "oracle-seen", str(incomplete), env=td_env)
    assert r.returncode == 2 and r.stderr.count("\n") == 1


def test_a_training_stint_is_recorded_with_a_portable_command(tmp_path, monkeypatch, tiny_rvt_config, synthetic,
                                                              lang_table):
    import sys
    import types

    from lexibench.suite import resolve_suite
    from lexibench_plugins.backbones.commands import _record_stint
    from lexibench_plugins.backbones.training import TrainOptions, train

    out = zoo.entry_dir("rvt-seen")
    meta = {"train": {"demos_per_task": {"a": 20, "b": 20}}}
    train("rvt", synthetic, tiny_rvt_config, out, TrainOptions(steps=3, batch_size=4, save_every=0),
          extra_meta=meta, lang=lang_table, progress=False, log=lambda s: None)
    monkeypatch.setattr(sys, "argv", [".venv/bin/lexibench", "train", "policy", "--backbone", "rvt", "--demos",
                                      str(tmp_path / "demos"), "--steps", "3", "--zoo", "rvt-seen",
                                      "--init-from", str(tmp_path / "base")])
    samples = types.SimpleNamespace(tasks=["a", "b"])
    _record_stint("rvt-seen", out, 0, 12.0, 1, "cpu", resolve_suite("seen"), samples, None, "abc123",
                  "0123456789abcdef")
    card = zoo.load_card("rvt-seen")
    stint = card["training"]["stints"][0]
    assert card["training"]["data"]["digest"] == stint["demos_digest"] == "0123456789abcdef"
    assert stint["commit"] == "abc123" and stint["end_step"] == 3 and card["status"] == "final"
    assert str(tmp_path) not in stint["command"] and "--demos DEMOS" in stint["command"]
    assert "--init-from PATH" in stint["command"]
    assert card["training"]["data"]["demos_per_task"] == 20 and card["training"]["schedule"]["steps_planned"] == 3


def test_a_stint_on_other_demos_than_the_entry_was_trained_on_is_announced(tmp_path, capsys):
    import numpy as np
    import yaml

    from lexibench_plugins.backbones.commands import _check_demos
    from lexibench_plugins.maniskill.demos import Demo, write_demos

    def demo(value: float) -> Demo:
        return Demo(task="a", sim_task="A-v1", env_seed=1, instruction="do a", variation=0, success=True,
                    state={"q": np.full((4, 2), value, np.float32)}, keyframe_ends=np.array([3]), phases=["reach"],
                    objects=["cube"], statuses=["reached"], actions={"position": np.zeros((1, 3))})

    files = [write_demos(tmp_path / "one" / "a.h5", [demo(0.0)])]
    d = zoo.entry_dir("rvt-seen")
    d.mkdir(parents=True)
    first = _check_demos("rvt-seen", files)  # no card yet: nothing to compare with
    card = {"format": zoo.CARD_FORMAT, "name": "rvt-seen", "kind": "policy", "backbone": "rvt", "suite": "seen",
            "description": "x", "status": "training",
            "training": {"command": "c", "data": {"suite": "seen", "tasks": ["a"], "demos_per_task": 1,
                                                  "regenerate": "r", "digest": first},
                         "schedule": {"steps_planned": 3, "steps_done": 0}, "stints": []},
            "evaluation": None, "history": []}
    (d / zoo.CARD).write_text(yaml.safe_dump(card))
    assert _check_demos("rvt-seen", files) == first and "warning" not in capsys.readouterr().err
    other = [write_demos(tmp_path / "two" / "a.h5", [demo(1.0)])]
    assert _check_demos("rvt-seen", other) != first
    assert f"not the ones zoo/rvt-seen was trained on ({first})" in capsys.readouterr().err


def test_a_final_entry_is_not_trained_further():
    from tests.test_bad_input_battery import invoke

    _stint(end=1000, finished=True)
    assert zoo.load_card("bridgevla-seen")["status"] == "final"
    code, text = invoke(["train", "policy", "--backbone", "bridgevla", "--zoo", "bridgevla-seen", "--steps", "2000"])
    assert code == 2 and "zoo/bridgevla-seen is final" in text and text.count("\n") == 1, text


def test_zoo_validate_checks_the_weights_too():
    _stint("rvt-seen", "rvt", end=1)
    entry = zoo.entry_dir("rvt-seen")
    assert zoo.check_weights(entry) == 0
    (entry / "model.safetensors").write_bytes(b"\x80\x04not safetensors")
    with pytest.raises(LexibenchError, match="not a readable safetensors file"):
        zoo.check_weights(entry)
    (entry / "model.safetensors").unlink()
    (entry / "optimizer.pt").write_bytes(b"\x80\x04.")
    r = _cli("zoo", "validate")
    assert r.returncode == 2 and "is a pickle" in r.stderr and r.stderr.count("\n") == 1

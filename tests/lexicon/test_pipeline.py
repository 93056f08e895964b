"""The LexiconVLA artifact pipeline: profiles, cache keys, resume, the two-arm `run --lexicon`
plan, the ablation arms, and bad input (plugins/lexicon/pipeline.py, profiles.py, the core hook)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from lexibench.errors import LexibenchError

from ..helpers import lexibench, write_suite

# --------------------------------------------------------------------------- a fake lexicon plugin
# A pass-through wrapper, a planner called "privileged" and a prepare_arms hook that fills a marker
# into every arm and hands back a plan: enough to drive the core's side of `run --lexicon --profile`
# and `ablate` on the test-double simulator, without torch or ManiSkill.
FAKE_PLUGIN = '''
from lexibench.errors import LexibenchError
from lexibench.hookspecs import hookimpl
from lexibench.interfaces import MonitorDecision, Planner, Wrapper

PROFILES = {"tiny": {"seeds": [0, 1], "episodes": 2}}


class PassThrough(Wrapper):
    def wrap(self, policy, planner, options):
        if "codebook_variant" in options:
            raise LexibenchError("codebook_variant reached the wrapper: prepare_arms must consume it")
        return policy


class Privileged(Planner):
    def __init__(self, error_rate=0.0):
        self.error_rate = error_rate

    def plan(self, instruction, observation, context):
        return []

    def monitor(self, observation, plan, active, context):
        return MonitorDecision("CONTINUE")


@hookimpl
def register_wrappers(register):
    register("lexiconvla", lambda **o: PassThrough())


@hookimpl
def register_planners(register):
    register("privileged", lambda **o: Privileged(**o))


@hookimpl
def register_ablation_variants(register):  # the real lexicon plugin's arm families
    from lexibench_plugins.lexicon.ablation_variants import register as register_lexicon_variants

    register_lexicon_variants(register)


@hookimpl
def prepare_arms(arms, suite, profile, progress):
    if profile is None:
        return None
    if profile not in PROFILES:
        raise LexibenchError(f"unknown profile {profile!r} (choose from tiny)")
    for a in arms:
        a.wrapper_options.pop("codebook_variant", None)
        a.backbone_options.setdefault("noise", 0.0)
    progress(f"[pipeline] prepared {len(arms)} arms for {suite.name}")
    return {"profile": profile, **PROFILES[profile]}
'''


@pytest.fixture
def fake_env(td_env, tmp_path):
    """The test double plus the fake lexicon plugin, through real entry points."""
    site = tmp_path / "fakesite"
    dist = site / "fakelex-0.0.1.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: fakelex\nVersion: 0.0.1\n")
    (dist / "entry_points.txt").write_text("[lexibench]\nfakelex = fakelex_plugin\n")
    (site / "fakelex_plugin.py").write_text(FAKE_PLUGIN)
    env = dict(td_env)
    env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")])
    env["LEXIBENCH_PLUGINS"] = "testdouble,fakelex"
    write_suite(tmp_path / "suites", episodes=3)
    return env


def _one_line(r, *fragments):
    assert r.returncode != 0, (r.stdout, r.stderr)
    err = r.stderr.strip()
    assert "Traceback" not in err
    assert err.count("\n") == 0 or err.startswith("Usage:"), err
    for f in fragments:
        assert f in err, (f, err)


# --------------------------------------------------------------------------- profiles
def test_profiles_resolve_and_paper_scale():
    from lexibench_plugins.lexicon.profiles import DEFAULT_PROFILE, PROFILES, resolve_profile

    assert set(PROFILES) == {"smoke", "quick", "paper"}
    assert resolve_profile(None).name == DEFAULT_PROFILE == "quick"
    assert resolve_profile("SMOKE").name == "smoke"
    paper = resolve_profile("paper")
    assert (paper.demos_per_task, paper.seeds, paper.episodes) == (100, (0, 1, 2), 25)
    assert paper.adapter_paper_size and paper.adapter_epochs == 100
    smoke = resolve_profile("smoke")
    assert smoke.demo_tasks == "suite" and smoke.train_demos_per_task <= smoke.demos_per_task
    for p in PROFILES.values():
        assert p.train_demos_per_task <= p.demos_per_task
        json.dumps(p.to_dict())  # cache keys need plain data
    with pytest.raises(LexibenchError, match="unknown profile 'huge'"):
        resolve_profile("huge")


# --------------------------------------------------------------------------- cache keys
def test_step_key_same_inputs_same_dir_changed_input_new_dir(tmp_path):
    from lexibench_plugins.lexicon.pipeline import Step, cache_key

    a = Step("dataset", {"demos": "abc", "per_task": 3}, tmp_path)
    b = Step("dataset", {"per_task": 3, "demos": "abc"}, tmp_path)
    c = Step("dataset", {"demos": "abc", "per_task": 4}, tmp_path)
    assert a.dir == b.dir and a.dir != c.dir
    assert a.dir.parent == tmp_path / "pipeline" / "dataset"
    assert cache_key("dataset", {"x": 1}) != cache_key("codebook", {"x": 1})


def _pipeline(tmp_path, profile="smoke", backbone="rvt", **changes):
    import dataclasses

    from lexibench.suite import resolve_suite
    from lexibench_plugins.lexicon.pipeline import Pipeline
    from lexibench_plugins.lexicon.profiles import resolve_profile

    prof = dataclasses.replace(resolve_profile(profile), **changes)
    return Pipeline(resolve_suite("smoke"), backbone, prof, root=tmp_path)


def test_pipeline_keys_chain_downstream(tmp_path):
    p = _pipeline(tmp_path)
    more = _pipeline(tmp_path, demos_per_task=4)
    longer = _pipeline(tmp_path, vqaa_steps=31)
    # more demos re-key every step after them
    for name in ("demos_step", "dataset_step"):
        assert getattr(p, name)().dir != getattr(more, name)().dir
    assert p.codebook_step("default").dir != more.codebook_step("default").dir
    assert p.policy_step("base").dir != more.policy_step("base").dir
    # a VQAA change re-keys the codebook, its adapter and the code-conditioned policy, not the base policy
    assert p.codebook_step("default").dir != longer.codebook_step("default").dir
    assert p.adapter_step("default").dir != longer.adapter_step("default").dir
    assert p.policy_step("codes", "default").dir != longer.policy_step("codes", "default").dir
    assert p.policy_step("base").dir == longer.policy_step("base").dir
    assert p.policy_step("subtask").dir == longer.policy_step("subtask").dir
    # each variant and each policy kind is its own artifact; the same request is the same one
    dirs = {p.codebook_step(v).dir for v in ("default", "no-global", "no-detail", "no-v3a", "size-x2")}
    assert len(dirs) == 5
    kinds = {p.policy_step("base").dir, p.policy_step("subtask").dir, p.policy_step("codes", "default").dir,
             p.policy_step("codes", "no-v3a").dir}
    assert len(kinds) == 4
    assert _pipeline(tmp_path).policy_step("codes", "no-v3a").dir == p.policy_step("codes", "no-v3a").dir


def test_policies_train_on_seen_tasks_only_with_one_budget(tmp_path):
    p = _pipeline(tmp_path)
    assert p.seen_tasks() == ["pick_cube", "stack_cube"]  # push_cube is unseen
    base, codes = p.policy_step("base").inputs, p.policy_step("codes", "default").inputs
    same = ("demos", "tasks", "per_task", "steps", "batch_size", "seed", "config")
    assert {k: base[k] for k in same} == {k: codes[k] for k in same}
    with pytest.raises(LexibenchError, match="unknown policy kind"):
        p.policy_step("mystery")
    # the unseen suite has no seen task: its policies train on the protocol's seen suite, never on unseen tasks
    from lexibench.suite import resolve_suite

    p.suite = resolve_suite("unseen")
    unseen = {t.name for t in p.suite.tasks}
    assert p.seen_tasks() == [t.name for t in resolve_suite("seen").tasks] and not unseen & set(p.seen_tasks())


# --------------------------------------------------------------------------- resume
def test_resume_marker_missing_reruns_present_skips(tmp_path):
    from lexibench_plugins.lexicon.pipeline import MARKER, Step, run_step

    step = Step("demos", {"k": 1}, tmp_path)
    calls, lines = [], []

    def interrupted(out: Path):
        calls.append("first")
        (out / "part-1").write_text("x")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_step(step, interrupted, lines.append)
    assert not (step.dir / MARKER).exists() and not step.done()

    def finishing(out: Path):
        calls.append("resumed" if (out / "part-1").exists() else "fresh")
        return {"parts": 2}

    info = run_step(step, finishing, lines.append)
    assert calls == ["first", "resumed"] and info["parts"] == 2 and step.done()
    assert any("resuming" in line for line in lines)

    def never(out: Path):
        raise AssertionError("a finished step must not run again")

    assert run_step(step, never, lines.append)["parts"] == 2
    assert "cached" in lines[-1]
    (step.dir / MARKER).write_text("{corrupt")  # a torn marker counts as missing
    assert not step.done()


# --------------------------------------------------------------------------- arms
def test_ablation_arms_table2():
    from lexibench.ablation import load_ablation
    from lexibench_plugins.lexicon.pipeline import arm_needs

    arms = load_ablation("table2", "bridgevla").arms
    names = [a.name for a in arms]
    assert names == ["base backbone", "LexiconVLA (full)", "w/o planner", "w/o codebooks", "w/o global codebook",
                     "w/o detail codebook", "w/o V3A"]
    assert all(a.backbone == "bridgevla" for a in arms)
    needs = {a.name: (arm_needs(a).policy, arm_needs(a).variant) for a in arms}
    assert needs == {
        "base backbone": ("base", None), "LexiconVLA (full)": ("codes", "default"),
        "w/o planner": ("codes", "default"), "w/o codebooks": ("subtask", None),
        "w/o global codebook": ("codes", "no-global"), "w/o detail codebook": ("codes", "no-detail"),
        "w/o V3A": ("codes", "no-v3a")}
    by = {a.name: a for a in arms}
    assert by["w/o planner"].wrapper_options == {"no_planner": True}
    assert by["w/o codebooks"].wrapper_options == {"no_codebooks": True}


def test_extra_ablation_arms_and_rate_range():
    from lexibench.ablation import ablation_variants, add_variant_arms
    from lexibench.evaluate import lexicon_run_arms
    from lexibench.protocol import ArmConfig
    from lexibench_plugins.lexicon.ablation_variants import monitor_error_arms
    from lexibench_plugins.lexicon.pipeline import arm_needs

    variants = ablation_variants()
    assert {v.name: v.plugin for v in variants} == {"codebook_sizes": "lexicon", "monitor_errors": "lexicon"}
    full = ArmConfig(name="LexiconVLA (rvt)", backbone="rvt", wrapper="lexiconvla")
    arms = add_variant_arms([full], variants, {"codebook_sizes": True, "monitor_errors": (0.0, 0.1)})[1:]
    assert [a.name for a in arms] == ["codebook x0.25", "codebook x0.5", "codebook x2", "monitor error 0",
                                      "monitor error 0.1"]
    assert [arm_needs(a).variant for a in arms[:3]] == ["size-x0.25", "size-x0.5", "size-x2"]
    assert arms[4].planner == "privileged" and arms[4].planner_options == {"error_rate": 0.1}
    with pytest.raises(LexibenchError, match=r"\[0, 1\]"):
        monitor_error_arms([full], (1.5,))
    with pytest.raises(LexibenchError, match="--codebook-sizes varies the ablation's LexiconVLA arm"):
        add_variant_arms([ArmConfig(name="rvt", backbone="rvt")], variants, {"codebook_sizes": True})
    base, lex = lexicon_run_arms("rvt", None, "lexiconvla", {"threads": 1})
    assert (base.wrapped, lex.wrapped, base.name, lex.name) == (False, True, "rvt", "LexiconVLA (rvt)")
    assert base.backbone_options is not lex.backbone_options  # prepare_arms fills each arm's own checkpoint


def test_prepare_arms_fills_checkpoints_per_arm(tmp_path, monkeypatch):
    from lexibench.ablation import load_ablation
    from lexibench.suite import resolve_suite
    from lexibench_plugins.lexicon import pipeline

    built = []
    monkeypatch.setattr(pipeline, "trainable_backbones", lambda: {"rvt"})
    monkeypatch.setattr(pipeline.Pipeline, "policy",
                        lambda self, kind, variant=None: built.append(("policy", kind, variant)) or f"P/{kind}/{variant}")
    monkeypatch.setattr(pipeline.Pipeline, "adapter", lambda self, v="default": built.append(("adapter", v)) or f"A/{v}")
    monkeypatch.setattr(pipeline.Pipeline, "codebook", lambda self, v="default": f"C/{v}")
    arms = load_ablation("table2", "rvt").arms
    plan = pipeline.prepare_arms(arms, resolve_suite("smoke"), "smoke", lambda s: None, root=tmp_path)
    assert plan == {"profile": "smoke", "seeds": [0], "episodes": 2}
    by = {a.name: a for a in arms}
    assert by["base backbone"].backbone_options == {"checkpoint": "P/base/None"}
    assert by["w/o codebooks"].backbone_options == {"checkpoint": "P/subtask/None"}
    assert "adapter" not in by["w/o codebooks"].wrapper_options
    assert by["w/o V3A"].wrapper_options == {"adapter": "A/no-v3a", "lexicon": "C/no-v3a"}
    assert by["w/o V3A"].backbone_options == {"checkpoint": "P/codes/no-v3a"}
    assert by["w/o global codebook"].wrapper_options["no_global"] is True
    assert all("codebook_variant" not in a.wrapper_options for a in arms)

    # an arm that names its checkpoint and adapter is left as it is; an untrainable backbone is
    # skipped where it needs no codes or has an adapter, and a clear error where it needs codes
    from lexibench.protocol import ArmConfig

    mine = ArmConfig("mine", "rvt", {"checkpoint": "X"}, wrapper="lexiconvla",
                     wrapper_options={"adapter": "Y"})
    oracle = ArmConfig("oracle", "oracle", wrapper="lexiconvla",
                       wrapper_options={"codebook_variant": "no-v3a", "adapter": "Y"})
    subtask_only = ArmConfig("w/o codebooks", "oracle", wrapper="lexiconvla",
                             wrapper_options={"no_codebooks": True})
    built.clear()
    assert pipeline.prepare_arms([mine, oracle, subtask_only], resolve_suite("smoke"), None, lambda s: None,
                                 root=tmp_path) is None
    assert built == [] and mine.backbone_options == {"checkpoint": "X"} and oracle.backbone_options == {}
    assert oracle.wrapper_options == {"adapter": "Y"}
    random_arm = ArmConfig("LexiconVLA (random)", "random", wrapper="lexiconvla")
    with pytest.raises(LexibenchError, match="backbone 'random' is not a trainable keyframe model.*"
                                             "register_keyframe_models.*adapter=DIR"):
        pipeline.prepare_arms([random_arm], resolve_suite("smoke"), "smoke", lambda s: None, root=tmp_path)
    assert built == []
    with pytest.raises(LexibenchError, match="unknown profile"):
        pipeline.prepare_arms([mine], resolve_suite("smoke"), "nope", lambda s: None, root=tmp_path)

    # `run --lexicon` with no --profile (the headline command on a fresh clone): the base arm is
    # the pipeline's base policy too, trained beside the lexicon arm, never a checkpoint lookup
    from lexibench.evaluate import lexicon_run_arms

    built.clear()
    base, lex = lexicon_run_arms("rvt", None, "lexiconvla", {})
    plan = pipeline.prepare_arms([base, lex], resolve_suite("smoke"), None, lambda s: None, root=tmp_path)
    assert plan == {"profile": "quick", "seeds": [0], "episodes": 5}
    assert base.backbone_options == {"checkpoint": "P/base/None"}
    assert lex.backbone_options == {"checkpoint": "P/codes/default"}
    assert ("policy", "base", None) in built and ("adapter", "default") in built
    # a base-only run without --profile is not prepared (its default checkpoint lookup stands)
    alone = ArmConfig("rvt", "rvt")
    assert pipeline.prepare_arms([alone], resolve_suite("smoke"), None, lambda s: None, root=tmp_path) is None
    assert alone.backbone_options == {}


# --------------------------------------------------------------------------- the command line
def test_run_lexicon_evaluates_two_arms_on_one_plan(fake_env, tmp_path):
    out = tmp_path / "run"
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--lexicon", "--profile", "tiny",
                  "--out", str(out), env=fake_env)
    assert r.returncode == 0, r.stderr
    assert "[pipeline] prepared 2 arms for tiny" in r.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert [a["name"] for a in manifest["config"]["arms"]] == ["oracle", "LexiconVLA (oracle)"]
    assert manifest["config"]["seeds"] == [0, 1] and manifest["config"]["episodes"] == 2  # the profile's plan
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    per_arm = {}
    for rec in records:
        per_arm.setdefault(rec["arm"], {})[rec["key"]] = rec["env_seed"]
    assert per_arm["oracle"] == per_arm["LexiconVLA (oracle)"] and len(per_arm["oracle"]) == 2 * 2 * 2
    assert "gain vs oracle" in r.stdout and "p=" in r.stdout


def test_ablate_runs_table2_arms_and_writes_plots(fake_env, tmp_path):
    out = tmp_path / "abl"
    r = lexibench("ablate", "--suite", "tiny", "--backbone", "oracle", "--profile", "tiny", "--codebook-sizes",
                  "--monitor-errors", "0,0.2", "--episodes", "1", "--seeds", "0", "--out", str(out), env=fake_env,
                  timeout=240)
    assert r.returncode == 0, r.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    names = [a["name"] for a in manifest["config"]["arms"]]
    assert names[:7] == ["base backbone", "LexiconVLA (full)", "w/o planner", "w/o codebooks",
                         "w/o global codebook", "w/o detail codebook", "w/o V3A"]
    assert names[7:] == ["codebook x0.25", "codebook x0.5", "codebook x2", "monitor error 0", "monitor error 0.2"]
    assert r.stdout.count("gain vs base backbone") == len(names) - 1
    for png in ("codebook_sizes.png", "monitor_quality.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("args, fragments", [
    (["run", "--suite", "tiny", "--backbone", "oracle", "--lexicon", "--profile", "huge"], ["unknown profile 'huge'"]),
    (["ablate", "--suite", "tiny", "--backbone", "oracle", "--monitor-errors", "0,1.5"], ["--monitor-errors"]),
    (["ablate", "--suite", "tiny", "--backbone", "oracle", "--monitor-errors", "a"], ["--monitor-errors"]),
])
def test_bad_input_one_line(fake_env, args, fragments):
    _one_line(lexibench(*args, env=fake_env), *fragments)


def test_profile_without_a_preparing_plugin_is_one_line(td_env, tmp_path):
    write_suite(tmp_path / "suites", episodes=1)
    _one_line(lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--profile", "smoke", env=td_env),
              "no installed plugin prepares arms")


# --------------------------------------------------------------------------- the real builders, end to end
@pytest.mark.slow
@pytest.mark.timeout(2400)
def test_smoke_profile_builds_every_artifact_and_evaluates_both_arms(tmp_path):
    """`run --lexicon --profile smoke` on a fresh artifacts directory: the real demos, dataset,
    VQAA codebooks, adapter and both policies are built, then base and LexiconVLA are evaluated
    on the same episodes; a second run reuses every artifact."""
    from lexibench_plugins.lexicon.pipeline import MARKER

    env = dict(os.environ, LEXIBENCH_ARTIFACTS=str(tmp_path / "artifacts"), LEXIBENCH_RESULTS=str(tmp_path / "results"))
    env.pop("LEXIBENCH_PLUGINS", None)
    env.pop("LEXIBENCH_DEMOS", None)
    args = ("run", "--suite", "smoke", "--tasks", "pick_cube", "--backbone", "rvt", "--lexicon", "--profile", "smoke",
            "--episodes", "1", "--json")
    r = lexibench(*args, "--out", str(tmp_path / "run1"), env=env, timeout=1500)
    assert r.returncode == 0, r.stderr[-2000:]
    summary = json.loads(r.stdout)
    assert summary["completed"] == 2  # one episode per arm
    manifest = json.loads((tmp_path / "run1" / "manifest.json").read_text())
    arms = {a["name"]: a for a in manifest["config"]["arms"]}
    assert len(arms) == 2
    lex = next(a for a in arms.values() if a["wrapper"])
    base = next(a for a in arms.values() if not a["wrapper"])
    for path in (lex["backbone_options"]["checkpoint"], base["backbone_options"]["checkpoint"],
                 lex["wrapper_options"]["adapter"], lex["wrapper_options"]["lexicon"]):
        assert Path(path).is_dir() and str(tmp_path / "artifacts") in path
    assert lex["backbone_options"]["checkpoint"] != base["backbone_options"]["checkpoint"]
    steps = tmp_path / "artifacts" / "pipeline"
    for kind in ("demos", "dataset", "codebook", "adapter", "policy"):
        assert list(steps.glob(f"{kind}/*/{MARKER}")), kind
    assert len(list(steps.glob(f"policy/*/{MARKER}"))) == 2  # base and code-conditioned
    # everything is cached: the second run builds nothing (no new step, no marker rewritten)
    markers = {p: p.stat().st_mtime_ns for p in steps.glob(f"*/*/{MARKER}")}
    r = lexibench(*args, "--out", str(tmp_path / "run2"), env=env, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    assert {p: p.stat().st_mtime_ns for p in steps.glob(f"*/*/{MARKER}")} == markers
    run2 = json.loads((tmp_path / "run2" / "manifest.json").read_text())["config"]["arms"]
    assert [a["backbone_options"] for a in run2] == [a["backbone_options"] for a in manifest["config"]["arms"]]

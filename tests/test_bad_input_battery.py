"""A battery of bad inputs across the whole command line.

Every case runs ``lexibench.cli.main`` in-process (the real entry point, with its error
handling) on the test double, and asserts what the project promises for bad input: a
non-zero exit (2: the input is at fault), exactly one non-empty line of output, no
traceback, and nothing created or changed on disk (no half-made run directory, existing
records untouched). Cases that would need ManiSkill or a trained model are left out.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from .helpers import write_suite

#: The test double plus the built-in plugins, so that plugin commands (train, demos,
#: dataset, analyze, probe) exist; nothing here builds a ManiSkill scene.
PLUGINS = "testdouble,maniskill,lexicon,backbones,planners"
OK = ["--backbone", "oracle"]


def invoke(args: list[str]) -> tuple[int, str]:
    """Run ``lexibench ARGS`` in-process through ``main``: (exit status, stdout + stderr)."""
    from lexibench.cli import main

    with CliRunner().isolation() as (_out, _err, combined):
        try:
            main(list(args))
            code = 0
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
    return code, combined.getvalue().decode("utf-8", "replace")


def snapshot(root: Path) -> dict[str, bytes | None]:
    """Every path under ``root`` with its bytes (None for a directory)."""
    return {str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes())
            for p in sorted(root.rglob("*")) if "__pycache__" not in p.parts}


@pytest.fixture
def env(td_env, tmp_path, monkeypatch):
    """The test double and the built-in plugins; a tiny suite; an empty working directory."""
    from lexibench.cli import cli

    monkeypatch.setenv("LEXIBENCH_PLUGINS", PLUGINS)
    # should a case ever get as far as the lexicon pipeline, it fails at once (artifacts under a
    # file) instead of collecting ManiSkill demos
    (tmp_path / "no-artifacts").write_text("")
    monkeypatch.setenv("LEXIBENCH_ARTIFACTS", str(tmp_path / "no-artifacts" / "artifacts"))
    monkeypatch.delenv("LEXIBENCH_DEBUG", raising=False)
    monkeypatch.delenv("LEXIBENCH_DEMOS", raising=False)
    # plugin commands are registered once per process: register them from this registry
    monkeypatch.setattr(cli, "_plugin_commands_loaded", False)
    write_suite(tmp_path / "suites", episodes=2, seeds=(0,))
    (tmp_path / "cwd").mkdir()
    monkeypatch.chdir(tmp_path / "cwd")
    return tmp_path


# --- what a case starts from -------------------------------------------------------------

def _run(tmp: Path, name: str = "run", *extra: str) -> Path:
    out = tmp / name
    code, text = invoke(["run", "--suite", "tiny", *OK, "--out", str(out), "--quiet", *extra])
    assert code == 0, text
    return out


def _file(tmp: Path, name: str, content: bytes | str) -> Path:
    p = tmp / name
    p.write_bytes(content if isinstance(content, bytes) else content.encode())
    return p


def _suite_file(tmp: Path, name: str, data) -> Path:
    return _file(tmp, f"{name}.yaml", yaml.safe_dump(data, sort_keys=False))


def _suite_with(**changes):
    base = {"name": "s", "simulator": "testdouble", "seeds": [0], "episodes": 1,
            "tasks": [{"name": "reach", "sim_task": "Reach-v0", "split": "seen", "instruction": "reach"}]}
    base.update(changes)
    return base


def _task_with(**changes):
    task = {"name": "reach", "sim_task": "Reach-v0", "split": "seen", "instruction": "reach"}
    task.update(changes)
    return _suite_with(tasks=[{k: v for k, v in task.items() if v is not None}])


def _damaged(tmp: Path, how: str) -> Path:
    run = _run(tmp)
    manifest, episodes = run / "manifest.json", run / "episodes.jsonl"
    if how == "no_manifest":
        manifest.unlink()
    elif how == "truncated_manifest":
        manifest.write_text(manifest.read_text()[:40])
    elif how == "manifest_not_object":
        manifest.write_text("[1, 2, 3]\n")
    elif how == "manifest_no_arms":
        data = json.loads(manifest.read_text())
        del data["config"]["arms"]
        manifest.write_text(json.dumps(data))
    elif how == "manifest_dir":
        manifest.unlink()
        manifest.mkdir()
    elif how == "garbage_lines":
        lines = episodes.read_text().splitlines()
        episodes.write_text("\n".join([lines[0], "{not json", "\x00\x01", *lines[1:]]) + "\n")
    elif how == "record_not_object":
        episodes.write_text("[1, 2]\n" + episodes.read_text())
    elif how == "record_missing_keys":
        episodes.write_text('{"arm": "oracle"}\n' + episodes.read_text())
    elif how == "duplicate_record":
        first = episodes.read_text().splitlines()[0]
        episodes.write_text(episodes.read_text() + first + "\n")
    elif how == "episodes_dir":
        episodes.unlink()
        episodes.mkdir()
    elif how == "episodes_not_utf8":
        episodes.write_bytes(b"\xff\xfe\xfa garbage\n" + episodes.read_bytes())
    elif how == "success_str":
        lines = episodes.read_text().splitlines()
        lines[0] = lines[0].replace('"success":true', '"success":"yes"').replace('"success":false', '"success":"no"')
        episodes.write_text("\n".join(lines) + "\n")
    elif how == "config_edited":  # the configuration changed under an unchanged digest
        data = json.loads(manifest.read_text())
        data["config"]["episodes"] = 1
        manifest.write_text(json.dumps(data))
    return run


def _zoo_card(tmp: Path, text: str) -> None:
    zoo = Path(os.environ["LEXIBENCH_ZOO"]) / "broken"
    zoo.mkdir(parents=True, exist_ok=True)
    (zoo / "card.yaml").write_text(text)


SETUPS = {
    "run": lambda t: {"run": _run(t)},
    "default_run": lambda t: _run_default(t),
    "not_utf8": lambda t: {"f": _file(t, "latin.yaml", b"name: caf\xe9\ntasks: []\n")},
    "empty": lambda t: {"f": _file(t, "empty.yaml", b"")},
    "whitespace": lambda t: {"f": _file(t, "blank.yaml", b"   \n\n")},
    "bad_yaml": lambda t: {"f": _file(t, "bad.yaml", "name: x\ntasks: [\n  - {name: a\n")},
    "tabs_yaml": lambda t: {"f": _file(t, "tabs.yaml", "name: x\n\ttasks: []\n")},
    "list_top": lambda t: {"f": _suite_file(t, "list", [1, 2, 3])},
    "scalar_top": lambda t: {"f": _file(t, "scalar.yaml", "just a string\n")},
    "dir_as_file": lambda t: {"f": _mkdir(t / "adir.yaml")},
    "episodes_str": lambda t: {"f": _suite_file(t, "s1", _suite_with(episodes="many"))},
    "episodes_zero": lambda t: {"f": _suite_file(t, "s2", _suite_with(episodes=0))},
    "episodes_bool": lambda t: {"f": _suite_file(t, "s3", _suite_with(episodes=True))},
    "seeds_str": lambda t: {"f": _suite_file(t, "s4", _suite_with(seeds="0,1"))},
    "seeds_negative": lambda t: {"f": _suite_file(t, "s5", _suite_with(seeds=[0, -1]))},
    "seeds_dup": lambda t: {"f": _suite_file(t, "s6", _suite_with(seeds=[1, 1]))},
    "seeds_float": lambda t: {"f": _suite_file(t, "s7", _suite_with(seeds=[0.5]))},
    "tasks_mapping": lambda t: {"f": _suite_file(t, "s8", _suite_with(tasks={"reach": "Reach-v0"}))},
    "tasks_empty": lambda t: {"f": _suite_file(t, "s9", _suite_with(tasks=[]))},
    "task_not_mapping": lambda t: {"f": _suite_file(t, "s10", _suite_with(tasks=["reach"]))},
    "task_no_sim_task": lambda t: {"f": _suite_file(t, "s11", _task_with(sim_task=None))},
    "task_bad_split": lambda t: {"f": _suite_file(t, "s12", _task_with(split="both"))},
    "task_keyframes_zero": lambda t: {"f": _suite_file(t, "s13", _task_with(max_keyframes=0))},
    "task_keyframes_str": lambda t: {"f": _suite_file(t, "s14", _task_with(max_keyframes="3"))},
    "task_variations_str": lambda t: {"f": _suite_file(t, "s15", _task_with(variations="touch it"))},
    "task_options_list": lambda t: {"f": _suite_file(t, "s16", _task_with(options=[1]))},
    "dup_tasks": lambda t: {"f": _suite_file(t, "s17", _suite_with(tasks=_suite_with()["tasks"] * 2))},
    "name_empty": lambda t: {"f": _suite_file(t, "s18", _suite_with(name="  "))},
    "name_missing": lambda t: {"f": _suite_file(t, "s19", {k: v for k, v in _suite_with().items() if k != "name"})},
    "sim_options_list": lambda t: {"f": _suite_file(t, "s20", _suite_with(simulator_options=["reach"]))},
    "unknown_sim": lambda t: {"f": _suite_file(t, "s21", _suite_with(simulator="nosuchsim"))},
    "unknown_sim_task": lambda t: {"f": _suite_file(t, "s22", _task_with(sim_task="Fly-v9"))},
    "sim_rejects_options": lambda t: {"f": _suite_file(t, "s23", _suite_with(simulator_options={"wings": 2}))},
    "abl_empty": lambda t: {"f": _file(t, "abl.yaml", b"")},
    "abl_not_utf8": lambda t: {"f": _file(t, "abl.yaml", b"name: \xff\xfe\n")},
    "abl_bad_yaml": lambda t: {"f": _file(t, "abl.yaml", "name: a\narms: [{name: x\n")},
    "abl_arms_int": lambda t: {"f": _file(t, "abl.yaml", "name: a\narms: 3\n")},
    "abl_arm_unknown_key": lambda t: {"f": _file(t, "abl.yaml", "name: a\narms: [{name: x, backbone: oracle, "
                                                             "colour: red}]\n")},
    "abl_arm_no_backbone": lambda t: {"f": _file(t, "abl.yaml", "name: a\narms: [{name: x}]\n")},
    "abl_arm_unknown_backbone": lambda t: {"f": _file(t, "abl.yaml", "name: a\narms: [{name: x, backbone: nope}]\n")},
    "abl_dup_arms": lambda t: {"f": _file(t, "abl.yaml", "name: a\nbackbone: oracle\narms: [{name: x}, {name: x}]\n")},
    "abl_options_list": lambda t: {"f": _file(t, "abl.yaml", "name: a\narms: [{name: x, backbone: oracle, "
                                                          "backbone_options: [1]}]\n")},
    "abl_ok": lambda t: {"f": _file(t, "abl.yaml", "name: a\narms: [{name: x, backbone: oracle}]\n")},
    "afile": lambda t: {"f": _file(t, "afile", "x")},
    "adir": lambda t: {"d": _mkdir(t / "adir")},
    "zoo_bad_yaml": lambda t: _zoo_card(t, "name: broken\nkind: [\n"),
    "zoo_list_card": lambda t: _zoo_card(t, "- 1\n- 2\n"),
    "zoo_incomplete": lambda t: _zoo_card(t, "name: broken\n"),
    **{f"damaged_{h}": (lambda h: lambda t: {"run": _damaged(t, h)})(h) for h in (
        "no_manifest", "truncated_manifest", "manifest_not_object", "manifest_no_arms", "manifest_dir",
        "garbage_lines", "record_not_object", "record_missing_keys", "duplicate_record", "episodes_dir",
        "episodes_not_utf8", "success_str", "config_edited")},
    "dup_key_suite": lambda t: {"f": _file(t, "dupkey.yaml", "name: s\nname: t\nsimulator: testdouble\nseeds: [0]\n"
                                                          "episodes: 1\ntasks: [{name: reach, sim_task: Reach-v0, "
                                                          "split: seen, instruction: reach}]\n")},
    "foreign_dir": lambda t: {"d": _foreign(t)},
}


def _foreign(tmp: Path) -> Path:
    d = tmp / "notarun"
    d.mkdir()
    (d / "episodes.jsonl").write_text('{"mine": 1}\n')
    return d


def _mkdir(p: Path) -> Path:
    p.mkdir()
    return p


def _run_default(tmp: Path) -> dict:
    code, text = invoke(["run", "--suite", "tiny", *OK, "--quiet"])
    assert code == 0, text
    return {}


RUN = ["run", "--suite", "tiny", *OK]
BAD_SUITE = ["run", *OK, "--suite", "{f}"]
VALIDATE = ["validate", "{f}"]

# (id, setup, args): every case is bad input, so each must exit 2
CASES = [
    # -- the group: misspelled commands and options
    ("top_unknown_option", None, ["--verbose"]),
    ("suites_misspelled_sub", None, ["suites", "shwo", "tiny"]),
    ("zoo_misspelled_sub", None, ["zoo", "lst"]),
    ("train_misspelled_sub", None, ["train", "codeboook"]),
    ("dataset_misspelled_sub", None, ["dataset", "biuld"]),
    ("demos_misspelled_sub", None, ["demos", "colect"]),
    ("analyze_misspelled_sub", None, ["analyze", "codebok", "x"]),
    ("plugins_unknown_option", None, ["plugins", "--xml"]),
    # -- run: flags out of range or malformed
    ("run_misspelled_option", None, [*RUN, "--episode", "2"]),
    ("run_episodes_zero", None, [*RUN, "--episodes", "0"]),
    ("run_episodes_word", None, [*RUN, "--episodes", "many"]),
    ("run_seeds_empty", None, [*RUN, "--seeds", ""]),
    ("run_seeds_negative", None, [*RUN, "--seeds", "-1"]),
    ("run_seeds_float", None, [*RUN, "--seeds", "0,1.5"]),
    ("run_seeds_gap_word", None, [*RUN, "--seeds", "0,,x"]),
    ("run_tasks_one_unknown", None, [*RUN, "--tasks", "reach,zzz"]),
    ("run_workers_negative", None, [*RUN, "--workers", "-3"]),
    ("run_workers_float", None, [*RUN, "--workers", "1.5"]),
    ("run_executor_unknown", None, [*RUN, "--executor", "dask"]),
    ("run_ray_cpus_zero", None, [*RUN, "--ray-num-cpus", "0"]),
    ("run_ray_gpus_negative", None, [*RUN, "--ray-num-gpus", "-1"]),
    ("run_timeout_negative", None, [*RUN, "--episode-timeout", "-5"]),
    ("run_timeout_word", None, [*RUN, "--episode-timeout", "soon"]),
    ("run_record_video_negative", None, [*RUN, "--record-video", "-1"]),
    ("run_profile_unknown", None, [*RUN, "--profile", "huge"]),
    ("run_timeout_nan", None, [*RUN, "--episode-timeout", "nan"]),
    ("run_ray_cpus_inf", None, [*RUN, "--ray-num-cpus", "inf"]),
    ("run_tasks_twice", None, [*RUN, "--tasks", "reach,reach"]),
    ("run_run_id_newline", None, [*RUN, "--run-id", "a\nb"]),
    ("run_out_empty", None, [*RUN, "--out", ""]),
    ("run_out_name_too_long", None, [*RUN, "--out", "{tmp}/" + "x" * 300]),
    ("run_into_foreign_dir", "foreign_dir", [*RUN, "--out", "{d}"]),
    ("run_resume_config_edited", "damaged_config_edited", [*RUN, "--out", "{run}", "--resume", "--quiet"]),
    ("validate_duplicate_key", "dup_key_suite", ["validate", "{f}"]),
    ("table_record_success_str", "damaged_success_str", ["table", "{run}"]),
    ("table_reference_unknown", "run", ["table", "{run}", "--reference", "nosuch"]),
    ("probe_tasks_empty", None, ["probe", "--backbone", "oracle", "--suite", "tiny", "--tasks", ","]),
    ("train_codebook_lr_negative", None, ["train", "codebook", "--synthetic", "--steps", "2", "--set", "lr=-1",
                                          "--out", "{tmp}/cb", "--quiet"]),
    ("run_missing_suite", None, ["run", *OK]),
    ("run_option_without_value", None, [*RUN, "--seeds"]),
    # -- run: plugin names and their options
    ("run_backbone_option_no_equals", None, [*RUN, "--backbone-option", "noise"]),
    ("run_backbone_option_bad_yaml", None, [*RUN, "--backbone-option", "noise=[1,"]),
    ("run_backbone_option_empty_key", None, [*RUN, "--backbone-option", "=3"]),
    ("run_backbone_option_unknown", None, [*RUN, "--backbone-option", "nosie=0.1"]),
    ("run_backbone_option_wrong_type", None, [*RUN, "--backbone-option", "noise=loud"]),
    ("run_sim_option_wrong_type", None, [*RUN, "--sim-option", "noisy=3"]),
    # lazy factories (torch imported only when built) show the real factory's signature
    ("run_trained_backbone_option_unknown", None, ["run", "--suite", "tiny", "--backbone", "bridgevla",
                                                   "--backbone-option", "chekpoint=zoo:bridgevla-seen"]),
    ("run_trained_backbone_option_wrong_type", None, ["run", "--suite", "tiny", "--backbone", "bridgevla",
                                                      "--backbone-option", "threads=many"]),
    ("run_lexicon_planner_option_wrong_type", None, ["run", "--suite", "tiny", "--backbone", "rvt", "--lexicon",
                                                     "--planner", "privileged", "--planner-option",
                                                     "error_rate=high"]),
    ("run_sim_option_no_equals", None, [*RUN, "--sim-option", "reach"]),
    ("run_sim_option_bad_yaml", None, [*RUN, "--sim-option", "reach={{a"]),
    ("run_sim_option_unknown", None, [*RUN, "--sim-option", "warp=3"]),
    ("run_wrapper_option_no_equals", None, [*RUN, "--lexicon", "--wrapper-option", "adapter"]),
    ("run_wrapper_option_without_lexicon", None, [*RUN, "--wrapper-option", "adapter=x"]),
    ("run_planner_option_no_equals", None, [*RUN, "--lexicon", "--planner-option", "grasp_check"]),
    ("run_lexicon_untrainable_backbone", None, [*RUN, "--lexicon"]),
    # a trainable backbone: names and --out are checked before the lexicon pipeline builds anything
    ("run_lexicon_planner_unknown", None, ["run", "--suite", "tiny", "--backbone", "rvt", "--lexicon",
                                           "--planner", "nosuchplanner"]),
    ("run_lexicon_wrapper_unknown", None, ["run", "--suite", "tiny", "--backbone", "rvt", "--lexicon",
                                           "--wrapper", "nosuchwrapper"]),
    ("run_lexicon_out_under_file", "afile", ["run", "--suite", "tiny", "--backbone", "rvt", "--lexicon",
                                             "--out", "{f}/run"]),
    ("run_lexicon_out_and_run_id", None, ["run", "--suite", "tiny", "--backbone", "rvt", "--lexicon",
                                          "--out", "{tmp}/a", "--run-id", "b"]),
    ("run_backbone_misspelled", None, ["run", "--suite", "tiny", "--backbone", "oracel"]),
    # -- run: conflicting flags and run directories
    ("run_out_and_run_id", None, [*RUN, "--out", "{tmp}/a", "--run-id", "b"]),
    ("run_run_id_with_slash", None, [*RUN, "--run-id", "../escape"]),
    ("run_run_id_dot", None, [*RUN, "--run-id", "."]),
    ("run_run_id_empty", None, [*RUN, "--run-id", ""]),
    ("run_out_dev_null", None, [*RUN, "--out", "/dev/null/run"]),
    ("run_exists_without_resume", "default_run", [*RUN, "--quiet"]),
    ("run_other_config_in_out", "run", [*RUN, "--episodes", "1", "--out", "{run}"]),
    ("run_into_truncated_manifest", "damaged_truncated_manifest", [*RUN, "--out", "{run}", "--resume"]),
    ("run_into_manifest_dir", "damaged_manifest_dir", [*RUN, "--out", "{run}", "--resume"]),
    ("run_into_episodes_dir", "damaged_episodes_dir", [*RUN, "--out", "{run}", "--resume"]),
    ("run_into_record_missing_keys", "damaged_record_missing_keys", [*RUN, "--out", "{run}", "--resume"]),
    ("run_into_manifest_not_object", "damaged_manifest_not_object", [*RUN, "--out", "{run}", "--resume"]),
    # -- suite files, through run
    ("suite_nonexistent_path", None, [*BAD_SUITE[:-1], "/nonexistent/suite.yaml"]),
    ("suite_is_directory", "dir_as_file", BAD_SUITE),
    ("suite_not_utf8", "not_utf8", BAD_SUITE),
    ("suite_empty", "empty", BAD_SUITE),
    ("suite_whitespace_only", "whitespace", BAD_SUITE),
    ("suite_invalid_yaml", "bad_yaml", BAD_SUITE),
    ("suite_tab_indent", "tabs_yaml", BAD_SUITE),
    ("suite_top_level_list", "list_top", BAD_SUITE),
    ("suite_top_level_scalar", "scalar_top", BAD_SUITE),
    ("suite_episodes_string", "episodes_str", BAD_SUITE),
    ("suite_episodes_zero", "episodes_zero", BAD_SUITE),
    ("suite_episodes_bool", "episodes_bool", BAD_SUITE),
    ("suite_seeds_string", "seeds_str", BAD_SUITE),
    ("suite_seeds_negative", "seeds_negative", BAD_SUITE),
    ("suite_seeds_duplicate", "seeds_dup", BAD_SUITE),
    ("suite_seeds_float", "seeds_float", BAD_SUITE),
    ("suite_tasks_mapping", "tasks_mapping", BAD_SUITE),
    ("suite_tasks_empty", "tasks_empty", BAD_SUITE),
    ("suite_task_not_mapping", "task_not_mapping", BAD_SUITE),
    ("suite_task_no_sim_task", "task_no_sim_task", BAD_SUITE),
    ("suite_task_bad_split", "task_bad_split", BAD_SUITE),
    ("suite_task_keyframes_zero", "task_keyframes_zero", BAD_SUITE),
    ("suite_task_keyframes_string", "task_keyframes_str", BAD_SUITE),
    ("suite_task_variations_string", "task_variations_str", BAD_SUITE),
    ("suite_task_options_list", "task_options_list", BAD_SUITE),
    ("suite_duplicate_task_names", "dup_tasks", BAD_SUITE),
    ("suite_name_blank", "name_empty", BAD_SUITE),
    ("suite_name_missing", "name_missing", BAD_SUITE),
    ("suite_sim_options_list", "sim_options_list", BAD_SUITE),
    ("suite_unknown_simulator", "unknown_sim", BAD_SUITE),
    ("suite_unknown_sim_task", "unknown_sim_task", BAD_SUITE),
    ("suite_simulator_rejects_options", "sim_rejects_options", BAD_SUITE),
    # -- validate
    ("validate_nonexistent", None, ["validate", "/nonexistent/suite.yaml"]),
    ("validate_directory", "adir", ["validate", "{d}"]),
    ("validate_not_utf8", "not_utf8", VALIDATE),
    ("validate_empty", "empty", VALIDATE),
    ("validate_invalid_yaml", "bad_yaml", VALIDATE),
    ("validate_wrong_type", "episodes_str", VALIDATE),
    ("validate_unknown_sim_task", "unknown_sim_task", VALIDATE),
    ("validate_sim_rejects_options", "sim_rejects_options", VALIDATE),
    ("validate_missing_argument", None, ["validate"]),
    # -- ablate
    ("ablate_nonexistent_file", None, ["ablate", "--suite", "tiny", "--ablation", "/nonexistent/abl.yaml"]),
    ("ablate_empty_file", "abl_empty", ["ablate", "--suite", "tiny", "--ablation", "{f}"]),
    ("ablate_not_utf8", "abl_not_utf8", ["ablate", "--suite", "tiny", "--ablation", "{f}"]),
    ("ablate_invalid_yaml", "abl_bad_yaml", ["ablate", "--suite", "tiny", "--ablation", "{f}"]),
    ("ablate_arms_not_list", "abl_arms_int", ["ablate", "--suite", "tiny", "--ablation", "{f}"]),
    ("ablate_arm_unknown_key", "abl_arm_unknown_key", ["ablate", "--suite", "tiny", "--ablation", "{f}"]),
    ("ablate_arm_without_backbone", "abl_arm_no_backbone", ["ablate", "--suite", "tiny", "--ablation", "{f}"]),
    ("ablate_arm_unknown_backbone", "abl_arm_unknown_backbone", ["ablate", "--suite", "tiny", "--ablation", "{f}"]),
    ("ablate_duplicate_arms", "abl_dup_arms", ["ablate", "--suite", "tiny", "--ablation", "{f}"]),
    ("ablate_arm_options_list", "abl_options_list", ["ablate", "--suite", "tiny", "--ablation", "{f}"]),
    ("ablate_ablation_is_directory", "adir", ["ablate", "--suite", "tiny", "--ablation", "{d}"]),
    ("ablate_flag_given_a_value", "abl_ok", ["ablate", "--suite", "tiny", "--ablation", "{f}",
                                             "--codebook-sizes", "big"]),
    ("ablate_monitor_errors_bad", "abl_ok", ["ablate", "--suite", "tiny", "--ablation", "{f}",
                                             "--monitor-errors", "2,x"]),
    ("ablate_seeds_bad", "abl_ok", ["ablate", "--suite", "tiny", "--ablation", "{f}", "--seeds", "x"]),
    # -- table / export / report on missing or damaged run directories
    ("table_no_runs", None, ["table"]),
    ("table_baseline_unknown", "run", ["table", "{run}", "--baseline", "nosuchmethod"]),
    ("table_truncated_manifest", "damaged_truncated_manifest", ["table", "{run}"]),
    ("table_record_not_object", "damaged_record_not_object", ["table", "{run}"]),
    ("table_duplicate_record", "damaged_duplicate_record", ["table", "{run}"]),
    ("export_nonexistent_run", None, ["export", "/nonexistent/run"]),
    ("export_no_runs", None, ["export"]),
    ("export_format_unknown", "run", ["export", "{run}", "--format", "pdf"]),
    ("export_output_is_directory", "run", ["export", "{run}", "-o", "{tmp}"]),
    ("export_output_under_file", "run", ["export", "{run}", "-o", "{tmp}/run/manifest.json/x.md"]),
    ("export_baseline_unknown", "run", ["export", "{run}", "--baseline", "nosuchmethod"]),
    ("export_no_manifest", "damaged_no_manifest", ["export", "{run}"]),
    ("export_truncated_manifest", "damaged_truncated_manifest", ["export", "{run}"]),
    ("export_manifest_not_object", "damaged_manifest_not_object", ["export", "{run}"]),
    ("export_manifest_without_arms", "damaged_manifest_no_arms", ["export", "{run}"]),
    ("export_manifest_is_directory", "damaged_manifest_dir", ["export", "{run}"]),
    ("export_garbage_lines", "damaged_garbage_lines", ["export", "{run}"]),
    ("export_record_missing_keys", "damaged_record_missing_keys", ["export", "{run}"]),
    ("export_episodes_is_directory", "damaged_episodes_dir", ["export", "{run}"]),
    ("export_episodes_not_utf8", "damaged_episodes_not_utf8", ["export", "{run}"]),
    ("export_run_is_file", "afile", ["export", "{f}"]),
    ("report_nonexistent_run", None, ["report", "/nonexistent/run", "-o", "{tmp}/r.html"]),
    ("report_output_is_directory", "run", ["report", "{run}", "-o", "{tmp}"]),
    ("report_output_unwritable", "run", ["report", "{run}", "-o", "/nonexistent/dir/r.html"]),
    ("report_baseline_unknown", "run", ["report", "{run}", "-o", "{tmp}/r.html", "--baseline", "nosuchmethod"]),
    ("report_truncated_manifest", "damaged_truncated_manifest", ["report", "{run}", "-o", "{tmp}/r.html"]),
    ("report_garbage_lines", "damaged_garbage_lines", ["report", "{run}", "-o", "{tmp}/r.html"]),
    ("report_episodes_is_directory", "damaged_episodes_dir", ["report", "{run}", "-o", "{tmp}/r.html"]),
    # -- suites, spec, inspect, plugins
    ("suites_show_unknown", None, ["suites", "show", "nosuch"]),
    ("suites_show_invalid_file", "bad_yaml", ["suites", "show", "{f}"]),
    ("suites_show_image_size_small", None, ["suites", "show", "tiny", "--image-size", "8"]),
    ("suites_show_render_into_file", "afile", ["suites", "show", "tiny", "--render", "{f}"]),
    ("spec_unknown_suite", None, ["spec", "--suite", "nosuch"]),
    ("spec_sim_option_no_equals", None, ["spec", "--suite", "tiny", "--sim-option", "reach"]),
    ("spec_sim_option_unknown", None, ["spec", "--suite", "tiny", "--sim-option", "warp=1"]),
    ("inspect_unknown_task", None, ["inspect", "--suite", "tiny", "--task", "zzz"]),
    ("inspect_missing_task", None, ["inspect", "--suite", "tiny"]),
    ("inspect_seed_negative", None, ["inspect", "--suite", "tiny", "--task", "reach", "--seed", "-1"]),
    ("inspect_out_is_file", "afile", ["inspect", "--suite", "tiny", "--task", "reach", "--out", "{f}"]),
    # -- zoo
    ("zoo_show_unknown", None, ["zoo", "show", "nosuchentry"]),
    ("zoo_record_unknown_entry", "run", ["zoo", "record", "nosuchentry", "{run}"]),
    ("zoo_record_nonexistent_run", None, ["zoo", "record", "nosuchentry", "/nonexistent/run"]),
    ("zoo_record_step_negative", "run", ["zoo", "record", "nosuchentry", "{run}", "--step", "-1"]),
    ("zoo_validate_bad_yaml_card", "zoo_bad_yaml", ["zoo", "validate"]),
    ("zoo_list_card_not_mapping", "zoo_list_card", ["zoo", "list"]),
    ("zoo_show_incomplete_card", "zoo_incomplete", ["zoo", "show", "broken"]),
    # -- probe
    ("probe_unknown_backbone", None, ["probe", "--suite", "tiny", "--tasks", "reach", "--backbone", "nope",
                                      "--out", "{tmp}/p"]),
    ("probe_tasks_not_in_suite", None, ["probe", "--suite", "tiny", "--backbone", "oracle", "--out", "{tmp}/p"]),
    ("probe_demos_zero", None, ["probe", "--suite", "tiny", "--backbone", "oracle", "--demos", "0"]),
    ("probe_atom_budget_high", None, ["probe", "--suite", "tiny", "--backbone", "oracle", "--atom-budget", "26"]),
    ("probe_unknown_suite", None, ["probe", "--suite", "nosuch", "--backbone", "oracle", "--out", "{tmp}/p"]),
    ("probe_backbone_option_bad", None, ["probe", "--suite", "tiny", "--backbone", "oracle",
                                         "--backbone-option", "noise"]),
    ("probe_table_nonexistent", None, ["probe-table", "/nonexistent/run"]),
    ("probe_table_not_a_probe_run", "run", ["probe-table", "{run}"]),
    # -- train
    ("train_policy_unknown_backbone", None, ["train", "policy", "--backbone", "nosuch", "--steps", "1",
                                             "--out", "{tmp}/ck"]),
    ("train_policy_steps_zero", None, ["train", "policy", "--backbone", "rvt", "--steps", "0"]),
    ("train_policy_minutes_zero", None, ["train", "policy", "--backbone", "rvt", "--minutes", "0"]),
    ("train_policy_device_unknown", None, ["train", "policy", "--backbone", "rvt", "--device", "tpu"]),
    ("train_policy_option_no_equals", None, ["train", "policy", "--backbone", "rvt", "--option", "width"]),
    ("train_policy_lr_zero", None, ["train", "policy", "--backbone", "rvt", "--lr", "0"]),
    ("train_policy_demos_nonexistent", None, ["train", "policy", "--backbone", "rvt", "--suite", "tiny", "--steps",
                                              "1", "--demos", "/nonexistent/demos", "--out", "{tmp}/ck"]),
    ("train_policy_steps_and_minutes", None, ["train", "policy", "--backbone", "rvt", "--steps", "1",
                                              "--minutes", "1"]),
    ("train_policy_zoo_and_out", None, ["train", "policy", "--backbone", "rvt", "--steps", "1", "--zoo", "e",
                                        "--out", "{tmp}/ck"]),
    ("train_policy_init_from_nonexistent", None, ["train", "policy", "--backbone", "rvt", "--steps", "1",
                                                  "--init-from", "/nonexistent/ckpt", "--out", "{tmp}/ck"]),
    ("train_codebook_steps_zero", None, ["train", "codebook", "--synthetic", "--steps", "0"]),
    ("train_codebook_set_no_equals", None, ["train", "codebook", "--synthetic", "--set", "width",
                                            "--out", "{tmp}/cb"]),
    ("train_codebook_variant_unknown", None, ["train", "codebook", "--synthetic", "--variant", "nosuch",
                                              "--out", "{tmp}/cb"]),
    ("train_codebook_config_nonexistent", None, ["train", "codebook", "--synthetic", "--config",
                                                 "/nonexistent/c.yaml", "--out", "{tmp}/cb"]),
    ("train_codebook_config_invalid_yaml", "bad_yaml", ["train", "codebook", "--synthetic", "--config", "{f}",
                                                        "--out", "{tmp}/cb"]),
    ("train_codebook_config_not_utf8", "not_utf8", ["train", "codebook", "--synthetic", "--config", "{f}",
                                                    "--out", "{tmp}/cb"]),
    ("train_codebook_set_bad_yaml", None, ["train", "codebook", "--synthetic", "--set", "width=[1,",
                                           "--out", "{tmp}/cb"]),
    ("train_codebook_no_data", None, ["train", "codebook", "--out", "{tmp}/cb"]),
    ("train_codebook_dataset_nonexistent", None, ["train", "codebook", "--dataset", "/nonexistent/ds",
                                                  "--out", "{tmp}/cb"]),
    ("train_adapter_nonexistent", None, ["train", "adapter", "--dataset", "/nonexistent/ds",
                                         "--lexicon", "/nonexistent/lex"]),
    ("train_heatmaps_wrong_backbone", None, ["train", "heatmaps", "--backbone", "rvt", "--steps", "1",
                                             "--out", "{tmp}/hm"]),
    # -- analyze, dataset, demos
    ("analyze_codebook_nonexistent", None, ["analyze", "codebook", "/nonexistent/ckpt"]),
    ("analyze_codebook_empty_dir", "adir", ["analyze", "codebook", "{d}", "--synthetic", "--out", "{tmp}/an"]),
    ("analyze_codebook_threads_zero", "adir", ["analyze", "codebook", "{d}", "--threads", "0"]),
    ("analyze_codes_nonexistent_run", None, ["analyze", "codes", "/nonexistent/run"]),
    ("dataset_show_nonexistent_dir", None, ["dataset", "show", "x/0", "--dir", "/nonexistent/ds"]),
    ("dataset_stats_nonexistent_dir", None, ["dataset", "stats", "/nonexistent/ds"]),
    ("dataset_granularity_empty_dir", "adir", ["dataset", "granularity", "{d}"]),
    ("dataset_build_unknown_suite", None, ["dataset", "build", "--suite", "nosuch", "--out", "{tmp}/ds"]),
    ("dataset_build_describer_unknown", None, ["dataset", "build", "--describer", "gpt"]),
    ("dataset_segment_eval_nonexistent", None, ["dataset", "segment-eval", "--demos", "/nonexistent/demos"]),
    ("demos_collect_per_task_zero", None, ["demos", "collect", "--suite", "tiny", "--per-task", "0"]),
    ("demos_collect_unknown_suite", None, ["demos", "collect", "--suite", "nosuch", "--per-task", "1",
                                           "--out", "{tmp}/dm"]),
    ("demos_collect_sim_option_bad", None, ["demos", "collect", "--suite", "tiny", "--per-task", "1",
                                            "--sim-option", "cameras", "--out", "{tmp}/dm"]),
    ("demos_collect_unknown_task", None, ["demos", "collect", "--suite", "seen", "--per-task", "1",
                                          "--task", "nosuch_task", "--out", "{tmp}/dm"]),
    ("demos_measure_seeds_zero", None, ["demos", "measure", "--seeds", "0"]),
    ("demos_digest_nonexistent", None, ["demos", "digest", "/nonexistent/demos"]),
    ("demos_digest_empty_dir", "adir", ["demos", "digest", "{d}"]),
    ("dataset_segment_eval_overrides_bad_yaml", "bad_yaml", ["dataset", "segment-eval", "--demos", "{tmp}",
                                                             "--overrides", "{f}"]),
    ("dataset_segment_eval_overrides_not_utf8", "not_utf8", ["dataset", "segment-eval", "--demos", "{tmp}",
                                                             "--overrides", "{f}"]),
    ("dataset_segment_eval_no_demo_files", "adir", ["dataset", "segment-eval", "--demos", "{d}"]),
    ("analyze_codes_damaged_run", "damaged_garbage_lines", ["analyze", "codes", "{run}"]),
    ("probe_table_damaged_run", "damaged_truncated_manifest", ["probe-table", "{run}"]),
]


#: Cases whose point is which check comes first: a fragment their line must hold.
EXPECT = {
    "run_lexicon_planner_unknown": "unknown planner 'nosuchplanner'",
    "run_lexicon_wrapper_unknown": "unknown wrapper 'nosuchwrapper'",
    "run_lexicon_out_under_file": "is a file, so no run directory can be made under it",
    "run_lexicon_out_and_run_id": "not both",
    "run_run_id_with_slash": "--run-id",
    "probe_unknown_backbone": "unknown backbone 'nope'",
    "run_backbone_option_unknown": "backbone 'oracle' has no option 'nosie' (its options: noise,",
    "run_backbone_option_wrong_type": "backbone 'oracle': option noise must be a number, got str 'loud'",
    "run_sim_option_wrong_type": "simulator 'testdouble': option noisy must be true or false, got int 3",
    "run_trained_backbone_option_unknown": "backbone 'bridgevla' has no option 'chekpoint'",
    "run_trained_backbone_option_wrong_type": "option threads must be an integer, got str 'many'",
    "run_lexicon_planner_option_wrong_type": "planner 'privileged': option error_rate must be a number",
    # the line names the file, what it was read as and where it broke
    "suite_not_utf8": "cannot read the suite: not UTF-8 text (byte 9)",
    "suite_invalid_yaml": "invalid YAML in the suite: line 3, column 3:",
    "suite_task_not_mapping": "tasks[0]: must be a mapping, got str",
    "ablate_invalid_yaml": "invalid YAML in the ablation file: line 3",
    "export_episodes_not_utf8": "line 1 is not a valid episode record (not UTF-8 text, byte 0)",
    "zoo_validate_bad_yaml_card": "invalid YAML in the zoo card: line 3",
    "train_codebook_config_not_utf8": "cannot read the config file: not UTF-8 text",
    "dataset_segment_eval_overrides_not_utf8": "cannot read the override file: not UTF-8 text",
    "run_timeout_nan": "is not a finite number",
    "run_tasks_twice": "named twice",
    "run_into_foreign_dir": "not a lexibench run",
    "run_resume_config_edited": "does not match its digest",
    "validate_duplicate_key": "duplicate key 'name'",
    "table_record_success_str": "success is str 'yes', not bool",
    "table_reference_unknown": "unknown reference 'nosuch'",
    "train_codebook_lr_negative": "lr must be > 0",
}


def test_the_battery_is_large_and_distinct():
    ids = [c[0] for c in CASES]
    assert len(ids) >= 80 and len(set(ids)) == len(ids)
    assert len({tuple(c[2]) + (c[1],) for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case, setup, args", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_nonzero_and_changes_nothing(env, case, setup, args):
    values = {"tmp": str(env), **{k: str(v) for k, v in (SETUPS[setup](env) or {}).items()}} if setup \
        else {"tmp": str(env)}
    argv = [a.format(**values) for a in args]
    before = snapshot(env)
    code, text = invoke(argv)
    lines = [line for line in text.splitlines() if line.strip()]
    assert "Traceback" not in text, text
    assert len(lines) == 1 and text.strip() == lines[0], text
    assert code == 2, (code, text)
    assert "internal error" not in text, text
    assert EXPECT.get(case, "") in text, (EXPECT[case], text)
    after = snapshot(env)
    assert after == before, sorted(set(after) ^ set(before)) or "a file changed"

"""The command line: one clear line and exit 2 for bad input; tables and exports."""

import csv
import io
import json

import pytest

from lexibench.errors import LexibenchError

from .helpers import lexibench, write_suite


def _one_line_error(r, *fragments):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    err = r.stderr.strip()
    assert "Traceback" not in err
    assert err.count("\n") == 0 or err.startswith("Usage:"), err
    for f in fragments:
        assert f in err, (f, err)


@pytest.fixture
def suite(td_env, tmp_path):
    write_suite(tmp_path / "suites", episodes=3)
    return td_env


@pytest.mark.parametrize("args, fragments", [
    (["run", "--suite", "tiny", "--backbone", "nope"], ["unknown backbone 'nope'", "oracle"]),
    (["run", "--suite", "nosuch", "--backbone", "oracle"], ["unknown suite 'nosuch'"]),
    (["run", "--suite", "tiny", "--backbone", "oracle", "--tasks", "zzz"], ["unknown task(s) ['zzz']"]),
    (["run", "--suite", "tiny", "--backbone", "oracle", "--backbone-option", "wings=3"], ["backbone 'oracle' has no option 'wings'"]),
    (["run", "--suite", "tiny", "--backbone", "oracle", "--planner", "p"], ["--planner is only used with --lexicon"]),
    (["run", "--suite", "tiny", "--backbone", "oracle", "--lexicon"], ["unknown wrapper 'lexiconvla'"]),
    (["table", "/nonexistent/run"], ["not a lexibench run directory"]),
    (["table", "--reference", "nope"], ["unknown reference 'nope'"]),
    (["ablate", "--suite", "tiny", "--ablation", "nope"], ["unknown ablation 'nope'"]),
])
def test_bad_input_is_one_line_exit_2(suite, args, fragments):
    _one_line_error(lexibench(*args, env=suite), *fragments)


@pytest.mark.parametrize("flag", [["--workers", "0"], ["--episodes", "-1"], ["--seeds", "a,b"], ["--seeds", "1,1"]])
def test_flags_out_of_range_exit_2(suite, flag):
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", *flag, env=suite)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "Invalid value" in r.stderr


def test_malformed_suite_via_run_names_file_and_key(td_env, tmp_path):
    p = tmp_path / "suites" / "bad.yaml"
    p.write_text("name: bad\ntasks:\n  - {name: a, sim_task: Reach-v0, split: seen, instruction: x, colour: red}\n")
    _one_line_error(lexibench("run", "--suite", "bad", "--backbone", "oracle", env=td_env),
                    str(p), "tasks[0].colour", "unknown key")


def test_corrupt_records_are_reported_not_crashed_on(suite, tmp_path):
    out = tmp_path / "run"
    assert lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--out", str(out), "--quiet",
                     env=suite).returncode == 0
    lines = (out / "episodes.jsonl").read_text().splitlines()
    (out / "episodes.jsonl").write_text("\n".join([lines[0], "garbage", *lines[1:]]) + "\n")
    _one_line_error(lexibench("table", str(out), env=suite), "line 2 is not a valid episode record")
    # resuming refuses too, and leaves the file as it was
    before = (out / "episodes.jsonl").read_text()
    _one_line_error(lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--out", str(out), env=suite),
                    "line 2")
    assert (out / "episodes.jsonl").read_text() == before


def test_exports(suite, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for out, noise in ((a, "0.02"), (b, "0.001")):
        r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--backbone-option", f"noise={noise}",
                      "--out", str(out), "--quiet", env=suite)
        assert r.returncode == 0, r.stderr
    runs = [str(a), str(b)]
    csv_text = lexibench("export", *runs, "--format", "csv", env=suite).stdout
    rows = list(csv.DictReader(io.StringIO(csv_text)))
    assert list(rows[0]) == ["method", "task", "split", "mean", "std", "n_seeds", "n_episodes"]
    assert len(rows) == 4 and {r["n_seeds"] for r in rows} == {"3"} and {r["n_episodes"] for r in rows} == {"9"}
    tex = lexibench("export", *runs, "--format", "latex", env=suite).stdout
    assert r"\toprule" in tex and r"\bottomrule" in tex and r"\mathbf{" in tex
    target = tmp_path / "t.json"
    r = lexibench("export", *runs, "--format", "json", "-o", str(target), "--baseline", "oracle [a]", env=suite)
    assert r.returncode == 0, r.stderr
    data = json.loads(target.read_text())
    assert {g["group"] for g in data["groups"]} == {"unseen", "seen", "overall"}
    assert data["comparisons"] and all(c["base"] == "oracle [a]" for c in data["comparisons"])
    md = lexibench("export", *runs, "--format", "markdown", env=suite).stdout
    assert "| Method" in md
    _one_line_error(lexibench("export", *runs, "--format", "csv", "-o", "/nonexistent/dir/x.csv", env=suite),
                    "cannot write")


def test_reference_tables_print_labelled(suite):
    r = lexibench("table", "--reference", "table1_main", env=suite)
    assert r.returncode == 0, r.stderr
    assert "published RLBench numbers" in r.stdout and "34.17 ± 2.02" in r.stdout
    r = lexibench("table", "--reference", "table15_unseen_per_task", env=suite)
    assert r.returncode == 0 and "basketball_in_hoop" in r.stdout


def test_suites_list_and_show(suite):
    r = lexibench("suites", env=suite)
    assert r.returncode == 0 and "tiny" in r.stdout
    r = lexibench("suites", "show", "tiny", env=suite)
    assert r.returncode == 0 and "max_keyframes: 3" in r.stdout and "digest:" in r.stdout


@pytest.mark.parametrize("workers", ["1", "2"])
def test_a_worker_that_cannot_be_built_leaves_no_run_behind(suite, tmp_path, workers):
    out = tmp_path / "never"
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--backbone-option", "noise=-1",
                  "--workers", workers, "--out", str(out), env=suite)
    _one_line_error(r, "backbone 'oracle' could not be built: ValueError: noise must be >= 0")
    assert not out.exists()


def test_workers_auto_follows_cores_and_memory(monkeypatch):
    import os

    from lexibench.executors import auto_workers, parse_workers

    monkeypatch.setenv("LEXIBENCH_WORKERS", "auto")
    n = auto_workers()
    assert 1 <= n <= len(os.sched_getaffinity(0))
    assert parse_workers("auto") == n and parse_workers(None) == n and parse_workers("3") == 3
    monkeypatch.setenv("LEXIBENCH_WORKERS", "5")
    assert parse_workers("auto") == 5
    for bad in ("0", "-2", "many"):
        with pytest.raises(LexibenchError, match="positive integer or auto"):
            parse_workers(bad)
    monkeypatch.setenv("LEXIBENCH_WORKERS", "x")
    with pytest.raises(LexibenchError, match="LEXIBENCH_WORKERS"):
        auto_workers()


def test_exports_follow_the_plan_not_the_records(suite, tmp_path):
    out = tmp_path / "run"
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--out", str(out), "--quiet", env=suite)
    assert r.returncode == 0, r.stderr
    before = {f: lexibench("export", str(out), "--format", f, env=suite).stdout for f in ("csv", "json")}
    records = (out / "episodes.jsonl").read_text().splitlines()
    ghost = json.loads(records[0])
    ghost.update(task="ghost", key="ghost/0/0", success=True)
    beyond = json.loads(records[0])
    beyond.update(episode=99, key=f"{beyond['task']}/{beyond['seed']}/99", success=not beyond["success"])
    (out / "episodes.jsonl").write_text("\n".join(list(reversed(records)) + [json.dumps(ghost), json.dumps(beyond)])
                                        + "\n")
    for fmt, text in before.items():
        r = lexibench("export", str(out), "--format", fmt, env=suite)
        assert r.returncode == 0, r.stderr
        assert r.stdout == text  # same bytes: plan order, and the two records outside the plan left out
        assert "2 record(s) outside its plan" in r.stderr and r.stderr.count("\n") == 1
    rows = list(csv.DictReader(io.StringIO(before["csv"])))
    assert [row["task"] for row in rows] == ["reach", "grasp"]  # the suite's order


@pytest.mark.parametrize("args, fragments", [
    (["run", "--suite", "tiny", "--backbone", "oracle", "--tasks", ","], ["--tasks", "expected comma-separated"]),
    (["run", "--suite", "tiny", "--backbone", "oracle", "--bogus"], ["No such option '--bogus'", "--help"]),
    (["nosuchcommand"], ["No such command"]),
    (["run", "--suite", "tiny"], ["Missing option '--backbone'"]),
    (["run", "--suite", "tiny", "--backbone", "oracle", "--workers", "lots"], ["--workers", "positive integer"]),
])
def test_usage_errors_are_one_line_and_start_nothing(suite, tmp_path, args, fragments):
    r = lexibench(*args, "--out", str(tmp_path / "run"), env=suite) if args[0] == "run" and "--bogus" not in args \
        else lexibench(*args, env=suite)
    assert r.returncode == 2, (r.stdout, r.stderr)
    err = r.stderr.strip()
    assert err.count("\n") == 0 and "Traceback" not in err and not err.startswith("Usage:"), err
    for f in fragments:
        assert f in err, (f, err)
    assert not (tmp_path / "run").exists()


def test_validate_refuses_a_suite_whose_simulator_does_not_exist(suite, tmp_path):
    import yaml

    path = tmp_path / "nosim.yaml"
    path.write_text(yaml.safe_dump({"name": "nosim", "simulator": "nosuchsim",
                                    "tasks": [{"name": "a", "sim_task": "A-v0", "split": "seen", "instruction": "a"}]}))
    r = lexibench("validate", str(path), env=suite)
    _one_line_error(r, "unknown simulator 'nosuchsim'", "testdouble")


def test_artifacts_resolve_under_one_root_never_the_working_directory(monkeypatch, tmp_path):
    from lexibench import paths

    monkeypatch.delenv("LEXIBENCH_ARTIFACTS", raising=False)
    monkeypatch.chdir(tmp_path)
    root = paths.artifacts_root()
    assert root == paths.checkout_root() / "artifacts" and not str(root).startswith(str(tmp_path))
    monkeypatch.setenv("LEXIBENCH_ARTIFACTS", str(tmp_path / "a"))
    assert paths.artifacts_root() == tmp_path / "a"
    from lexibench_plugins.backbones.samples import artifacts_root as backbones_root
    from lexibench_plugins.lexicon.codes import default_lexicon_dir
    from lexibench_plugins.lexicon.pipeline import artifacts_root as pipeline_root
    from lexibench_plugins.lexicon.wrapper import default_adapter_dir

    assert backbones_root() == pipeline_root() == tmp_path / "a"
    assert default_lexicon_dir() == tmp_path / "a" / "vqaa" / "default"
    assert default_adapter_dir() == str(tmp_path / "a" / "vqaa" / "default" / "adapter")
    # an installed wheel (no checkout) uses the user cache
    monkeypatch.delenv("LEXIBENCH_ARTIFACTS")
    monkeypatch.setattr(paths, "checkout_root", lambda: None)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    assert paths.artifacts_root() == tmp_path / "cache" / "lexibench"


def test_wrapper_and_planner_options_reach_the_lexicon_arm_only():
    from lexibench.evaluate import run_arms

    base, wrapped = run_arms("rvt", {"threads": 2}, lexicon=True, planner="reference",
                             wrapper_options={"adapter": "A"}, planner_options={"grasp_check": True})
    assert base.wrapper is None and base.wrapper_options == {} and base.planner_options == {}
    assert wrapped.wrapper == "lexiconvla" and wrapped.wrapper_options == {"adapter": "A"}
    assert wrapped.planner_options == {"grasp_check": True} and wrapped.backbone_options == {"threads": 2}
    with pytest.raises(LexibenchError, match="only used with --lexicon"):
        run_arms("rvt", {}, wrapper_options={"adapter": "A"})


@pytest.mark.parametrize("where", ["file", "under_file", "proc"])
def test_an_unusable_out_directory_is_refused_before_anything_starts(suite, tmp_path, where):
    afile = tmp_path / "afile"
    afile.write_text("x")
    out = {"file": afile, "under_file": afile / "run", "proc": "/proc/lexibench-run"}[where]
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--out", str(out), env=suite)
    _one_line_error(r, "--out")
    assert afile.read_text() == "x"

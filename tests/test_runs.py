"""End-to-end runs on the test double: records, resume after SIGKILL, isolation, determinism."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lexibench.errors import RunStoreError
from lexibench.store import TIMING_FIELDS, read_records

from .helpers import lexibench, write_suite


def _records(run_dir):
    return read_records(Path(run_dir) / "episodes.jsonl")


def _strip(recs):
    out = []
    for r in recs:
        r = {k: v for k, v in r.items() if k not in TIMING_FIELDS}
        out.append(r)
    return sorted(out, key=lambda r: (r["arm"], r["key"]))


def test_run_writes_manifest_and_records(td_env, tmp_path):
    write_suite(tmp_path / "suites")
    out = tmp_path / "run"
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--out", str(out), "--quiet", env=td_env)
    assert r.returncode == 0, r.stderr
    man = json.loads((out / "manifest.json").read_text())
    assert man["planned"] == man["completed"] == 24 and man["status"] == "complete"
    assert man["config"]["suite_digest"] and man["config_digest"]
    assert man["environment"]["lexibench"] and man["environment"]["numpy"]
    assert man["environment"]["testdouble-dep"] == "1.2.3" and "torch" not in man["environment"]  # plugins report theirs
    assert [p["name"] for p in man["plugins"]] == ["testdouble"]
    recs = _records(out)
    assert len(recs) == 24 and len({r["key"] for r in recs}) == 24
    r0 = recs[0]
    for field in ("key", "env_seed", "success", "reason", "keyframes", "wall_time_s", "arm"):
        assert field in r0
    # every arm sees the same derived env seed for the same key
    from lexibench.protocol import derive_env_seed
    for rec in recs:
        assert rec["env_seed"] == derive_env_seed("tiny", rec["task"], rec["seed"], rec["episode"])


def test_same_command_twice_gives_the_same_records(td_env, tmp_path):
    write_suite(tmp_path / "suites")
    outs = [tmp_path / "a", tmp_path / "b"]
    for out, workers in zip(outs, ("1", "2")):
        r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--backbone-option", "noise=0.015",
                      "--workers", workers, "--out", str(out), "--quiet", env=td_env)
        assert r.returncode == 0, r.stderr
    a, b = (_strip(_records(o)) for o in outs)
    assert a == b
    assert 0 < sum(r["success"] for r in a) < len(a)  # the noise makes outcomes differ per episode


def test_failing_episodes_are_recorded_and_the_run_goes_on(td_env, tmp_path):
    write_suite(tmp_path / "suites")
    out = tmp_path / "run"
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--backbone-option", "fail_every=3",
                  "--out", str(out), "--quiet", env=td_env)
    assert r.returncode == 0, r.stderr
    recs = _records(out)
    assert len(recs) == 24
    failed = [x for x in recs if x["reason"] == "policy_error"]
    assert failed and all(x["env_seed"] % 3 == 0 for x in failed)
    assert all("RuntimeError: policy failure" in x["error"] and "Traceback" in x["traceback"] for x in failed)
    assert any(x["success"] for x in recs)


def test_unreachable_keyframe_ends_the_episode_as_execution_failure(td_env, tmp_path):
    write_suite(tmp_path / "suites", episodes=1, seeds=(0,))
    out = tmp_path / "run"
    r = lexibench("run", "--suite", "tiny", "--backbone", "unreachable", "--out", str(out), "--quiet", env=td_env)
    assert r.returncode == 0, r.stderr
    recs = _records(out)
    assert {x["reason"] for x in recs} == {"execution_failed"} and all(x["keyframes"] == 1 for x in recs)


def test_a_crashed_worker_loses_only_its_episode(td_env, tmp_path):
    write_suite(tmp_path / "suites")
    out = tmp_path / "run"
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--backbone-option", "crash_every=5",
                  "--workers", "2", "--out", str(out), "--quiet", env=td_env)
    assert r.returncode == 0, r.stderr
    recs = _records(out)
    assert len(recs) == 24 and len({x["key"] for x in recs}) == 24
    crashed = [x for x in recs if x["reason"] == "worker_crashed"]
    assert crashed and all(x["env_seed"] % 5 == 0 for x in crashed)
    # tried on fresh workers before it was recorded, and recorded with every field a record has
    fields = set(next(x for x in recs if x["reason"] != "worker_crashed"))
    assert all(x["attempts"] == 3 and fields <= set(x) for x in crashed), (fields, crashed[0])
    assert all(x["instruction"] and isinstance(x["variation"], int) for x in crashed)
    # the run says so even with --quiet, and no table counts them as failures of the policy
    assert f"{len(crashed)} episode(s) lost to worker crashes" in r.stderr and "--resume" in r.stderr
    from lexibench.report import load_results

    results = load_results([str(out)])
    assert len(results.records) == 24 - len(crashed) and "lost to worker crashes" in results.warnings()[0]
    # --resume runs the crashed episodes again: the table equals an undisturbed run's
    env = {**td_env, "TESTDOUBLE_NO_CRASH": "1"}
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--backbone-option", "crash_every=5",
                  "--workers", "2", "--out", str(out), "--quiet", "--resume", env=env)
    assert r.returncode == 0, r.stderr
    resumed = _records(out)
    assert len(resumed) == 24 and not [x for x in resumed if x["reason"] == "worker_crashed"]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["rerun"] == {"worker_crashed": len(crashed)} and manifest["completed"] == 24
    clean = tmp_path / "clean"
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--out", str(clean), "--quiet", env=td_env)
    assert r.returncode == 0, r.stderr
    same = ("key", "success", "reason", "keyframes", "env_seed", "variation", "instruction")
    assert [{k: x[k] for k in same} for x in _strip(resumed)] == [{k: x[k] for k in same} for x in _strip(_records(clean))]


def test_a_transient_worker_crash_is_retried_and_costs_nothing(td_env, tmp_path):
    write_suite(tmp_path / "suites")
    markers = tmp_path / "markers"
    markers.mkdir()
    out = tmp_path / "run"
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--backbone-option", "crash_every=5",
                  "--backbone-option", f"crash_once_dir={markers}", "--workers", "2", "--out", str(out), "--quiet",
                  env=td_env)
    assert r.returncode == 0, r.stderr
    recs = _records(out)
    assert any(markers.iterdir())  # workers did die
    assert len(recs) == 24 and not [x for x in recs if x["reason"] == "worker_crashed"]
    # and the run says so: nothing recorded as lost, but the crashes are not hidden
    died = len(list(markers.iterdir()))
    assert json.loads((out / "manifest.json").read_text())["worker_crashes"] == died
    assert f"{died} worker process(es) died under an episode" in r.stderr


def test_a_replacement_worker_killed_while_starting_is_replaced_again(td_env, tmp_path):
    """Each crash also kills the worker that replaces it while it builds: the run still completes."""
    write_suite(tmp_path / "suites")
    markers, die = tmp_path / "markers", tmp_path / "die"
    markers.mkdir()
    die.mkdir()
    out = tmp_path / "run"
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--backbone-option", "crash_every=5",
                  "--backbone-option", f"crash_once_dir={markers}", "--workers", "2", "--out", str(out), "--quiet",
                  env={**td_env, "TESTDOUBLE_DIE_DIR": str(die)})
    assert r.returncode == 0, r.stderr
    assert any(p.name.startswith("died-") for p in die.iterdir())  # a replacement did die starting
    recs = _records(out)
    assert len(recs) == 24 and not [x for x in recs if x["reason"] == "worker_crashed"]


def test_resume_after_sigkill_loses_and_duplicates_nothing(td_env, tmp_path):
    write_suite(tmp_path / "suites", episodes=10)
    args = ["run", "--suite", "tiny", "--backbone", "oracle", "--backbone-option", "noise=0.015",
            "--backbone-option", "delay=0.02", "--run-id", "killed", "--quiet"]
    run_dir = Path(td_env["LEXIBENCH_RESULTS"]) / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "lexibench", *args], env=td_env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.time() + 60
    while time.time() < deadline:
        if (run_dir / "episodes.jsonl").exists() and len(_records(run_dir)) >= 15:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = _records(run_dir)
    assert 15 <= len(partial) < 60
    # simulate a kill in the middle of a write: half a line at the end
    with open(run_dir / "episodes.jsonl", "a") as f:
        f.write('{"arm": "oracle", "key": "reach/0/')
    r = lexibench(*args, env=td_env)  # the same --run-id resumes
    assert r.returncode == 0, r.stderr
    recs = _records(run_dir)
    assert len(recs) == 60 and len({x["key"] for x in recs}) == 60
    # the resumed run equals an uninterrupted one, records and tables
    fresh = tmp_path / "fresh"
    r = lexibench(*args[:-3], "--out", str(fresh), "--quiet", env=td_env)
    assert r.returncode == 0, r.stderr
    assert _strip(recs) == _strip(_records(fresh))
    t1 = lexibench("export", str(run_dir), "--format", "csv", env=td_env).stdout
    t2 = lexibench("export", str(fresh), "--format", "csv", env=td_env).stdout
    assert t1 == t2 and t1.startswith("method,task,split,mean,std,n_seeds,n_episodes")
    man = json.loads((run_dir / "manifest.json").read_text())
    assert man["completed"] == 60 and man["status"] == "complete" and man["resumed_at"]


def test_resume_refuses_a_different_configuration(td_env, tmp_path):
    write_suite(tmp_path / "suites", episodes=2)
    base = ["run", "--suite", "tiny", "--backbone", "oracle", "--run-id", "x", "--quiet"]
    assert lexibench(*base, env=td_env).returncode == 0
    r = lexibench(*base, "--episodes", "3", env=td_env)
    assert r.returncode == 2 and "different configuration" in r.stderr and "episodes" in r.stderr
    # without --resume, the default run id of an existing run is refused, not overwritten
    r1 = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--quiet", env=td_env)
    r2 = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--quiet", env=td_env)
    assert r1.returncode == 0 and r2.returncode == 2 and "--resume" in r2.stderr
    r3 = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--quiet", "--resume", env=td_env)
    assert r3.returncode == 0


def test_duplicate_records_are_rejected(tmp_path):
    p = tmp_path / "episodes.jsonl"
    line = json.dumps({"arm": "a", "key": "t/0/0", "task": "t", "seed": 0, "episode": 0, "success": True})
    p.write_text(line + "\n" + line + "\n")
    with pytest.raises(RunStoreError, match="duplicate record"):
        read_records(p)
    p.write_text("not json\n" + line + "\n")
    with pytest.raises(RunStoreError, match="line 1"):
        read_records(p)


def test_two_arms_compared_on_one_plan(td_env, tmp_path):
    write_suite(tmp_path / "suites", episodes=8)
    abl = tmp_path / "abl.yaml"
    abl.write_text("name: noise\nbackbone: oracle\narms:\n"
                   "  - {name: precise, backbone_options: {noise: 0.002}}\n"
                   "  - {name: sloppy, backbone_options: {noise: 0.02}}\n")
    out = tmp_path / "abl"
    r = lexibench("ablate", "--suite", "tiny", "--ablation", str(abl), "--out", str(out), "--quiet", env=td_env)
    assert r.returncode == 0, r.stderr
    recs = _records(out)
    assert len(recs) == 2 * 48
    by = {(x["arm"], x["key"]): x["env_seed"] for x in recs}
    assert all(by[("precise", k)] == by[("sloppy", k)] for (_, k) in by)
    r = lexibench("table", str(out), "--baseline", "precise", env=td_env)
    assert r.returncode == 0 and "gain vs precise" in r.stdout and "p=" in r.stdout


def test_batched_scenes_give_the_same_records_as_one_by_one(td_env, tmp_path):
    write_suite(tmp_path / "suites", episodes=5)
    outs = []
    for batch in ("1", "4"):
        out = tmp_path / f"b{batch}"
        r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--backbone-option", "noise=0.015",
                      "--sim-option", f"batch={batch}", "--out", str(out), "--quiet", env=td_env)
        assert r.returncode == 0, r.stderr
        outs.append(_strip(_records(out)))
    # the simulator option differs (so the configs differ); the episodes must not
    assert outs[0] == outs[1] and len(outs[0]) == 30


def test_table_of_runs_over_different_tasks_counts_tasks_per_cell(td_env, tmp_path):
    from lexibench.report import build_tables

    write_suite(tmp_path / "suites", episodes=2, seeds=(0,))
    runs = []
    for tasks in ("reach", "reach,grasp"):
        out = tmp_path / tasks.replace(",", "-")
        r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--tasks", tasks, "--out", str(out),
                      "--quiet", env=td_env)
        assert r.returncode == 0, r.stderr
        runs.append(str(out))
    header, rows = build_tables(runs).main_rows()
    # Seen has one task in both runs; Overall has 1 and 2, so no single count fits its title
    assert header[1:-1] == ["Unseen (1)", "Seen (1)", "Overall"], header
    assert rows[0][3].endswith("(1 task)") and rows[1][3].endswith("(2 tasks)"), rows
    assert build_tables(runs[1:]).main_rows()[0][1:-1] == ["Unseen (1)", "Seen (1)", "Overall (2)"]


def test_each_lexicon_arm_is_compared_with_the_base_of_its_own_run():
    import pandas as pd

    from lexibench.report import Method, Results, default_pairs

    methods = [Method(f"{arm} [{run}]", arm, run, "rvt", arm == "lexicon", 10)
               for run in ("seen-run", "unseen-run") for arm in ("base", "lexicon")]
    results = Results(pd.DataFrame(), methods, {})
    assert default_pairs(results) == [("base [seen-run]", "lexicon [seen-run]"),
                                      ("base [unseen-run]", "lexicon [unseen-run]")]
    results = Results(pd.DataFrame(), methods[:3], {})
    assert default_pairs(results)[-1] == ("base [seen-run]", "lexicon [seen-run]")
    # a run without a base of its own falls back to another run's
    results = Results(pd.DataFrame(), [methods[0], methods[3]], {})
    assert default_pairs(results) == [("base [seen-run]", "lexicon [unseen-run]")]


@pytest.mark.parametrize("workers", ["1", "2", "ray"])
def test_third_party_log_output_goes_to_the_run_log_not_the_terminal(td_env, tmp_path, workers):
    executor = []
    if workers == "ray":  # Ray actors capture the same way (the log's path reaches them in runtime_env)
        pytest.importorskip("ray")
        workers, executor = "2", ["--executor", "ray"]
    write_suite(tmp_path / "suites", episodes=2, seeds=(0,))
    out = tmp_path / "run"
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--sim-option", "noisy=true", "--workers", workers,
                  *executor, "--out", str(out), "--quiet", env=td_env)
    assert r.returncode == 0, r.stderr
    assert "planted" not in r.stdout + r.stderr
    log = (out / "third_party.log").read_text().splitlines()
    assert any("noisydep WARNING: A numerical error occurs: planted" in line for line in log)
    assert any("planted python warning" in line for line in log)
    summary = [line for line in r.stderr.splitlines() if "third-party log line(s)" in line]
    assert len(summary) == 1 and str(len(log)) in summary[0], r.stderr
    assert [line for line in (r.stdout + r.stderr).splitlines() if line.strip()] == summary, r.stdout + r.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["third_party_log"] == {"file": "third_party.log", "lines": len(log)}
    # each keyframe's record names the lines its execution logged (one logger line, one warning)
    steps = [s for rec in _records(out) for s in rec["steps"]]
    assert sum(s["sim"]["third_party_log"]["lines"] for s in steps) == len(log)
    first = steps[0]["sim"]["third_party_log"]
    assert first["lines"] == 2 and any("noisydep: A numerical error occurs: planted" in m for m in first["messages"])


def test_damaged_run_files_are_one_line_errors(td_env, tmp_path):
    write_suite(tmp_path / "suites", episodes=1, seeds=(0,))
    out = tmp_path / "run"
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--out", str(out), "--quiet", env=td_env)
    assert r.returncode == 0, r.stderr
    good = (out / "episodes.jsonl").read_text()
    manifest = (out / "manifest.json").read_text()

    def one_line(fragment):
        for cmd in (["table", str(out)], ["export", str(out), "--format", "csv"]):
            r = lexibench(*cmd, env=td_env)
            assert r.returncode == 2 and r.stderr.count("\n") == 1 and fragment in r.stderr, (cmd, r.stderr)

    rec = json.loads(good.splitlines()[0])
    del rec["success"]
    (out / "episodes.jsonl").write_text(json.dumps(rec) + "\n" + "\n".join(good.splitlines()[1:]) + "\n")
    one_line("no success")
    (out / "episodes.jsonl").unlink()
    (out / "episodes.jsonl").mkdir()
    one_line("cannot read the episode records")
    (out / "episodes.jsonl").rmdir()
    (out / "episodes.jsonl").write_text(good)
    m = json.loads(manifest)
    del m["config"]["arms"]
    (out / "manifest.json").write_text(json.dumps(m))
    one_line("damaged manifest")


@pytest.mark.parametrize("command", [["validate"], ["run", "--backbone", "oracle", "--suite"], ["ablate", "--ablation"]])
def test_a_file_that_is_not_utf8_is_one_line(td_env, tmp_path, command):
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes("name: caf\xe9\n".encode("latin-1"))
    r = lexibench(*command, str(bad), env=td_env)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "not UTF-8" in r.stderr, r.stderr


def test_a_plugin_adds_an_arm_family_to_ablate(td_env, tmp_path):
    write_suite(tmp_path / "suites", episodes=2, seeds=(0,))
    ablation = tmp_path / "one.yaml"
    ablation.write_text("name: one\narms:\n  - {name: oracle, backbone: oracle}\n")
    r = lexibench("ablate", "--help", env=td_env)
    assert r.returncode == 0 and "--noise-levels" in r.stdout
    out = tmp_path / "abl"
    r = lexibench("ablate", "--suite", "tiny", "--ablation", str(ablation), "--noise-levels", "0.001,0.2",
                  "--out", str(out), "--quiet", env=td_env)
    assert r.returncode == 0, r.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert [a["name"] for a in manifest["config"]["arms"]] == ["oracle", "oracle noise 0.001", "oracle noise 0.2"]
    ablation.write_text("name: other\narms:\n  - {name: unreachable, backbone: unreachable}\n")
    r = lexibench("ablate", "--suite", "tiny", "--ablation", str(ablation), "--noise-levels", "0.1",
                  "--out", str(tmp_path / "x"), "--quiet", env=td_env)
    assert r.returncode != 0 and "this ablation has none" in r.stderr and "Traceback" not in r.stderr


def test_a_run_begun_when_arms_carried_a_lexicon_flag_resumes(td_env, tmp_path):
    """Manifests written before arms dropped their ``lexicon`` flag hash it into the config
    digest and name the default run directory after it; such a run resumes, not restarts."""
    import hashlib

    write_suite(tmp_path / "suites", episodes=2, seeds=(0,))
    env = {**td_env, "LEXIBENCH_RESULTS": str(tmp_path / "results")}
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--quiet", env=env)
    assert r.returncode == 0, r.stderr
    (run,) = (tmp_path / "results").iterdir()
    manifest = json.loads((run / "manifest.json").read_text())
    config = manifest["config"]
    for arm in config["arms"]:
        arm["lexicon"] = False
    legacy = hashlib.sha256(json.dumps(config, sort_keys=True, separators=(",", ":"), default=str).encode()).hexdigest()
    manifest["config_digest"] = legacy
    old = run.with_name(run.name[:-8] + legacy[:8])
    (run / "manifest.json").write_text(json.dumps(manifest))
    lines = (run / "episodes.jsonl").read_text().splitlines(keepends=True)
    (run / "episodes.jsonl").write_text("".join(lines[:-2]))  # as if stopped before its last two episodes
    run.rename(old)
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--quiet", "--resume", env=env)
    assert r.returncode == 0, r.stderr
    assert [p.name for p in (tmp_path / "results").iterdir()] == [old.name]
    back = json.loads((old / "manifest.json").read_text())
    assert back["status"] == "complete" and back["completed"] == len(lines) and back["config_digest"] == legacy
    assert len(_records(old)) == len(lines)


def test_third_party_lines_go_to_the_log_and_lexibench_warnings_to_the_terminal(tmp_path, capsys):
    """capture() takes the dependencies' log lines off the terminal but keeps lexibench's own
    (its plugins' included) on it."""
    import logging

    from lexibench import thirdparty

    root = logging.getLogger()
    saved = list(root.handlers)
    log = tmp_path / "third_party.log"
    handler = thirdparty.capture(log)
    try:
        logging.getLogger("toppra.algorithm").warning("A numerical error occurs")
        logging.getLogger("lexibench_plugins.planners.openai_planner").warning(
            "PLAN failed: endpoint http://user:sk-URL-4444@127.0.0.1:8765/v1 down")
        logging.getLogger("toppra.x").warning("retrying http://u:sk-URL-5555@h/v1")
    finally:
        thirdparty.release(handler)
        for h in list(root.handlers):
            if h not in saved:
                root.removeHandler(h)
    err = capsys.readouterr().err
    assert "PLAN failed" in err and "numerical error" not in err
    text = log.read_text()
    assert "numerical error" in text and "PLAN failed" not in text
    assert "sk-URL" not in err + text and "http://***@127.0.0.1:8765/v1" in err  # credentials scrubbed


def test_a_run_says_when_episodes_ended_in_an_exception(td_env, tmp_path):
    write_suite(tmp_path / "suites", episodes=1, seeds=(0,))
    r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--backbone-option", "fail_every=1",
                  "--out", str(tmp_path / "run"), env=td_env)
    assert r.returncode == 0, r.stderr
    assert "episode(s) run ended in an exception" in r.stderr and "traceback" in r.stderr

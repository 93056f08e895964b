"""Fault injection: a policy that raises, returns NaN, non-actions or out-of-workspace poses,
hangs (in Python or with signals masked, as native code would) and kills its own worker, in a
share of the episodes. The run completes, each faulted episode's record carries its reason,
and every other record equals the clean run's."""

import json

import pytest

from lexibench.store import TIMING_FIELDS, read_records

from .helpers import lexibench, write_suite

# not part of a record's outcome: who ran it and the arm's name (the backbones differ)
_NOT_COMPARED = set(TIMING_FIELDS) | {"arm", "worker"}


def _by_key(run_dir):
    recs = read_records(run_dir / "episodes.jsonl")
    assert len({r["key"] for r in recs}) == len(recs)
    return {r["key"]: r for r in recs}


def _outcome(record):
    return {k: v for k, v in record.items() if k not in _NOT_COMPARED}


def _run(td_env, out, backbone, *extra):
    return lexibench("run", "--suite", "tiny", "--backbone", backbone, *extra, "--out", str(out), "--quiet",
                     env=td_env, timeout=300)


def _check_faulted_run(faulty, clean, faults, share):
    from lexibench_testdouble import FAULTS, fault_for

    seen = set()
    for key, rec in faulty.items():
        fault = fault_for(rec["env_seed"], share, faults)
        if fault is None:
            assert _outcome(rec) == _outcome(clean[key]), key
            continue
        seen.add(fault)
        assert rec["success"] is False and rec["reason"] == FAULTS[fault], (fault, rec)
        if fault in ("raise", "nan", "not_action"):
            expected = {"raise": "RuntimeError: injected policy failure", "nan": "position must be finite",
                        "not_action": "returned dict, not a KeyframeAction"}[fault]
            assert expected in rec["error"] and rec["keyframes"] == 0, rec
        elif fault == "outside":
            assert rec["keyframes"] == 1 and rec["steps"][0]["status"] == "unreachable"
        elif fault == "hang":
            assert rec["stage"] == "policy" and "time limit of 2 s" in rec["error"], rec
        elif fault == "native_hang":
            assert "did not answer" in rec["error"] and "was killed" in rec["error"], rec
        elif fault == "kill":
            assert rec["attempts"] == 3, rec
    return seen


def test_faults_in_a_share_of_episodes_leave_the_rest_of_the_run_untouched(td_env, tmp_path):
    from lexibench_testdouble import FAULTS

    write_suite(tmp_path / "suites", episodes=8, seeds=(0, 1))  # 32 episodes: every fault, 14 clean
    share, faults = 0.5, list(FAULTS)
    clean, faulty = tmp_path / "clean", tmp_path / "faulty"
    r = _run(td_env, clean, "oracle", "--workers", "2")
    assert r.returncode == 0, r.stderr
    r = _run(td_env, faulty, "faulty", "--backbone-option", f"share={share}", "--workers", "2",
             "--episode-timeout", "2")
    assert r.returncode == 0, r.stderr
    a, b = _by_key(faulty), _by_key(clean)
    assert set(a) == set(b) and len(a) == 32
    seen = _check_faulted_run(a, b, faults, share)
    assert seen == set(FAULTS), f"this plan does not exercise {set(FAULTS) - seen}"
    manifest = json.loads((faulty / "manifest.json").read_text())
    assert manifest["status"] == "complete" and manifest["episode_timeout_s"] == 2


def test_in_one_process_a_hang_is_interrupted_and_the_run_goes_on(td_env, tmp_path):
    """The serial executor (one worker) has no driver to kill a worker: the in-process limit
    interrupts Python-level hangs; faults that take the process down need --workers 2+."""
    faults = ["raise", "nan", "not_action", "outside", "hang"]
    write_suite(tmp_path / "suites", episodes=4, seeds=(0,))
    clean, faulty = tmp_path / "clean", tmp_path / "faulty"
    assert _run(td_env, clean, "oracle", "--workers", "1").returncode == 0
    r = _run(td_env, faulty, "faulty", "--backbone-option", "share=0.75", "--backbone-option",
             f"faults={','.join(faults)}", "--workers", "1", "--episode-timeout", "2")
    assert r.returncode == 0, r.stderr
    seen = _check_faulted_run(_by_key(faulty), _by_key(clean), faults, 0.75)
    assert "hang" in seen and len(seen) >= 3


@pytest.mark.parametrize("value", ["-1", "soon"])
def test_a_bad_episode_timeout_is_one_line(td_env, tmp_path, value):
    write_suite(tmp_path / "suites", episodes=1, seeds=(0,))
    r = _run(td_env, tmp_path / "run", "oracle", "--episode-timeout", value)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "--episode-timeout" in r.stderr
    assert not (tmp_path / "run").exists()

"""The Ray executor on a real local Ray cluster (loopback, 2 CPUs)."""

import os
import signal

import pytest

pytest.importorskip("ray")

from lexibench.evaluate import evaluate
from lexibench.protocol import ArmConfig, RunConfig
from lexibench.ray_executor import RayExecutor
from lexibench.store import read_records
from lexibench.suite import load_suite_file

from .helpers import lexibench, write_suite
from .test_runs import _strip

pytestmark = pytest.mark.slow


def test_ray_records_equal_the_process_pool_records(td_env, tmp_path):
    write_suite(tmp_path / "suites", episodes=4)
    outs = {}
    for kind in ("local", "ray"):
        out = tmp_path / kind
        r = lexibench("run", "--suite", "tiny", "--backbone", "oracle", "--backbone-option", "noise=0.015",
                      "--workers", "2", "--executor", kind, "--out", str(out), "--quiet", env=td_env, timeout=300)
        assert r.returncode == 0, r.stderr
        outs[kind] = _strip(read_records(out / "episodes.jsonl"))
    assert outs["ray"] == outs["local"] and len(outs["ray"]) == 24


def test_killing_a_ray_worker_mid_run_loses_nothing(td_env, tmp_path):
    suite = load_suite_file(write_suite(tmp_path / "suites", episodes=6))
    config = RunConfig(suite=suite, seeds=suite.seeds, episodes=6, simulator="testdouble",
                       arms=[ArmConfig("oracle", "oracle", {"noise": 0.015, "delay": 0.05})])
    executor = RayExecutor(workers=2)
    killed = []

    def kill_one(record):
        if len(killed) == 0 and record and len(executor.worker_pids()) == 2:
            pid = sorted(executor.worker_pids().values())[0]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    out = tmp_path / "killed"
    summary = evaluate(config, out, workers=2, show_progress=False, executor=executor, on_record=kill_one)
    assert killed
    recs = read_records(out / "episodes.jsonl")
    assert summary.completed == len(recs) == 36 and len({r["key"] for r in recs}) == 36
    assert not [r for r in recs if r["reason"] == "worker_crashed"]  # the lost episode was retried
    # and the records are those of an undisturbed serial run
    ref = tmp_path / "ref"
    evaluate(config, ref, show_progress=False)
    assert _strip(recs) == _strip(read_records(ref / "episodes.jsonl"))

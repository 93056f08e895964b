"""The worked example of CONTRIBUTING.md: a backbone plugin in its own package, pip-installed."""

import json
import os
import subprocess
import sys
from pathlib import Path

from .helpers import lexibench, write_suite

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "lexibench-example-backbone"


def test_third_party_backbone_installs_registers_and_runs(td_env, tmp_path):
    target = tmp_path / "site3p"
    r = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
                        "--disable-pip-version-check", "--target", str(target), str(EXAMPLE)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    env = dict(td_env, PYTHONPATH=os.pathsep.join([str(target), td_env["PYTHONPATH"]]),
               LEXIBENCH_PLUGINS="testdouble,topgrasp")
    r = lexibench("plugins", "--json", env=env)
    info = {p["name"]: p for p in json.loads(r.stdout)}
    assert info["topgrasp"]["version"] == "0.1.0"
    assert info["topgrasp"]["distribution"] == "lexibench-example-backbone"
    assert info["topgrasp"]["registered"] == {"backbone": ["topgrasp"]}
    write_suite(tmp_path / "suites", episodes=2, seeds=(0,))
    out = tmp_path / "run"
    r = lexibench("run", "--suite", "tiny", "--tasks", "reach", "--backbone", "topgrasp", "--out", str(out),
                  "--json", env=env)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["completed"] == 2 and summary["per_task"][0]["mean"] == 100.0

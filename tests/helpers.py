"""Helpers shared by the tests."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import yaml


def write_suite(directory: Path, name: str = "tiny", episodes: int = 4, seeds=(0, 1, 2), tasks=None) -> Path:
    """A small suite for the test double."""
    tasks = tasks or [
        {"name": "reach", "sim_task": "Reach-v0", "split": "seen", "instruction": "reach the red point",
         "variations": ["touch the red point"], "max_keyframes": 3},
        {"name": "grasp", "sim_task": "Grasp-v0", "split": "unseen", "instruction": "grasp the red point",
         "max_keyframes": 3},
    ]
    p = directory / f"{name}.yaml"
    p.write_text(yaml.safe_dump({"name": name, "simulator": "testdouble", "seeds": list(seeds),
                                 "episodes": episodes, "tasks": tasks}, sort_keys=False))
    return p


def lexibench(*args: str, env=None, timeout: float = 120, cwd=None) -> subprocess.CompletedProcess:
    """Run the real command line in a subprocess."""
    return subprocess.run([sys.executable, "-m", "lexibench", *args], env=env, capture_output=True, text=True,
                          timeout=timeout, cwd=cwd)


def real_demos(tmp_path_factory) -> Path:
    """Real expert demos of ``close_drawer`` (2): ``$LEXIBENCH_ATOMACTION_DEMOS`` when set,
    else collected here with the scripted expert (about half a minute)."""
    env = os.environ.get("LEXIBENCH_ATOMACTION_DEMOS")
    if env:
        return Path(env)
    out = tmp_path_factory.mktemp("demos")
    r = subprocess.run([sys.executable, "-m", "lexibench", "demos", "collect", "--suite", "atomaction", "--task",
                        "close_drawer", "--per-task", "2", "--out", str(out)], capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    return out

"""The architecture holds: the plugins' import layering (import-linter) and the lint rule set (ruff)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent


def _tool(name: str) -> str:
    path = BIN / name
    if not path.exists():
        pytest.fail(f"{name} is not installed in this environment (pip install -e '.[dev]')")
    return str(path)


def _lint_imports(cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([_tool("lint-imports"), "--no-cache"], cwd=cwd, capture_output=True, text=True,
                          timeout=300, env=env)


def test_the_import_contracts_hold():
    r = _lint_imports(ROOT)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "Contracts: 2 kept, 0 broken." in r.stdout


def test_a_planted_upward_import_breaks_the_contract(tmp_path):
    # a copy of both packages with one upward import: the simulator plugin importing the lexicon
    shutil.copytree(ROOT / "lexibench", tmp_path / "lexibench", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(ROOT / "plugins", tmp_path / "lexibench_plugins", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    (tmp_path / "lexibench_plugins" / "maniskill" / "planted.py").write_text(
        "def upward():\n    from lexibench_plugins.lexicon import codes\n\n    return codes\n")
    env = {"PATH": str(BIN), "PYTHONPATH": str(tmp_path), "HOME": str(tmp_path)}
    r = _lint_imports(tmp_path, env)
    assert r.returncode != 0
    assert "lexibench_plugins.maniskill.planted -> lexibench_plugins.lexicon.codes" in r.stdout.replace("\n", " ")


def test_ruff_finds_nothing():
    r = subprocess.run([_tool("ruff"), "check", "--no-cache", "lexibench", "plugins", "tests", "benchmarks", "scripts",
                        "examples"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-3000:]


def test_no_plugin_imports_another_rooms_private_names():
    # import-linter checks modules; names are checked here: a leading underscore is private
    # to its module, so no other plugin room and no plugin importing the core may take one
    import re

    pattern = re.compile(r"from (lexibench(?:_plugins)?(?:\.[a-z_0-9]+)+) import ([^\n(]+|\([^)]*\))")
    found = []
    for path in sorted((ROOT / "plugins").rglob("*.py")):
        room = path.relative_to(ROOT / "plugins").parts[0]
        for module, names in pattern.findall(path.read_text()):
            mine = module.startswith(f"lexibench_plugins.{room}")
            private = [n.strip() for n in re.split(r"[,\s()]+", names) if n.strip().startswith("_")]
            if private and not mine:
                found.append(f"{path.relative_to(ROOT)}: from {module} import {', '.join(private)}")
    assert not found, "\n".join(found)

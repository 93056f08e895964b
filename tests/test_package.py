"""lexibench is a real package: a wheel built from the checkout, installed outside it, finds
its suites and plugins and runs the smoke suite from an empty directory."""

from __future__ import annotations

import json
import site
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _sh(*cmd, cwd=None, env=None, timeout=600):
    r = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, (cmd, r.stdout[-2000:], r.stderr[-2000:])
    return r


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A fresh venv holding the wheel (not editable); its dependencies come from this
    environment's site-packages through a path entry (whose .pth files, among them the
    editable checkout's, are not processed)."""
    import shutil

    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"  # a clean copy: building in the checkout would leave (and later pack) a stale build/
    junk = shutil.ignore_patterns("__pycache__", "*.egg-info", "build")
    for name in ("lexibench", "plugins"):
        shutil.copytree(ROOT / name, src / name, ignore=junk)
    for name in ("pyproject.toml", "setup.py", "README.md"):
        shutil.copy(ROOT / name, src / name)
    _sh(sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index", "-q",
        "-w", tmp / "dist", src)
    wheels = sorted((tmp / "dist").glob("lexibench-*.whl"))
    assert len(wheels) == 1
    _sh(sys.executable, "-m", "venv", "--without-pip", tmp / "venv")
    py = tmp / "venv" / "bin" / "python"
    purelib = Path(_sh(py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])").stdout.strip())
    _sh(sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "-q", "--target", purelib, wheels[0])
    deps = [p for p in site.getsitepackages() + [sysconfig.get_paths()["purelib"]] if Path(p).is_dir()]
    (purelib / "zz-lexibench-test-deps.pth").write_text("\n".join(dict.fromkeys(deps)) + "\n")
    (tmp / "empty").mkdir()
    return tmp, py, wheels[0]


def test_the_wheel_ships_the_suites(installed):
    import zipfile

    _, _, wheel = installed
    names = zipfile.ZipFile(wheel).namelist()
    for f in ("lexibench/suites/smoke.yaml", "lexibench/suites/rlbench26.yaml",
              "lexibench/suites/references/table1_main.yaml", "lexibench/suites/ablations/table2.yaml",
              "lexibench_plugins/maniskill/plugin.py"):
        assert f in names, f


def test_the_installed_package_lists_its_suites_and_plugins_from_an_empty_directory(installed):
    tmp, py, _ = installed
    where = _sh(py, "-c", "import lexibench, lexibench_plugins; print(lexibench.__file__, lexibench_plugins.__file__)",
                cwd=tmp / "empty").stdout
    assert str(ROOT) not in where and str(tmp / "venv") in where  # the wheel, not the checkout
    listed = _sh(py, "-m", "lexibench", "suites", cwd=tmp / "empty").stdout
    assert all(s in listed for s in ("smoke", "seen", "unseen", "rlbench26", "atomaction"))
    plugins = json.loads(_sh(py, "-m", "lexibench", "plugins", "--json", cwd=tmp / "empty").stdout)
    assert {p["name"] for p in plugins} >= {"maniskill", "backbones", "lexicon", "planners"}


@pytest.mark.slow
def test_the_installed_package_runs_the_smoke_suite(installed):
    tmp, py, _ = installed
    out = tmp / "empty" / "run"
    _sh(py, "-m", "lexibench", "run", "--suite", "smoke", "--backbone", "expert", "--seeds", "0", "--episodes", "1",
        "--workers", "1", "--out", out, "--quiet", cwd=tmp / "empty", timeout=900)
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(records) == 3 and sum(r["success"] for r in records) >= 2, [r["reason"] for r in records]

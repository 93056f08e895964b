"""Shared fixtures: the test-double plugin installed through a real entry point."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = Path(__file__).resolve().parent / "fixtures"


def _write_dist(site: Path) -> None:
    dist = site / "lexibench_testdouble-0.0.1.dist-info"
    dist.mkdir(parents=True, exist_ok=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: lexibench-testdouble\nVersion: 0.0.1\n")
    (dist / "entry_points.txt").write_text("[lexibench]\ntestdouble = lexibench_testdouble\n")
    (site / "lexibench_testdouble.py").write_text((FIXTURES / "testdouble" / "lexibench_testdouble.py").read_text())


@pytest.fixture(scope="session")
def testdouble_site(tmp_path_factory) -> Path:
    """A site directory holding the test-double plugin as an installed distribution."""
    site = tmp_path_factory.mktemp("site")
    _write_dist(site)
    return site


@pytest.fixture
def td_env(testdouble_site, tmp_path, monkeypatch):
    """Environment for in-process and subprocess runs that see only the test double."""
    monkeypatch.syspath_prepend(str(testdouble_site))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(testdouble_site), os.environ.get("PYTHONPATH", "")]))
    monkeypatch.setenv("LEXIBENCH_PLUGINS", "testdouble")
    monkeypatch.setenv("LEXIBENCH_SUITE_PATH", str(tmp_path / "suites"))
    monkeypatch.setenv("LEXIBENCH_RESULTS", str(tmp_path / "results"))
    (tmp_path / "suites").mkdir()
    from lexibench import plugins

    plugins._REGISTRY = None
    yield dict(os.environ)
    plugins._REGISTRY = None




def pytest_collection_modifyitems(config, items):
    """Slow end-to-end tests run in CI (CI=true) or with LEXIBENCH_SLOW=1; skipped otherwise."""
    if os.environ.get("CI") == "true" or os.environ.get("LEXIBENCH_SLOW") == "1":
        return
    skip = pytest.mark.skip(reason="slow: set LEXIBENCH_SLOW=1 (CI=true runs it)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(autouse=True)
def _private_zoo(request, tmp_path_factory, monkeypatch):
    """Tests see an empty model zoo unless marked ``real_zoo`` (the repository's zoo/)."""
    if "real_zoo" not in request.keywords:
        monkeypatch.setenv("LEXIBENCH_ZOO", str(tmp_path_factory.mktemp("zoo")))


@pytest.fixture(autouse=True)
def _serial_by_default(monkeypatch):
    """``--workers auto`` resolves to one worker in tests unless a test sets LEXIBENCH_WORKERS."""
    monkeypatch.setenv("LEXIBENCH_WORKERS", "1")

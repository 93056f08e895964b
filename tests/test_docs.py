"""The documentation is for users: no machine-local paths and no numbered-session diary, in
docs, code or tests; the measured results live in docs/results.md."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# built by concatenation, so this file does not match itself
LOCAL_PATH = re.compile("(?<![A-Za-z0-9_.])/" + "(work|root|home)/")
DIARY = re.compile(r"\b[Ss]ession" + r"s? \d+")


def _files():
    docs = [ROOT / "README.md", ROOT / "CONTRIBUTING.md", *sorted((ROOT / "docs").rglob("*.md"))]
    code = [p for d in ("lexibench", "plugins", "tests", "benchmarks", "scripts", "examples", "zoo")
            for p in sorted((ROOT / d).rglob("*")) if p.suffix in (".py", ".sh", ".md", ".yaml", ".toml", ".json")]
    return docs + code + [ROOT / "Makefile", ROOT / "pyproject.toml", ROOT / ".ci" / "run"]


def test_no_machine_local_paths_and_no_session_diary():
    found = []
    for p in _files():
        for i, line in enumerate(p.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            if LOCAL_PATH.search(line) or DIARY.search(line):
                found.append(f"{p.relative_to(ROOT)}:{i}: {line.strip()[:100]}")
    assert not found, "\n".join(found[:40])


def test_results_page_gives_a_command_for_its_measurements():
    text = (ROOT / "docs" / "results.md").read_text()
    assert "## The model zoo" in text and "lexibench " in text
    assert text.count("```") >= 2  # commands in code blocks

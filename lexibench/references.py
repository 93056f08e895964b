"""Published reference numbers (``lexibench/suites/references/*.yaml``), printed beside a run.

These are the paper's RLBench numbers, transcribed; lexibench did not produce them, and
its ManiSkill counterparts of the tasks are not the RLBench tasks, so they are shown as a
labelled reference, never mixed into a run's statistics.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from .errors import LexibenchError
from .report import GROUP_TITLES, fmt_ms
from .suite import suite_dirs


def reference_files() -> dict[str, Path]:
    """Reference name -> file, from every lexibench/suites/references/ directory."""
    found: dict[str, Path] = {}
    for d in suite_dirs():
        for f in sorted((d / "references").glob("*.yaml")):
            found.setdefault(f.stem, f)
    return found


def load_reference(name: str) -> dict[str, Any]:
    """One reference table by name (file stem)."""
    files = reference_files()
    if name not in files:
        raise LexibenchError(f"unknown reference {name!r} (available: {', '.join(sorted(files)) or 'none'})")
    return yaml.safe_load(files[name].read_text())


def _pair(v: Any) -> tuple[float | None, float | None]:
    if v is None:
        return None, None
    return v[0], v[1]


def reference_rows(ref: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of a reference table, whatever its kind."""
    kind = ref["kind"]
    if kind in ("main", "ablation"):
        groups = [g for g in ("unseen", "seen", "overall") if any(g in m["groups"] for m in ref["methods"])]
        header = ["Method"] + [GROUP_TITLES[g] for g in groups]
        rows = [[m["method"]] + [fmt_ms(*_pair(m["groups"].get(g))) if m["groups"].get(g) else "-" for g in groups]
                for m in ref["methods"]]
        return header, rows
    if kind == "per_task":
        header = ["Task"] + [m["method"] for m in ref["methods"]]
        rows = [[t] + [fmt_ms(*_pair(m["tasks"].get(t)), 1) for m in ref["methods"]] for t in ref["tasks"]]
        rows.append(["Avg."] + [fmt_ms(*_pair(m.get("avg")), 1) for m in ref["methods"]])
        return header, rows
    if kind == "diagnostic":
        header = ["Task"] + [m["method"] for m in ref["methods"]]
        rows = [[t] + [f"{m['tasks'][t]['full']:.1f} / {m['tasks'][t]['atomic']:.1f}" if t in m["tasks"] else "-"
                       for m in ref["methods"]] for t in ref["tasks"]]
        return header, rows
    raise LexibenchError(f"reference {ref.get('name')!r} has unknown kind {kind!r}")


def render_reference(name: str, fmt: str = "simple") -> str:
    """A reference table as text, with its source label."""
    from tabulate import tabulate

    ref = load_reference(name)
    header, rows = reference_rows(ref)
    title = f"Reference: {ref.get('title', name)} -- published RLBench numbers, not measured by lexibench"
    return f"{title}\n{tabulate(rows, header, tablefmt=fmt, disable_numparse=True)}\n"

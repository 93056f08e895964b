"""The boundary-override file: manual refinement of demos the phase-count prior could not fix
(paper, Appendix "Dataset Construction and Annotation Pipeline", "Phase-count checking and
refinement").

Format: a YAML list, one mapping per demo::

    # boundaries: the start frame of every phase after the first (frames of the demo's
    # dense state); a demo with N phases has N-1 of them, strictly increasing.
    - {task: open_drawer, env_seed: 123, boundaries: [40, 95]}
    - {task: close_jar, env_seed: 77, boundaries: [54, 73, 94, 131, 142], expected: 6, detected: 5}

``task`` is the suite's task name (the demo file's name), ``env_seed`` the demo's env seed.
The informational keys :data:`INFO_KEYS` (what :func:`write_mismatch_list` adds: the expected
and detected counts, the demo's index in its file, its variation, a note) are accepted and
ignored, so the mismatch list a build writes can be edited in place and fed back. Any other
key, a missing or mistyped field, unsorted boundaries or a demo listed twice is an error.
An empty file (or ``[]``) holds no overrides.
"""

from __future__ import annotations

import numbers
from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml

from lexibench import atomic
from lexibench.errors import LexibenchError
from lexibench.textfile import read_yaml

#: Keys an entry may carry besides task / env_seed / boundaries (ignored when loading).
INFO_KEYS = ("expected", "detected", "episode", "variation", "phases", "note")

_HEADER = """\
# Demos whose segmentation still mismatches the phase-count prior after the retries.
# Each entry holds the detected boundaries (start frame of every phase after the first);
# edit them to the right frames (a demo with `expected` phases needs expected-1 of them)
# and pass this file back with --overrides. Format: plugins/lexicon/dataset/overrides.py.
"""


def _entry_error(path: Path, index: int, what: str) -> LexibenchError:
    return LexibenchError(f"{path}: entry {index}: {what}")


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def load_overrides(path: str | Path) -> dict[tuple[str, int], list[int]]:
    """Read an override file: ``(task, env_seed) -> boundary frames``.

    Raises :class:`LexibenchError` (one line naming the file and the entry) on a missing,
    unreadable or malformed file.
    """
    path = Path(path)
    data = read_yaml(path, "override file")
    if data is None:
        return {}
    if not isinstance(data, list):
        raise LexibenchError(f"{path}: expected a list of {{task, env_seed, boundaries}} entries, "
                             f"got {type(data).__name__}")
    out: dict[tuple[str, int], list[int]] = {}
    for i, entry in enumerate(data):
        if not isinstance(entry, Mapping):
            raise _entry_error(path, i, f"expected a mapping with task, env_seed, boundaries, got {entry!r}")
        unknown = sorted(str(k) for k in entry if k not in ("task", "env_seed", "boundaries", *INFO_KEYS))
        if unknown:
            raise _entry_error(path, i, f"unknown key(s) {', '.join(unknown)}")
        task = entry.get("task")
        if not isinstance(task, str) or not task:
            raise _entry_error(path, i, f"task must be a non-empty string, got {task!r}")
        seed = entry.get("env_seed")
        if not _is_int(seed):
            raise _entry_error(path, i, f"env_seed must be an integer, got {seed!r}")
        bounds = entry.get("boundaries")
        if not isinstance(bounds, list) or not all(_is_int(b) for b in bounds):
            raise _entry_error(path, i, f"boundaries must be a list of frame numbers, got {bounds!r}")
        if any(b <= 0 for b in bounds) or any(y <= x for x, y in zip(bounds, bounds[1:])):
            raise _entry_error(path, i, f"boundaries must be strictly increasing frames >= 1, got {bounds}")
        key = (task, int(seed))
        if key in out:
            raise _entry_error(path, i, f"{task} env_seed {seed} is listed twice")
        out[key] = [int(b) for b in bounds]
    return out


def write_mismatch_list(path: str | Path, rows: Iterable[Mapping[str, Any]]) -> None:
    """Write the demos that still mismatch as an override file (atomically).

    Each row needs ``task``, ``env_seed`` and ``boundaries`` (the detected ones); the keys
    of :data:`INFO_KEYS` are kept when present, others dropped. The result loads back with
    :func:`load_overrides`.
    """
    path = Path(path)
    entries = []
    for row in rows:
        try:
            e: dict[str, Any] = {"task": str(row["task"]), "env_seed": int(row["env_seed"]),
                                 "boundaries": [int(b) for b in row["boundaries"]]}
        except (KeyError, TypeError, ValueError) as exc:
            raise LexibenchError(f"mismatch row {dict(row)!r} lacks task/env_seed/boundaries ({exc})") from None
        for k in INFO_KEYS:
            if k in row and row[k] is not None:
                v = row[k]
                if isinstance(v, (list, tuple)):
                    e[k] = [str(x) for x in v]
                elif isinstance(v, numbers.Integral) and not isinstance(v, bool):
                    e[k] = int(v)  # numpy integers too: safe_dump only writes builtins
                else:
                    e[k] = str(v)
        entries.append(e)
    lines = [_HEADER]
    for e in entries:
        lines.append("- " + yaml.safe_dump(e, default_flow_style=True, sort_keys=False, width=10_000).strip() + "\n")
    if not entries:
        lines.append("[]\n")
    atomic.write_text(path, "".join(lines))

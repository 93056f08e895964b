"""The AtomAction dataset (issue 5): demonstrations cut into atomic-action segments.

- :mod:`.segment` / :mod:`.overrides`: the paper's four-stage rule-based segmenter, the
  phase-count prior and the boundary-override file.
- :mod:`.describe`: the eight phase-level descriptions per segment.
- :mod:`.build`: ``lexibench dataset build`` (demos -> HDF5 shards + index + statistics),
  :mod:`.store` the on-disk layout, :mod:`.normalize` the 39-D preprocessing.
- :mod:`.loader`: :class:`AtomActionDataset` (a torch Dataset) and :func:`collate`.
- :mod:`.stats` and :mod:`.granularity`: ``dataset stats`` and ``dataset granularity``.

See ``docs/dataset.md``. Importing this package imports nothing heavy: ``AtomActionDataset``,
``collate`` and ``LABEL_NAMES`` are resolved on first access (torch loads then).
"""

from __future__ import annotations

from typing import Any

_LAZY = {"AtomActionDataset": "loader", "collate": "loader", "label_names": "loader", "build_dataset": "build"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        module = importlib.import_module(f"{__name__}.{_LAZY[name]}")
        return getattr(module, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

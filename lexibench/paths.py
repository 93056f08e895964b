"""Where lexibench keeps what it builds, in one place.

- **Artifacts** (demos, datasets, codebooks, adapters, trained policies, caches):
  ``$LEXIBENCH_ARTIFACTS``; else ``artifacts/`` of the checkout when lexibench runs from one
  (an editable install); else the user cache, ``$XDG_CACHE_HOME/lexibench`` (default
  ``~/.cache/lexibench``). Never the current directory.
- **The model zoo**: ``$LEXIBENCH_ZOO``, else ``zoo/`` of the checkout (:mod:`lexibench.zoo`).
- **Run directories** by default: ``$LEXIBENCH_RESULTS`` or ``./results``
  (:func:`lexibench.evaluate.results_root`): results belong to the user's working directory.
"""

from __future__ import annotations

import os
from pathlib import Path


def checkout_root() -> Path | None:
    """The source checkout lexibench runs from (the folder holding ``pyproject.toml`` beside
    the ``lexibench`` package), or None for an installed wheel."""
    root = Path(__file__).resolve().parent.parent
    return root if (root / "pyproject.toml").is_file() and (root / "lexibench" / "__init__.py").is_file() else None


def artifacts_root() -> Path:
    """The artifacts root (see the module docstring)."""
    env = os.environ.get("LEXIBENCH_ARTIFACTS")
    if env:
        return Path(env)
    root = checkout_root()
    if root is not None:
        return root / "artifacts"
    cache = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(cache) / "lexibench"

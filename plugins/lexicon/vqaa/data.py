"""Where VQAA gets its segments: the AtomAction dataset (issue 5) or the synthetic generator.

The AtomAction dataset module ``lexibench_plugins.lexicon.dataset`` is expected to provide
``AtomActionDataset(dataset_dir, split=...)``, a torch ``Dataset`` whose items are dicts with
``x`` (T, 39) normalized float32, ``start_image``/``end_image`` (3, H, W) in [0, 1], ``label`` (int)
and ``task`` (str), optionally ``label_names`` and ``normalization`` attributes (the statistics,
or a reference to them, that a checkpoint records).
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from lexibench.errors import LexibenchError

DATASET_MODULE = "lexibench_plugins.lexicon.dataset"


def load_segments(dataset_dir: str | Path, split: str = "train", **options: Any):
    """The AtomAction segments under ``dataset_dir`` as a torch Dataset (see the module docstring)."""
    try:
        module = importlib.import_module(DATASET_MODULE)
    except ModuleNotFoundError as exc:
        if exc.name not in (DATASET_MODULE, DATASET_MODULE.rsplit(".", 1)[0]):
            raise
        module = None
    cls = getattr(module, "AtomActionDataset", None) if module is not None else None
    if cls is None:
        raise LexibenchError("AtomAction dataset loader not available yet (issue 5); "
                             "use --synthetic for synthetic segments")
    path = Path(dataset_dir)
    if not path.exists():
        raise LexibenchError(f"dataset directory {path} does not exist")
    return cls(path, split=split, **options)


def synthetic_segments(n: int = 512, image_size: int = 128, images: bool = True, seed: int = 0):
    """Synthetic segments (see :mod:`.synthetic`)."""
    from .synthetic import SyntheticSegments

    return SyntheticSegments(n=n, image_size=image_size, images=images, seed=seed)


def dataset_normalization(dataset) -> Any:
    """The normalization statistics (or their reference) a dataset exposes, for the checkpoint."""
    for attr in ("normalization", "normalization_stats", "stats_path"):
        value = getattr(dataset, attr, None)
        if value is not None:
            return value if isinstance(value, (dict, list, str, int, float)) else str(value)
    return None

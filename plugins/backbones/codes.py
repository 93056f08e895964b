"""Per-sample action codes for ``train policy --subtask-codes`` (the LexiconVLA arm).

The code of a training keyframe is what the frozen VQAA encoder assigns to the demo segment
that keyframe executes: the dense robot state from the frame after the previous keyframe
ended to this keyframe's end (``Demo.phase_starts[k] .. Demo.keyframe_ends[k]``), turned
into the encoder's normalised 39-D input by the lexicon's featurization
(``lexibench_plugins.lexicon.dataset.normalize.Normalizer`` with the statistics the lexicon
checkpoint records). Codes come either from

- ``lexicon_conditioning``: that featurization + ``FrozenLexicon`` (hard nearest
  codewords, no noise), or
- ``load_codes_file``: an ``.npz`` with ``global_codes`` (S, d_c) and ``detail_codes``
  (S, N_d, d_c) in the sample set's order and its ``key`` (precomputed codes).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from lexibench.errors import LexibenchError

from .samples import Conditioning, SampleSet


def subtask_conditioning(samples: SampleSet, max_history: int = 25) -> Conditioning:
    """Conditioning with the subtask instructions only (codes added by the functions below)."""
    from .language import encode

    return Conditioning(subtask_embeddings=encode(samples.subtasks), max_history=max_history)


def load_codes_file(path: str | Path, samples: SampleSet, cond: Conditioning) -> Conditioning:
    """Attach precomputed codes from ``path`` (LexibenchError if they do not fit the samples)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            # either codebook may be absent (the no-global / no-detail variants), not both
            g = z["global_codes"].astype(np.float32) if "global_codes" in z else None
            d = z["detail_codes"].astype(np.float32) if "detail_codes" in z else None
            key = str(z["key"]) if "key" in z else None
    except (OSError, KeyError, ValueError) as exc:
        raise LexibenchError(f"codes file {path} is unreadable ({type(exc).__name__})") from None
    if g is None and d is None:
        raise LexibenchError(f"codes file {path} holds neither global_codes nor detail_codes")
    if key is not None and key != samples.meta.get("key"):
        raise LexibenchError(f"codes file {path} was computed for training set {key}, not {samples.meta.get('key')}")
    rows = {len(c) for c in (g, d) if c is not None}
    if rows != {len(samples)}:
        raise LexibenchError(f"codes file {path} has {sorted(rows)} rows for {len(samples)} samples")
    cond.global_codes, cond.detail_codes = g, d
    return cond


def _normalizer(lex: Any):
    """The lexicon's 39-D featurization, from the statistics (or their file) its checkpoint names."""
    from lexibench_plugins.lexicon.dataset.normalize import Normalizer, load_stats

    ref = lex.normalization
    if ref is None:
        raise LexibenchError("the lexicon checkpoint records no normalization statistics; retrain it on a dataset")
    if isinstance(ref, str):
        p = Path(ref)
        return Normalizer(load_stats(p / "normalization.json" if p.is_dir() else p))
    return Normalizer(ref)


def segment_inputs(demo: Any, k: int, normalizer: Any) -> np.ndarray:
    """(T, 39) encoder input of keyframe ``k``'s segment: the dense frames from the one after
    the previous keyframe ended to this keyframe's end."""
    start, end = int(demo.phase_starts[k]), int(demo.keyframe_ends[k])
    return normalizer({name: arr[start:end + 1] for name, arr in demo.state.items()})


def lexicon_conditioning(samples: SampleSet, lexicon_dir: str | Path, cond: Conditioning,
                         batch_size: int = 64) -> Conditioning:
    """Codes from the frozen VQAA encoder (hard nearest codewords) applied to each sample's segment."""
    from lexibench_plugins.lexicon.vqaa.api import FrozenLexicon

    from .samples import read_demos

    lex = FrozenLexicon.load(lexicon_dir)
    norm = _normalizer(lex)
    demos: list[Any] = []
    for f in samples.meta.get("files", []):
        demos.extend(read_demos(Path(f), samples.meta.get("per_task")))
    segs = [segment_inputs(demos[int(i)], int(k), norm) for i, k in zip(samples.demo_id, samples.keyframe)]
    g_all, d_all = [], []
    for i in range(0, len(segs), batch_size):
        chunk = segs[i:i + batch_size]
        t = max(len(s) for s in chunk)
        x = np.zeros((len(chunk), t, chunk[0].shape[1]), np.float32)
        m = np.zeros((len(chunk), t), bool)
        for j, s in enumerate(chunk):
            x[j, :len(s)], m[j, :len(s)] = s, True
        _, _, g, dc = lex.encode({"x": x, "mask": m})
        g_all.append(None if g is None else np.asarray(g))
        d_all.append(None if dc is None else np.asarray(dc))
    cond.global_codes = None if g_all[0] is None else np.concatenate(g_all).astype(np.float32)
    cond.detail_codes = None if d_all[0] is None else np.concatenate(d_all).astype(np.float32)
    return cond

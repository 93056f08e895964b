"""Per-sample conditioning for ``train policy --subtask-codes`` (the LexiconVLA arm); the
lexicon plugin registers this module as the backbones' code provider
(``lexibench_plugins.backbones.conditioning``).

The paper's protocol (``retrieved_conditioning``, ``train policy --adapter DIR``): the
subtask instruction of a training keyframe is worded as the planner words it
(``planner_wording``: ``planners.reference.phrase_plan`` in each of the eight description
styles, one drawn per sample and step), and its codes are what the frozen scene-aware
adapter retrieves from the observation at the subtask boundary and that instruction, as at
evaluation ("Code retrieval uses observations available at the subtask boundary, without
access to future observations").

The teacher-forced variant (no adapter): the code of a training keyframe is what the frozen
VQAA encoder assigns to the demo segment that keyframe executes: the dense robot state from
the frame after the previous keyframe ended to this keyframe's end
(``Demo.phase_starts[k] .. Demo.keyframe_ends[k]``), turned into the encoder's normalised
39-D input by the lexicon's featurization
(``lexibench_plugins.lexicon.dataset.normalize.Normalizer`` with the statistics the lexicon
checkpoint records). These codes see the future (the segment to execute), which evaluation
cannot. They come either from

- ``lexicon_conditioning``: that featurization + ``FrozenLexicon`` (hard nearest
  codewords, no noise), or
- ``load_codes_file``: an ``.npz`` with ``global_codes`` (S, d_c) and ``detail_codes``
  (S, N_d, d_c) in the sample set's order and its ``key`` (precomputed codes).

Which subtask a keyframe is conditioned on follows the scheduler (``segments="scheduled"``,
:func:`segment_samples`, the default): the step the scheduler would hold when that keyframe
is chosen, its codes retrieved at the keyframe where the step became active, and the code
history one code per earlier segment, as at evaluation (:mod:`.segmentation`).
``segments="keyframe"`` gives every keyframe its own phase.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from lexibench import atomic
from lexibench.errors import LexibenchError

from lexibench_plugins.backbones.samples import Conditioning, SampleSet


def subtask_conditioning(samples: SampleSet, max_history: int = 25) -> Conditioning:
    """Conditioning with the subtask instructions only (codes added by the functions below)."""
    from lexibench_plugins.backbones.language import encode

    return Conditioning(subtask_embeddings=encode(samples.subtasks), max_history=max_history)


def segment_samples(samples: SampleSet, cond: Conditioning, demos: list[Any], segments: str = "scheduled",
                    scheduler_options: dict[str, Any] | None = None) -> Conditioning:
    """Set ``cond.segment_step`` / ``cond.segment_start`` from the scheduler replayed on each
    demo (:func:`.segmentation.demo_segments` with ``SchedulerConfig.from_options(scheduler_options)``);
    ``segments="keyframe"`` leaves both unset (each keyframe its own phase)."""
    from .scheduler import SchedulerConfig
    from .segmentation import demo_segments, segment_starts

    check_segments(segments, scheduler_options or {})
    if segments == "keyframe":
        return cond
    used = sorted({int(i) for i in samples.demo_id})
    segs = demo_segments([demos[i] for i in used], segments,
                         config=SchedulerConfig.from_options(scheduler_options or {}))
    per_demo = {i: (steps, segment_starts(steps)) for i, steps in zip(used, segs)}  # (step, segment start) per keyframe
    row_of = {(int(i), int(k)): r for r, (i, k) in enumerate(zip(samples.demo_id, samples.keyframe))}
    step = np.zeros(len(samples), np.int64)
    start = np.zeros(len(samples), np.int64)
    for r, (i, k) in enumerate(zip(samples.demo_id, samples.keyframe)):
        steps, starts = per_demo[int(i)]
        j = min(int(k), len(steps) - 1)
        step[r] = steps[j]
        start[r] = row_of.get((int(i), int(starts[j])), r)
    cond.segment_step, cond.segment_start = step, start
    return cond


def check_segments(segments: str, scheduler_options: dict[str, Any]) -> dict[str, Any]:
    """The scheduler options a segmentation replays, validated (LexibenchError on an unknown
    key or a bad value; none go with ``keyframe``)."""
    from .scheduler import SchedulerConfig
    from .segmentation import SEGMENTS, known_scheduler_options

    if segments not in SEGMENTS:
        raise LexibenchError(f"segments must be one of {', '.join(SEGMENTS)}, not {segments!r}")
    if segments == "keyframe" and scheduler_options:
        raise LexibenchError("scheduler options shape the scheduled segments: drop them with --segments keyframe")
    SchedulerConfig.from_options(known_scheduler_options(scheduler_options))  # a bad value fails here
    return dict(scheduler_options)


def label_wording(samples: SampleSet, cond: Conditioning) -> Conditioning:
    """Under a segmentation (:func:`segment_samples`), each sample's subtask in the label
    wording: its held step's own "<label> the <object>" (``samples.subtasks``)."""
    if cond.segment_step is None:
        return cond  # each sample's own subtask_id
    row_of = {(int(i), int(k)): r for r, (i, k) in enumerate(zip(samples.demo_id, samples.keyframe))}
    cond.subtask_choice = np.asarray([[samples.subtask_id[row_of.get((int(i), int(j)), r)]]
                                      for r, (i, j) in enumerate(zip(samples.demo_id, cond.segment_step))], np.int64)
    return cond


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
    from .dataset.normalize import Normalizer, load_stats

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
                         batch_size: int = 64, demos: list[Any] | None = None) -> Conditioning:
    """Codes from the frozen VQAA encoder (hard nearest codewords) applied to each sample's
    segment; ``demos``: :func:`sample_demos` of ``samples``, when the caller has read them."""
    from .vqaa.api import FrozenLexicon

    lex = FrozenLexicon.load(lexicon_dir)
    norm = _normalizer(lex)
    demos = demos if demos is not None else sample_demos(samples)
    phases = cond.segment_step if cond.segment_step is not None else samples.keyframe  # the conditioned step
    segs = [segment_inputs(demos[int(i)], int(k), norm) for i, k in zip(samples.demo_id, phases)]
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


def planner_wording(samples: SampleSet, cond: Conditioning, demos: list[Any] | None = None) -> Conditioning:
    """Subtask instructions as the reference planner words them: for every sample, its
    keyframe's step of the reference planner's ``word_plan`` over the demo's phases and objects
    in each of the eight description styles (``describe.STYLES``; column 0 is ``short``, the
    planner's default). The paper fine-tunes the policy on the planner's subtask
    instructions; one fixed "<label> the <object>" wording (``samples.subtask_instruction``)
    leaves the planner's phrasings out of the policy's training distribution."""
    from lexibench.plugins import get_registry
    from lexibench_plugins.backbones.language import encode

    from .dataset.describe import STYLES

    # the planner plugin words its own plans (``word_plan``); taken through the registry, as
    # the wrapper takes it at evaluation, so the lexicon does not import the planners above it
    planner = get_registry().build("planner", "reference")
    demos = demos if demos is not None else sample_demos(samples)
    per_demo: dict[int, list[list[str]]] = {}  # demo -> style -> per-keyframe text
    texts: list[str] = []
    where: dict[str, int] = {}
    choice = np.zeros((len(samples), len(STYLES)), np.int64)
    phases = cond.segment_step if cond.segment_step is not None else samples.keyframe  # the conditioned step
    for row, (i, k) in enumerate(zip(samples.demo_id, phases)):
        i, k = int(i), int(k)
        if i not in per_demo:
            d = demos[i]
            instruction = samples.instructions[int(samples.instruction_id[row])]
            objects = (list(d.objects) + [""] * len(d.phases))[: len(d.phases)]
            per_demo[i] = [planner.word_plan(list(d.phases), objects, d.task, instruction, style=st)
                           for st in STYLES]
        for j, plan in enumerate(per_demo[i]):
            text = plan[k]
            if text not in where:
                where[text] = len(texts)
                texts.append(text)
            choice[row, j] = where[text]
    cond.subtask_embeddings, cond.subtask_texts = encode(texts), texts
    cond.subtask_choice = choice
    return cond


def _weights_digest(path: str | Path) -> str:
    """sha256 over the ``*.safetensors`` files of a checkpoint directory (what retrieval depends on)."""
    h = hashlib.sha256()
    for f in sorted(Path(path).glob("*.safetensors")):
        h.update(f.name.encode())
        with open(f, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 22), b""):
                h.update(block)
    return h.hexdigest()


def open_retrieval(adapter_dir: str | Path, lexicon_dir: str | Path | None = None) -> tuple[Any, Any, Path]:
    """The frozen adapter and the lexicon whose codes it retrieves (``lexicon_dir``, else the
    codebook the adapter was trained on): (adapter, FrozenLexicon, lexicon directory).
    LexibenchError when either is missing or corrupt."""
    from .adapter import load_adapter
    from .vqaa.api import FrozenLexicon

    model, meta = load_adapter(adapter_dir)
    lexicon_dir = lexicon_dir or meta.get("lexicon")
    if not lexicon_dir:
        raise LexibenchError(f"the adapter at {adapter_dir} names no codebook checkpoint; pass the lexicon")
    return model, FrozenLexicon.load(lexicon_dir), Path(lexicon_dir)


def retrieved_conditioning(samples: SampleSet, adapter_dir: str | Path, cond: Conditioning,
                           lexicon_dir: str | Path | None = None, batch_size: int = 64,
                           log: Any = lambda s: None, demos: list[Any] | None = None,
                           cache_dir: str | Path | None = None,
                           opened: tuple[Any, Any, Path] | None = None) -> Conditioning:
    """Codes as the paper's policy fine-tuning gets them: retrieved by the frozen scene-aware
    adapter from the observation at the subtask boundary (the sample's keyframe images: no
    future observation) and the subtask instruction in the planner's wording, one retrieval
    per description style; the code history of a sample is the retrieved global codes of
    its demo's earlier subtasks (in the same style). Evaluation retrieves the same way.
    Words the subtasks first (:func:`planner_wording`) unless ``cond`` already has them.
    ``opened``: what :func:`open_retrieval` returned for these directories (a caller that
    checked them before building the samples).

    With ``cache_dir`` the retrieved indices are kept in ``<cache_dir>/<key>.npz``, keyed by
    the sample set, the adapter's and the lexicon's weights and the subtask texts, so a
    resumed or repeated training does not retrieve again."""
    from .adapter import CodeRetriever

    model, lex, lexicon_dir = opened or open_retrieval(adapter_dir, lexicon_dir)
    retriever = CodeRetriever(model, lex)
    demos = demos if demos is not None else sample_demos(samples)
    if cond.subtask_choice is None:
        planner_wording(samples, cond, demos)
    texts = cond.subtask_texts
    s, k = cond.subtask_choice.shape
    cached = None
    if cache_dir is not None:
        ident = json.dumps({"samples": samples.meta.get("key"), "adapter": _weights_digest(adapter_dir),
                            "lexicon": _weights_digest(lexicon_dir), "texts": list(texts),
                            "choice": cond.subtask_choice.tolist(), "global": bool(model.config.use_global),
                            **({"segment_start": cond.segment_start.tolist()} if cond.segment_start is not None
                               else {}),
                            "detail": bool(model.config.use_detail)}, sort_keys=True)
        cached = Path(cache_dir) / f"retrieved-{hashlib.sha256(ident.encode()).hexdigest()[:16]}.npz"
        hit = _read_cached_indices(cached, s, k)
        if hit is not None:
            log(f"  retrieved codes of {s} samples: cached ({cached})")
            return _attach_indices(cond, lex, *hit)
    gi = np.zeros((s, k), np.int64) if model.config.use_global else None
    di = np.zeros((s, k, model.config.num_detail_codes), np.int64) if model.config.use_detail else None
    # one retrieval per segment, from its first sample's observation (a held subtask keeps its codes)
    first = cond.segment_start if cond.segment_start is not None else np.arange(s)
    heads = np.unique(first)
    for start in range(0, len(heads), batch_size):
        rows = heads[start:start + batch_size]
        views = [(demos[int(samples.demo_id[r])].observations, int(samples.keyframe[r])) for r in rows]
        images = [{cam: obs[cam]["rgb"][k] for cam in model.config.cameras if cam in obs} for obs, k in views]
        visual = retriever.visual_tokens(images)
        for j in range(k):
            g, d = retriever.indices(visual, [texts[int(t)] for t in cond.subtask_choice[rows, j]])
            if gi is not None:
                gi[rows, j] = g.numpy()
            if di is not None:
                di[rows, j] = d.numpy()
        log(f"  retrieved codes of {min(len(heads), start + batch_size)}/{len(heads)} segments")
    if gi is not None:
        gi = gi[first]
    if di is not None:
        di = di[first]
    if cached is not None:
        atomic.save_npz(cached, **{name: a for name, a in (("global_index", gi), ("detail_index", di))
                                   if a is not None})
    return _attach_indices(cond, lex, gi, di)


def _read_cached_indices(path: Path, s: int, k: int) -> tuple[Any, Any] | None:
    """The (global_index, detail_index) kept at ``path``, or None when absent or unreadable."""
    try:
        with np.load(path, allow_pickle=False) as z:
            gi = z["global_index"] if "global_index" in z else None
            di = z["detail_index"] if "detail_index" in z else None
    except (OSError, ValueError, KeyError, EOFError):
        return None
    if (gi is None and di is None) or any(a is not None and a.shape[:2] != (s, k) for a in (gi, di)):
        return None
    return gi, di


def _attach_indices(cond: Conditioning, lex: Any, gi: Any, di: Any) -> Conditioning:
    """Set the retrieved indices, the codebooks they index and column 0's codes on ``cond``."""
    g_book, d_book = lex.codebooks()
    cond.global_index, cond.detail_index = gi, di
    cond.global_codebook = None if gi is None else g_book.numpy().astype(np.float32)
    cond.detail_codebook = None if di is None else d_book.numpy().astype(np.float32)
    cond.global_codes = None if gi is None else cond.global_codebook[gi[:, 0]]
    cond.detail_codes = None if di is None else cond.detail_codebook[di[:, 0]]
    return cond


def sample_demos(samples: SampleSet) -> list[Any]:
    """The demos behind ``samples`` in ``demo_id`` order (the files the sample set was built from)."""
    from lexibench_plugins.backbones.samples import read_demos

    demos: list[Any] = []
    for f in samples.meta.get("files", []):
        demos.extend(read_demos(Path(f), samples.meta.get("per_task")))
    return demos


def default_lexicon_dir(variant: str = "default") -> Path:
    """Where ``train codebook`` puts a variant's codebook by default (and ``--lexicon``'s
    default for the VQAA-encoded codes): ``<artifacts>/vqaa/VARIANT``."""
    from lexibench.paths import artifacts_root

    return artifacts_root() / "vqaa" / variant


def training_conditioning(samples: SampleSet, *, adapter_dir: str | Path | None = None,
                          lexicon_dir: str | Path | None = None, codes_file: str | Path | None = None,
                          subtask_only: bool = False, wording: str = "planner", log: Any = None,
                          opened: Any = None, segments: str = "scheduled",
                          scheduler_options: dict[str, Any] | None = None,
                          cache_dir: str | Path | None = None) -> tuple[Conditioning, Any]:
    """``(Conditioning, InjectorConfig)`` of ``train policy --subtask-codes`` for ``samples``:
    codes retrieved by a frozen adapter (``adapter_dir``, the paper's protocol), precomputed
    (``codes_file``), none (``subtask_only``), or the frozen VQAA encoder's codes of each
    demo segment (teacher-forced). ``segments`` / ``scheduler_options``: which subtask each
    keyframe is conditioned on (:func:`segment_samples`); ``cache_dir``: where retrieved codes
    are kept (default ``<artifacts>/cache/retrieved-codes``)."""
    from lexibench_plugins.backbones.injector import InjectorConfig
    from lexibench_plugins.backbones.samples import artifacts_root

    log = log or (lambda line: None)
    conditioning = subtask_conditioning(samples)
    encoded = not (adapter_dir or subtask_only or codes_file)  # VQAA codes of the demo segments
    scheduled = segments != "keyframe"
    demos = sample_demos(samples) if wording == "planner" or encoded or scheduled else None  # read once
    if codes_file and scheduled:
        raise LexibenchError("precomputed codes (--codes) are per keyframe: pass --segments keyframe with them")
    segment_samples(samples, conditioning, demos, segments, scheduler_options)
    if adapter_dir:  # words the subtasks as the planner does, then retrieves their codes
        conditioning = retrieved_conditioning(samples, adapter_dir, conditioning, lexicon_dir, log=log,
                                              demos=demos, opened=opened,
                                              cache_dir=cache_dir or artifacts_root() / "cache" / "retrieved-codes")
    else:
        if wording == "planner":
            planner_wording(samples, conditioning, demos)
        else:
            label_wording(samples, conditioning)
        if codes_file:
            conditioning = load_codes_file(codes_file, samples, conditioning)
        elif encoded:
            conditioning = lexicon_conditioning(samples, lexicon_dir or default_lexicon_dir(), conditioning, demos=demos)
    g, d = conditioning.global_codes, conditioning.detail_codes
    dim = int(g.shape[-1]) if g is not None else (int(d.shape[-1]) if d is not None else 1)
    injector = InjectorConfig(code_dim=dim, num_detail=int(d.shape[1]) if d is not None else 1,
                              use_global=g is not None, use_history=g is not None, use_detail=d is not None)
    return conditioning, injector

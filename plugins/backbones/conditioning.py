"""Where ``train policy --subtask-codes`` gets its per-sample codes from.

The backbones train on codes but do not compute them: the plugin that owns the lexicon (the
built-in ``lexicon`` plugin, ``lexibench_plugins.lexicon.codes``) registers a provider when it
loads, so the dependency points from the lexicon down to the backbones and never up. A
provider is any object with

- ``open_retrieval(adapter_dir, lexicon_dir)``: open (and so validate) a frozen adapter and
  lexicon before samples are built, returning what ``training_conditioning`` takes as ``opened``;
- ``check_segments(segments, scheduler_options)``: validate a segmentation (``scheduled`` or
  ``keyframe``) and the scheduler settings it replays, returning the options to record;
- ``training_conditioning(samples, *, adapter_dir, lexicon_dir, codes_file, subtask_only,
  wording, log, opened, segments, scheduler_options)``: ``(Conditioning, InjectorConfig)``
  for a :class:`~.samples.SampleSet`.
"""

from __future__ import annotations

from typing import Any, Callable

from lexibench.errors import LexibenchError

_PROVIDER: Callable[[], Any] | None = None


def register_code_conditioning(provider: Callable[[], Any]) -> None:
    """Register the provider factory (called lazily, so registering imports nothing heavy)."""
    global _PROVIDER
    _PROVIDER = provider


def code_conditioning() -> Any:
    """The registered provider; one clear error line when no plugin registered one."""
    if _PROVIDER is None:
        raise LexibenchError("--subtask-codes needs a plugin that provides lexicon codes (the built-in `lexicon` "
                             "plugin, lexibench_plugins.lexicon); it is not loaded")
    return _PROVIDER()

"""BridgeVLA++-style backbone (``bridgevla_pp``): BridgeVLA plus an episode memory.

BridgeVLA++ augments BridgeVLA with a memory of the episode so far (the paper cites it
as "BridgeVLA with memory augmentation"; it gives no layer-level design). Here the memory
is the pooled feature (``summary``: max-pooled tokens + the tokens at the predicted point,
the vector the action heads read) of each of the last ``memory_size`` keyframes of the
episode, each projected to one extra token that the fusion Transformer attends to in both
zoom stages. Order is carried by a learned age embedding (1 = the previous keyframe).

- Inference: the memory holds the stage-2 summaries the policy itself computed at the
  episode's earlier keyframes, per side-by-side episode slot (``batch["episode_slot"]``;
  without it, row i is slot i). A slot is cleared when its observation is keyframe 0
  (the proprio's keyframe index: every episode starts there) and by :meth:`reset_episodes`.
- Training: a memory bank stores, per training sample, the (detached) summary the model
  computed the last time it saw that sample; a sample's memory is the bank entries of the
  same demo's previous keyframes (``samples.history_indices``). Entries not yet computed are
  masked out. The bank needs the sample identities: the shared training loop calls
  ``model.bind_samples(samples)`` and ``samples.make_batch`` puts ``batch["sample_index"]``;
  without them the model trains with an empty memory. Bank
  entries lag the current weights (a standard memory-bank approximation); end-to-end
  training through earlier keyframes would remove that lag at K times the cost.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Optional

import numpy as np
import torch
from torch import nn

from ..bridgevla.model import BridgeVLABackbone
from ..bridgevla.network import BridgeVLAConfig

__all__ = ["BridgeVLAPPConfig", "BridgeVLAPPBackbone", "MODEL_CLASS"]

#: Column of ``batch["proprio"]`` holding keyframe index / 10 (``samples.proprio_vector``).
KEYFRAME_FIELD = 10


@dataclass
class BridgeVLAPPConfig(BridgeVLAConfig):
    """BridgeVLA's config with a memory of the last ``memory_size`` keyframes."""

    memory_size: int = 4


class BridgeVLAPPBackbone(BridgeVLABackbone):
    """The ``bridgevla_pp`` backbone (see the module docstring)."""

    name = "bridgevla_pp"
    config_cls = BridgeVLAPPConfig
    # ``--init-from`` a BridgeVLA checkpoint: every BridgeVLA weight loads, the memory's own
    # parameters start fresh; until a training step has attended to a memory
    # (``memory_steps``) the model computes exactly what the base does
    init_bases = ("bridgevla",)
    extension_parameters = ("age_embed", "memory_steps", "net.memory_proj.")

    @classmethod
    def config_from_base(cls, base_config):
        cfg = dict(base_config)
        if not cfg.get("memory_size"):  # a BridgeVLA checkpoint (memory_size 0): the default memory
            cfg["memory_size"] = cls.config_cls.memory_size
        return cls.config_cls.from_dict(cfg)

    def __init__(self, config: BridgeVLAPPConfig, injector=None):
        if config.memory_size < 1:
            from lexibench.errors import LexibenchError

            raise LexibenchError("bridgevla_pp: memory_size must be >= 1")
        super().__init__(config, injector)
        d = config.dim
        self.age_embed = nn.Parameter(torch.zeros(config.memory_size, d))
        nn.init.normal_(self.age_embed, std=0.02)
        # training steps that attended to a non-empty memory; a model trained without the bank
        # (no sample identities) runs without memory rather than feeding untrained tokens
        self.register_buffer("memory_steps", torch.zeros((), dtype=torch.long))
        # episode memory (inference): slot -> list of (2d,) summaries, oldest first
        self._episode: list[list[torch.Tensor]] = [[]]
        # training memory bank
        self._bank: Optional[torch.Tensor] = None
        self._bank_filled: Optional[torch.Tensor] = None
        self._history: Optional[np.ndarray] = None
        self._pending: Optional[tuple[torch.Tensor, Optional[torch.Tensor]]] = None

    # ---------------------------------------------------------------- episodes

    def reset_episodes(self, n: int = 1) -> None:
        """Clear the memory and start ``n`` side-by-side episodes."""
        self._episode = [[] for _ in range(max(1, int(n)))]

    def memory_length(self, slot: int = 0) -> int:
        """Keyframes currently remembered for episode ``slot``."""
        return len(self._episode[slot]) if slot < len(self._episode) else 0

    def bind_samples(self, samples: Any) -> None:
        """Allocate the training memory bank for a sample set (demo ids and keyframe indices)."""
        from ..samples import history_indices

        self._history = history_indices(samples, self.config.memory_size)
        self._bank = torch.zeros(len(samples), 2 * self.config.dim)
        self._bank_filled = torch.zeros(len(samples), dtype=torch.bool)

    def _slots(self, batch: Mapping[str, Any]) -> list[int]:
        b = batch["points"].shape[0]
        slots = batch.get("episode_slot")
        slots = list(range(b)) if slots is None else [int(s) for s in slots]
        while len(self._episode) <= max(slots):
            self._episode.append([])
        return slots

    def _tokens(self, summaries: torch.Tensor, valid: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, M, 2d) summaries, newest LAST, + (B, M) validity (both assembled on the host) ->
        memory tokens and padding mask on the model's device."""
        device = self.age_embed.device
        empty = not bool(valid.any())  # decided on the host: an all-empty memory adds no tokens
        age = self.age_embed.flip(0)[None]  # position M-1 (newest) gets age 1
        tokens = self.net.memory_token(summaries.to(device)) + age
        pad = ~valid.to(device)
        if empty:
            return tokens[:, :0], pad[:, :0]
        return tokens, pad

    def _memory(self, batch: Mapping[str, Any], training: bool):
        m, b = self.config.memory_size, batch["points"].shape[0]
        d2 = 2 * self.config.dim
        summaries = torch.zeros(b, m, d2)
        valid = torch.zeros(b, m, dtype=torch.bool)
        banked = self._bank is not None and batch.get("sample_index") is not None
        if training or banked:  # training samples: the memory comes from the bank (if bound)
            if not banked:
                return self._tokens(summaries, valid)
            idx = batch["sample_index"]
            idx = idx.cpu() if hasattr(idx, "cpu") else idx
            prev = self._history[np.asarray(idx, dtype=np.int64)]  # (B, M) oldest first, -1 pads at the end
            for i in range(b):
                p = [int(j) for j in prev[i] if j >= 0][-m:]
                for k, j in enumerate(p):
                    slot = m - len(p) + k
                    if bool(self._bank_filled[j]):
                        summaries[i, slot] = self._bank[j]
                        valid[i, slot] = True
            if training and self.training and bool(valid.any()):
                self.memory_steps += 1
            return self._tokens(summaries, valid)
        slots = self._slots(batch)
        first = (batch["proprio"][:, KEYFRAME_FIELD] <= 0).cpu()  # keyframe index 0: an episode starts
        for i, s in enumerate(slots):
            if bool(first[i]):
                self._episode[s] = []
        if int(self.memory_steps) == 0:
            return self._tokens(summaries, valid)  # memory never trained: BridgeVLA's computation
        for i, s in enumerate(slots):
            mem = self._episode[s][-m:]
            for k, vec in enumerate(mem):
                summaries[i, m - len(mem) + k] = vec
                valid[i, m - len(mem) + k] = True
        return self._tokens(summaries, valid)

    def _after_forward(self, batch: Mapping[str, Any], out: Mapping[str, torch.Tensor]) -> None:
        idx = batch.get("sample_index")
        if idx is None or self._bank is None:
            return
        idx = torch.as_tensor(np.asarray(idx.cpu() if hasattr(idx, "cpu") else idx, dtype=np.int64))
        self._bank[idx] = out["summary"].detach().float().cpu()  # the bank lives on the host
        self._bank_filled[idx] = True

    def _after_predict(self, batch: Mapping[str, Any], out: Mapping[str, torch.Tensor]) -> None:
        if self._bank is not None and batch.get("sample_index") is not None:
            return  # a training sample, not a live episode
        for i, s in enumerate(self._slots(batch)):
            self._episode[s].append(out["summary"][i].detach().cpu().clone())
            del self._episode[s][:-self.config.memory_size]


MODEL_CLASS = BridgeVLAPPBackbone

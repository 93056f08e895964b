"""The contract every trainable keyframe backbone implements, and the shared input encoding.

A backbone is a :class:`KeyframeBackbone` (a ``torch.nn.Module``) with a config dataclass
(:class:`BackboneConfig` subclass). It consumes a *batch* (see ``samples.collate``) and
returns logits; the shared training loop (``training.train``) and policy
(``policy.BackbonePolicy``) work with any of them through four methods:

- ``forward(batch) -> dict``: training outputs (whatever ``compute_loss`` needs);
- ``compute_loss(batch, out) -> (loss, {name: float})``;
- ``predict(batch) -> {"position" (B, 3), "rot_bins" (B, 3) long, "gripper_open" (B,) bool,
  "ignore_collisions" (B,) bool}``;
- the class attributes ``name`` and ``config_cls``.

A backbone that extends another (BridgeVLA++ adds a memory to BridgeVLA) may start from the
other's trained weights (``train policy --init-from``): it lists that backbone in
``init_bases``, names its own new parameters in ``extension_parameters`` (name prefixes; they
keep their initialisation) and maps the base's config to its own in ``config_from_base``.

The optional code injector (``injector.CodeInjector``) is built by the base class when an
:class:`~.injector.InjectorConfig` is given; subclasses call ``self.inject_tokens`` /
``self.strip_tokens`` (see their use in ``rvt/model.py``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any, ClassVar, Mapping

import torch
from torch import nn

from .injector import CodeInjector, InjectorConfig

#: Proprioception vector: gripper open, 2 finger positions, TCP position (cube-normalised),
#: TCP quaternion (wxyz), keyframe index / 10, one-hot keyframe index (capped).
KEYFRAME_ONEHOT = 16
PROPRIO_DIM = 1 + 2 + 3 + 4 + 1 + KEYFRAME_ONEHOT


@dataclass
class BackboneConfig:
    """Fields every backbone shares. ``scene_centre`` / ``scene_half`` define the cube the
    virtual views (or the voxel grid) cover, in metres, world frame."""

    scene_centre: tuple[float, float, float] = (0.0, 0.0, 0.3)
    scene_half: float = 0.45
    num_points: int = 8192
    cameras: tuple[str, ...] = ("front", "wrist")
    num_rotation_bins: int = 72
    text_dim: int = 384

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (tuples become lists)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "BackboneConfig":
        """Build from :meth:`to_dict` output; unknown keys are an error (a stale checkpoint)."""
        names = {f.name: f for f in fields(cls)}
        unknown = sorted(set(data) - set(names))
        if unknown:
            raise ValueError(f"unknown {cls.__name__} fields {unknown}")
        kw = {k: tuple(v) if isinstance(v, list) and isinstance(names[k].default, tuple) else v
              for k, v in data.items()}
        return cls(**kw)


class KeyframeBackbone(nn.Module):
    """Base class of the heatmap/voxel keyframe backbones (see the module docstring)."""

    name: ClassVar[str] = ""
    config_cls: ClassVar[type[BackboneConfig]] = BackboneConfig
    #: other backbones whose checkpoints ``--init-from`` accepts (see the module docstring)
    init_bases: ClassVar[tuple[str, ...]] = ()
    #: parameter-name prefixes such a base checkpoint does not hold
    extension_parameters: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def starts_from(cls, backbone: str) -> bool:
        """Whether ``--init-from`` accepts a checkpoint of ``backbone`` (this one or an ``init_base``)."""
        return backbone == cls.name or backbone in cls.init_bases

    @classmethod
    def config_from_base(cls, base_config: Mapping[str, Any]) -> BackboneConfig:
        """This backbone's config for a model started from a checkpoint with ``base_config``."""
        return cls.config_cls.from_dict(dict(base_config))

    def __init__(self, config: BackboneConfig, injector: InjectorConfig | None = None):
        super().__init__()
        self.config = config
        self.injector_config = injector
        self.injector: CodeInjector | None = None

    def build_injector(self, d_model: int) -> None:
        """Create the injector (call at the END of a subclass ``__init__``, so the base
        parameters are initialised from the same random stream with and without it)."""
        if self.injector_config is not None:
            self.injector = CodeInjector(self.injector_config, d_model)

    def injection_active(self, batch: Mapping[str, Any]) -> bool:
        """Whether the injector takes part in this batch's computation."""
        return self.injector is not None and self.injector.active(batch)

    def inject_tokens(self, tokens: torch.Tensor, batch: Mapping[str, Any]) -> tuple[torch.Tensor, int]:
        """FiLM ``tokens`` (B, L, d), then read the condition tokens by gated cross-attention
        (``n_extra`` 0) or append them (``append`` mode); returns (tokens, n_extra)."""
        if not self.injection_active(batch):
            return tokens, 0
        self.codes_read = True  # what training checks after its first step (``training.check_codes_read``)
        tokens = self.injector.modulate(tokens, batch)
        extra = self.injector.extra_tokens(batch)
        if extra is None:
            return tokens, 0
        if self.injector.cross is not None:
            return self.injector.cross_attend(tokens, extra), 0
        return torch.cat([tokens, extra], dim=1), int(extra.shape[1])

    @staticmethod
    def strip_tokens(tokens: torch.Tensor, n_extra: int) -> torch.Tensor:
        """Drop the injector's appended tokens again."""
        return tokens[:, : tokens.shape[1] - n_extra] if n_extra else tokens

    def forward(self, batch: Mapping[str, Any]) -> dict[str, torch.Tensor]:  # pragma: no cover - abstract
        raise NotImplementedError

    def compute_loss(self, batch: Mapping[str, Any], out: Mapping[str, torch.Tensor]):  # pragma: no cover
        raise NotImplementedError

    @torch.no_grad()
    def predict(self, batch: Mapping[str, Any]) -> dict[str, torch.Tensor]:  # pragma: no cover
        raise NotImplementedError

    def num_parameters(self) -> int:
        """Trainable parameter count."""
        return sum(p.numel() for p in self.parameters() if p.requires_grad)


def scene_cube(config: BackboneConfig, batch_size: int, device: Any = None) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, 3) centres and (B,) half-sizes of the configured scene cube (on ``device``)."""
    c = torch.tensor(config.scene_centre, dtype=torch.float32, device=device).expand(batch_size, 3)
    return c, torch.full((batch_size,), float(config.scene_half), device=device)


def mlp(dims: list[int], act: type[nn.Module] = nn.GELU) -> nn.Sequential:
    """Linear layers with activations between them."""
    layers: list[nn.Module] = []
    for i in range(len(dims) - 1):
        layers.append(nn.Linear(dims[i], dims[i + 1]))
        if i < len(dims) - 2:
            layers.append(act())
    return nn.Sequential(*layers)

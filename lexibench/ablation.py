"""Ablations: a named set of arms evaluated over one plan.

An ablation file (YAML)::

    name: lexicon-modules
    description: the paper's module ablation (Table 2)
    backbone: bridgevla            # default backbone of every arm
    arms:
      - name: LexiconVLA (bridgevla)
        lexicon: true
      - name: w/o planner
        lexicon: true
        wrapper_options: {planner: false}
      - name: bridgevla
        lexicon: false

Each arm takes the keys of :class:`lexibench.protocol.ArmConfig`; ``lexicon: true`` is
short for the default wrapper (``wrapper: lexiconvla``, the lexicon plugin's LexiconVLA),
and a wrapped arm's ``planner`` defaults to the file's.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from .errors import SuiteError
from .protocol import ArmConfig
from .textfile import read_yaml

_FILE_KEYS = {"name": str, "description": str, "backbone": str, "planner": str, "arms": list}
_ARM_KEYS = {"name": str, "backbone": str, "backbone_options": dict, "lexicon": bool, "wrapper": str,
             "wrapper_options": dict, "planner": str, "planner_options": dict}


@dataclass
class Ablation:
    """A validated ablation: its name and arms."""

    name: str
    description: str
    arms: list[ArmConfig]


def parse_ablation(data: Any, source: str, default_backbone: str | None = None,
                   default_wrapper: str = "lexiconvla") -> Ablation:
    """Validate ablation data; errors name the file and the key."""

    def fail(key: str, what: str):
        raise SuiteError(f"{source}: {key}: {what}")

    if not isinstance(data, dict):
        fail("(top level)", "must be a mapping")
    for k, v in data.items():
        if k not in _FILE_KEYS:
            fail(k, f"unknown key (allowed: {', '.join(_FILE_KEYS)})")
        if not isinstance(v, _FILE_KEYS[k]):
            fail(k, f"must be a {_FILE_KEYS[k].__name__}, got {type(v).__name__}")
    if "name" not in data:
        fail("name", "missing required key")
    if not data.get("arms"):
        fail("arms", "must list at least one arm")
    backbone = default_backbone or data.get("backbone")
    arms: list[ArmConfig] = []
    for i, a in enumerate(data["arms"]):
        where = f"arms[{i}]"
        if not isinstance(a, dict):
            fail(where, "must be a mapping")
        for k, v in a.items():
            if k not in _ARM_KEYS:
                fail(f"{where}.{k}", f"unknown key (allowed: {', '.join(_ARM_KEYS)})")
            if not isinstance(v, _ARM_KEYS[k]):
                fail(f"{where}.{k}", f"must be a {_ARM_KEYS[k].__name__}, got {type(v).__name__}")
        if "name" not in a:
            fail(f"{where}.name", "missing required key")
        arm_backbone = a.get("backbone", backbone)
        if not arm_backbone:
            fail(f"{where}.backbone", "no backbone for this arm (set it here, at the top, or with --backbone)")
        if a.get("lexicon") is False and "wrapper" in a:
            fail(f"{where}.lexicon", f"is false, but the arm names wrapper {a['wrapper']!r}")
        wrapper = a.get("wrapper", default_wrapper if a.get("lexicon") else None)
        arms.append(ArmConfig(
            name=a["name"], backbone=arm_backbone, backbone_options=a.get("backbone_options", {}),
            wrapper=wrapper,
            wrapper_options=a.get("wrapper_options", {}),
            planner=a.get("planner", data.get("planner") if wrapper else None),
            planner_options=a.get("planner_options", {}),
        ))
    names = [a.name for a in arms]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        fail("arms", f"duplicate arm names {sorted(dup)}")
    return Ablation(data["name"], data.get("description", ""), arms)


def load_ablation(path: str, default_backbone: str | None = None) -> Ablation:
    """Load an ablation file (or a name under ``lexibench/suites/ablations/``)."""
    from .suite import suite_dirs

    p = Path(path)
    if not p.exists():
        for d in suite_dirs():
            cand = d / "ablations" / f"{path}.yaml"
            if cand.exists():
                p = cand
                break
        else:
            raise SuiteError(f"unknown ablation {path!r} (give a YAML file or a name in lexibench/suites/ablations/)")
    return parse_ablation(read_yaml(p, "ablation file", SuiteError), str(p), default_backbone)


@dataclass
class AblationVariant:
    """An arm family a plugin adds to ``lexibench ablate`` (hook ``register_ablation_variants``)."""

    option: Any  # a click.Option
    arms: Callable[[list[ArmConfig], Any], list[ArmConfig]]
    plot: Callable[..., Path | None] | None = None
    plugin: str = ""

    @property
    def name(self) -> str:
        """The option's parameter name (the key of its value in the command's arguments)."""
        return self.option.name


def ablation_variants(registry: Any = None) -> list[AblationVariant]:
    """Every registered variant, in plugin order; a second option of one name is an error."""
    from .errors import LexibenchError
    from .plugins import get_registry

    registry = registry or get_registry()
    found: list[AblationVariant] = []
    for impl in registry.pm.hook.register_ablation_variants.get_hookimpls():
        if impl.plugin_name in registry.failed:
            continue

        def register(option: Any, arms: Callable, plot: Callable | None = None, _p: str = impl.plugin_name) -> None:
            if any(v.name == option.name for v in found):
                raise LexibenchError(f"plugin {_p!r} registers the ablate option {option.opts[0]} a second time")
            found.append(AblationVariant(option, arms, plot, _p))

        impl.function(register=register)
    return found


def add_variant_arms(arms: list[ArmConfig], variants: list[AblationVariant], values: dict[str, Any]) -> list[ArmConfig]:
    """``arms`` plus the arms of every variant whose option was given."""
    out = list(arms)
    for v in asked_variants(variants, values):
        out += v.arms(list(arms), values[v.name])
    return out


def asked_variants(variants: list[AblationVariant], values: dict[str, Any]) -> list[AblationVariant]:
    """The variants whose option was given."""
    return [v for v in variants if values.get(v.name) not in (None, False, ())]

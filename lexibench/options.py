"""Plugin options checked against their factory's signature before anything is built.

A run's ``--backbone-option``, ``--planner-option`` and ``--sim-option`` values go to a
plugin's factory in every worker, after the plugins have prepared the arms (which can train
for hours). :func:`check_options` reads the factory's signature and refuses, in one line and
before any of that, an option the factory does not take or a value whose type its annotation
(or its default) rules out.

A plugin whose factory must stay cheap to import (no torch when the plugin loads) registers a
:func:`lazy_factory` (``"package.module:Name"`` or a loader function): it imports the real
factory on the first call, and its signature (what ``inspect.signature`` and this check read)
is the real factory's.
"""
from __future__ import annotations

import collections.abc
import functools
import importlib
import inspect
import math
import types
import typing
from typing import Any, Callable, Mapping

import click

from .errors import LexibenchError


class LazyFactory:
    """A factory that imports its target only when called or inspected.

    ``target``: ``"package.module:Name"`` (a class or function), or a function of no arguments
    that returns the real factory.
    """

    def __init__(self, target: str | Callable[[], Callable[..., Any]], doc: str = ""):
        self._target = target
        self.__doc__ = doc  # a str, so inspect.getdoc does not fall back to this class's docstring

    @functools.cached_property
    def target(self) -> Callable[..., Any]:
        if isinstance(self._target, str):
            module, _, name = self._target.partition(":")
            return getattr(importlib.import_module(module), name)
        return self._target()

    def __call__(self, **options: Any) -> Any:
        return self.target(**options)

    @property
    def __signature__(self) -> inspect.Signature:
        return _signature(self.target)


def lazy_factory(target: str | Callable[[], Callable[..., Any]], doc: str = "") -> LazyFactory:
    """A :class:`LazyFactory` over ``target`` (``doc``: its one-line description)."""
    return LazyFactory(target, doc)


def _signature(factory: Callable[..., Any]) -> inspect.Signature:
    try:
        return inspect.signature(factory, eval_str=True)
    except Exception:  # an annotation that names something only imported for type checking
        return inspect.signature(factory)


def check_options(kind: str, name: str, factory: Callable[..., Any], options: Mapping[str, Any]) -> None:
    """One :class:`LexibenchError` line when ``factory`` cannot take ``options``."""
    if not options:
        return
    try:
        sig = _signature(factory)
    except (TypeError, ValueError):  # a builtin or an object without a readable signature
        return
    params = {p.name: p for p in sig.parameters.values()
              if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
    open_ended = any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values())
    for key, value in options.items():
        p = params.get(key)
        if p is None:
            if open_ended:
                continue
            known = ", ".join(params) or "none"
            raise LexibenchError(f"{kind} {name!r} has no option {key!r} (its options: {known})")
        hint = p.annotation
        if hint is p.empty and p.default is not p.empty and isinstance(p.default, (bool, int, float, str)):
            hint = type(p.default)
        if _accepts(hint, value) is False:
            from .redact import REDACTED, is_secret_name

            shown = REDACTED if is_secret_name(key) else repr(value)  # a mistyped key is still a key
            raise LexibenchError(f"{kind} {name!r}: option {key} must be {_describe(hint)}, "
                                 f"got {type(value).__name__} {shown}")


def _accepts(hint: Any, value: Any) -> bool | None:
    """Whether ``value`` fits ``hint``: True, False, or None where the hint is beyond this check."""
    if hint is inspect.Parameter.empty or hint is Any:
        return None
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        verdicts = [_accepts(arg, value) for arg in typing.get_args(hint)]
        if True in verdicts:
            return True
        return None if None in verdicts else False
    if hint is type(None):
        return value is None
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if hint is str:
        return isinstance(value, str)
    base = origin or hint
    if base in (list, tuple, collections.abc.Sequence):
        return isinstance(value, (list, tuple))
    if base in (dict, collections.abc.Mapping):
        return isinstance(value, dict)
    return None


_NAMES = {bool: "true or false", int: "an integer", float: "a number", str: "a string", type(None): "null"}


def _describe(hint: Any) -> str:
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return " or ".join(_describe(arg) for arg in typing.get_args(hint))
    if hint in _NAMES:
        return _NAMES[hint]
    base = typing.get_origin(hint) or hint
    if base in (list, tuple, collections.abc.Sequence):
        return "a list"
    if base in (dict, collections.abc.Mapping):
        return "a mapping"
    return getattr(hint, "__name__", str(hint))


class FiniteFloatRange(click.FloatRange):
    """A ``click.FloatRange`` for the command line's numbers that also refuses nan and
    infinity (they compare false with every bound, so a plain range lets them through)."""

    def convert(self, value, param, ctx):
        number = super().convert(value, param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r} is not a finite number.", param, ctx)
        return number

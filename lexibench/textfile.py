"""Reading the user's text files (suites, ablations, cards, configs) with one-line errors.

Every failure (missing, unreadable, not UTF-8, malformed YAML or JSON) raises the caller's
:class:`~lexibench.errors.LexibenchError` subclass with one line that names the file, what it
was read as and where it broke (line and column for YAML and JSON), never a parser's traceback.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import yaml

from .errors import LexibenchError


def read_text(path: str | os.PathLike, what: str = "file", error: type[LexibenchError] = LexibenchError) -> str:
    """The UTF-8 text of ``path``; ``what`` names it in the one-line error."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{p}: cannot read the {what}: not UTF-8 text (byte {exc.start})") from None
    except IsADirectoryError:
        raise error(f"{p}: cannot read the {what}: it is a directory") from None
    except OSError as exc:
        raise error(f"{p}: cannot read the {what}: {exc.strerror or exc}") from None


def yaml_problem(exc: yaml.YAMLError) -> str:
    """``line L, column C: PROBLEM`` of a YAML parse error, in one line."""
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    problem = getattr(exc, "problem", None) or (str(exc).splitlines() or [type(exc).__name__])[0]
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
    return f"{where}{problem}"


class _UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a mapping with the same key twice (PyYAML keeps the
    last one silently, so a suite with two ``name:`` lines would run under the second)."""

    def construct_mapping(self, node, deep=False):
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                hash(key)
            except TypeError:
                continue  # the base constructor reports an unhashable key
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping", node.start_mark, f"duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def read_yaml(path: str | os.PathLike, what: str = "file", error: type[LexibenchError] = LexibenchError) -> Any:
    """The parsed content of a YAML file (``.json`` files are read as JSON); None when empty."""
    p = Path(path)
    text = read_text(p, what, error)
    if p.suffix == ".json":
        try:
            return json.loads(text) if text.strip() else None
        except json.JSONDecodeError as exc:
            raise error(f"{p}: invalid JSON in the {what}: line {exc.lineno}, column {exc.colno}: {exc.msg}") from None
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as exc:
        raise error(f"{p}: invalid YAML in the {what}: {yaml_problem(exc)}") from None

"""Secrets never reach a record: option values whose names say they are credentials are
replaced by ``REDACTED`` in what lexibench stores or shows (manifests, records, reports).

A name is secret when one of its words (split at ``_``, ``-``, ``.`` and case changes) is a
credential word: ``api_key``, ``apiKey``, ``token``, ``auth_token``, ``secret``,
``client_secret``, ``password``, ``credentials``... (``max_keyframes`` is not).
"""

from __future__ import annotations

import re
from typing import Any

REDACTED = "***"
_WORDS = {"key", "apikey", "token", "secret", "password", "passwd", "pwd", "credential", "credentials", "auth",
          "authorization", "bearer", "cookie"}
_SPLIT = re.compile(r"[_\-.\s]+|(?<=[a-z0-9])(?=[A-Z])")


def is_secret_name(name: Any) -> bool:
    """Whether an option named ``name`` holds a credential."""
    if not isinstance(name, str):
        return False
    return any(w.lower() in _WORDS for w in _SPLIT.split(name) if w)


def redact(value: Any) -> Any:
    """A copy of ``value`` (dicts, lists, tuples) with every secret-named entry's value replaced."""
    if isinstance(value, dict):
        return {k: (REDACTED if is_secret_name(k) and v not in (None, "") else redact(v)) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(redact(v) for v in value)
    return value

"""Secrets never reach a record: option values whose names say they are credentials are
replaced by ``REDACTED`` in what lexibench stores or shows (manifests, records, reports).

The values themselves are scrubbed too, wherever they turn up in a record (an endpoint that
echoes its key into a MONITOR reason): :func:`remember_secrets` takes the run's option
values, and every environment variable with a secret name (``LEXIBENCH_LLM_API_KEY``,
``OPENAI_API_KEY``, ``HF_TOKEN``...) counts as well. Credentials inside a URL
(``https://user:pass@host``) are always replaced.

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


#: Words that make an environment variable a credential: narrower than option names, since
#: the environment holds PWD, OLDPWD, SSH_AUTH_SOCK, ... whose values are paths.
_ENV_WORDS = {"key", "apikey", "token", "secret", "password", "passwd", "credential", "credentials"}


def is_secret_env_name(name: str) -> bool:
    """Whether an environment variable named ``name`` holds a credential (``OPENAI_API_KEY``,
    ``HF_TOKEN``, ``LEXIBENCH_LLM_API_KEY``; not ``PWD`` or ``SSH_AUTH_SOCK``)."""
    return any(w.lower() in _ENV_WORDS for w in _SPLIT.split(name) if w)


def redact(value: Any) -> Any:
    """A copy of ``value`` (dicts, lists, tuples) with every secret-named entry's value replaced,
    and every known secret value and URL credential in its strings (:func:`scrub`)."""
    if isinstance(value, dict):
        return {k: (REDACTED if is_secret_name(k) and v not in (None, "") else redact(v)) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(redact(v) for v in value)
    if isinstance(value, str):
        return scrub(value)
    return value


#: Secret values remembered for this process (:func:`remember_secrets`).
_SECRETS: set[str] = set()
#: The shortest value treated as a secret (so that ``key: 1`` does not blank every "1").
MIN_SECRET_LENGTH = 6
_URL_CREDENTIALS = re.compile(r"(?<=://)[^/\s:@]+:[^/\s@]+@")


def remember_secrets(value: Any) -> None:
    """Remember the values of every secret-named entry in ``value`` (nested dicts and lists)."""
    if isinstance(value, dict):
        for k, v in value.items():
            if is_secret_name(k) and v is not None and len(str(v)) >= MIN_SECRET_LENGTH:
                _SECRETS.add(str(v))
                _ordered.clear()
            remember_secrets(v)
    elif isinstance(value, (list, tuple)):
        for v in value:
            remember_secrets(v)


_ENV_SECRETS: set[str] | None = None
#: Every secret, longest first (a key that contains another is replaced whole); emptied when
#: a new one is remembered. ``scrub`` runs on every string of every record.
_ordered: list[str] = []


def _all_secrets() -> list[str]:
    global _ENV_SECRETS
    if _ENV_SECRETS is None:  # the environment is read once per process
        import os

        _ENV_SECRETS = {v for k, v in os.environ.items() if is_secret_env_name(k) and len(v) >= MIN_SECRET_LENGTH}
        _ordered.clear()
    if not _ordered:
        _ordered.extend(sorted(_SECRETS | _ENV_SECRETS, key=len, reverse=True))
    return _ordered


def scrub(text: str) -> str:
    """``text`` with every remembered or environment secret, and any ``user:password@`` of a
    URL, replaced by ``REDACTED``."""
    for secret in _all_secrets():
        if secret in text:
            text = text.replace(secret, REDACTED)
    return _URL_CREDENTIALS.sub(REDACTED + "@", text) if "@" in text else text


def scrub_values(value: Any) -> Any:
    """A copy of ``value`` with :func:`scrub` applied to every string in it (keys untouched:
    an episode record's ``key`` is its episode, not a credential)."""
    if isinstance(value, str):
        return scrub(value)
    if isinstance(value, dict):
        return {k: scrub_values(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(scrub_values(v) for v in value)
    return value

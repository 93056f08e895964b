"""Atomic file writes: write to a unique temporary name beside the target, then rename it into place.

A reader never sees a half-written file under the real name (a crash or Ctrl-C mid-write leaves
the old file, or none), and two processes that fill the same shared cache at once each write
their own temporary file, so neither corrupts the other's. Every cache, checkpoint part,
manifest and results file in lexibench goes through these helpers.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np


@contextlib.contextmanager
def atomic_path(path: str | Path, suffix: str = ".partial", fsync: bool = False) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; when the block ends without an exception it is
    renamed to ``path``, otherwise removed. ``suffix`` ends the temporary name (writers that
    infer a format from the extension, such as matplotlib, need it); ``fsync`` flushes the
    file to disk before the rename (results files)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # O_EXCL on a random name instead of tempfile.mkstemp: mkstemp creates mode 0600, and the
    # renamed file must get the usual permissions (0666 less the umask) like any other file
    while True:
        tmp = path.with_name(f".{path.name}.{os.getpid()}-{secrets.token_hex(4)}{suffix}")
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            break
        except FileExistsError:
            continue
    try:
        yield tmp
        if fsync:
            with open(tmp, "rb+") as f:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_bytes(path: str | Path, data: bytes, fsync: bool = False) -> Path:
    with atomic_path(path, fsync=fsync) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path: str | Path, text: str, fsync: bool = False) -> Path:
    with atomic_path(path, fsync=fsync) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_json(path: str | Path, data: Any, fsync: bool = False, **dumps: Any) -> Path:
    """``json.dumps(data, **dumps)`` plus a final newline, written atomically."""
    return write_text(path, json.dumps(data, **dumps) + "\n", fsync=fsync)


def save_npz(path: str | Path, **arrays: Any) -> Path:
    """``np.savez`` to ``path`` exactly (no ``.npz`` appended), written atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
    return Path(path)

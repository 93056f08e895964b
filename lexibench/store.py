"""Run directories: ``manifest.json`` and ``episodes.jsonl``.

``manifest.json`` holds the full resolved configuration and its digest, the suite hash,
plugin names and versions, library versions, git hash, host, start and end times and the
planned and completed counts. It is rewritten atomically (write, then rename).

``episodes.jsonl`` holds one JSON object per finished episode, appended and flushed as
episodes finish, so a run killed at any moment loses at most the episodes in flight. A
kill can leave a half-written last line; reading ignores it and resuming cuts it off
before appending. Duplicate (arm, key) records are an error when reading.

Record fields: arm, key ("task/seed/episode"), task, seed, episode, split, env_seed,
variation, success, reason, keyframes, sim_steps, steps (per-keyframe status and info),
wall_time_s, policy_time_s, sim_time_s, and error/traceback for failed episodes.
"""

from __future__ import annotations

import datetime as _dt
import fcntl
import json
import os
import platform
import socket
import subprocess
from pathlib import Path
from typing import Any, Iterator

from . import __version__, atomic
from .errors import RunStoreError

MANIFEST = "manifest.json"
EPISODES = "episodes.jsonl"
LOCK = ".lock"

#: Record fields that depend on timing or scheduling, not on the evaluated behaviour.
TIMING_FIELDS = ("wall_time_s", "policy_time_s", "sim_time_s", "worker")


def now() -> str:
    """The current time as an ISO 8601 string in UTC."""
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def git_commit(length: int | None = None, ignore: tuple[str, ...] = ()) -> str | None:
    """The checkout's commit (its first ``length`` hex digits), ``-dirty`` when tracked files
    changed (those under the ``ignore`` paths of the repository do not count); ``None``
    outside a git checkout."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5)
        if out.returncode != 0:
            return None
        paths = ["--", ".", *(f":!{p}" for p in ignore)] if ignore else []
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", *paths],
                               cwd=here.parent, capture_output=True, text=True, timeout=5)
        return out.stdout.strip()[:length] + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def _version(dist: str) -> str | None:
    from importlib import metadata

    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def environment_info(registry: Any = None) -> dict[str, Any]:
    """Versions, git hash and host: what makes a result reproducible. The plugins add the
    versions of their own dependencies (hook ``report_versions``)."""
    info: dict[str, Any] = {
        "lexibench": __version__,
        "python": platform.python_version(),
        "numpy": _version("numpy"),
    }
    if registry is None:
        from .plugins import get_registry

        registry = get_registry()
    for versions in registry.pm.hook.report_versions():
        if isinstance(versions, dict):
            info.update({str(k): (None if v is None else str(v)) for k, v in versions.items()})
    info.update({"git": git_commit(), "host": socket.gethostname(), "platform": platform.platform()})
    return info


def package_version(dist: str) -> str | None:
    """The installed version of distribution ``dist`` (None when absent), for ``report_versions``."""
    return _version(dist)


def _atomic_write_json(path: Path, data: dict[str, Any]) -> None:
    atomic.write_json(path, data, fsync=True, indent=2, sort_keys=False, default=str)


#: Record reasons that are failures of the infrastructure, not outcomes of the policy: tables
#: leave them out and ``--resume`` runs those episodes again.
INFRASTRUCTURE_REASONS = ("worker_crashed",)

#: Fields every episode record has (a record without them is damaged), and their types.
RECORD_KEYS = ("arm", "key", "task", "seed", "episode", "success")
_RECORD_TYPES: dict[str, type] = {"arm": str, "key": str, "task": str, "seed": int, "episode": int, "success": bool}


def read_records(path: str | os.PathLike) -> list[dict[str, Any]]:
    """All complete records of an ``episodes.jsonl``.

    A truncated final line (a run killed mid-write) is ignored; any other unreadable line,
    or two records for the same (arm, key), is a :class:`RunStoreError`.
    """
    p = Path(path)
    if not p.exists():
        return []
    records: list[dict[str, Any]] = []
    seen: set[tuple[str, str]] = set()
    try:
        with open(p, "rb") as f:
            lines = f.read().split(b"\n")
    except OSError as exc:
        raise RunStoreError(f"{p}: cannot read the episode records ({exc.strerror or exc})") from None
    for i, raw in enumerate(lines, start=1):
        if not raw.strip():
            continue
        last = i == len(lines)  # the text after the last newline: possibly cut off
        try:
            try:
                text = raw.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise ValueError(f"not UTF-8 text, byte {exc.start}") from None
            rec = json.loads(text)
            if not isinstance(rec, dict):
                raise ValueError("not an episode record")
            missing = [k for k in RECORD_KEYS if k not in rec]
            if missing:
                raise ValueError(f"no {', '.join(missing)}")
            bad = [k for k, types in _RECORD_TYPES.items()
                   if not isinstance(rec[k], types) or (types is not bool and isinstance(rec[k], bool))]
            if bad:
                raise ValueError(", ".join(f"{k} is {type(rec[k]).__name__} {rec[k]!r}, not {_RECORD_TYPES[k].__name__}"
                                           for k in bad))
        except ValueError as exc:
            if last:
                break
            raise RunStoreError(f"{p}: line {i} is not a valid episode record ({exc})") from None
        ident = (rec["arm"], rec["key"])
        if ident in seen:
            raise RunStoreError(f"{p}: line {i}: duplicate record for arm {ident[0]!r} episode {ident[1]}")
        seen.add(ident)
        records.append(rec)
    return records


class RunStore:
    """One run directory, opened for writing by one driver at a time."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self._file = None
        self._lock = None
        self.manifest: dict[str, Any] = {}

    @property
    def manifest_path(self) -> Path:
        return self.path / MANIFEST

    @property
    def episodes_path(self) -> Path:
        return self.path / EPISODES

    def exists(self) -> bool:
        """Whether the directory already holds a run."""
        return self.manifest_path.exists()

    def existing_records(self, config: dict[str, Any], digest: str,
                         also: tuple[str, ...] = ()) -> list[dict[str, Any]]:
        """The records a resumed run already holds (read-only; nothing is written).

        Refuses a stored configuration whose digest is neither ``digest`` nor one of ``also``
        (the same configuration's digests in earlier manifest formats).
        """
        if not self.exists():
            if self.episodes_path.exists() and (self.episodes_path.is_dir() or self.episodes_path.stat().st_size):
                raise RunStoreError(f"{self.path} holds {EPISODES} but no {MANIFEST}: not a lexibench run (or a "
                                    "damaged one); use another --run-id or --out")
            return []
        old = load_manifest(self.path)
        if old.get("config_digest") not in (digest, *also):
            diff = sorted(k for k in set(config) | set(old.get("config", {}))
                          if config.get(k) != old.get("config", {}).get(k))
            raise RunStoreError(
                f"{self.path} holds a run with a different configuration (differs in: {', '.join(diff) or 'digest'}); "
                "use another --run-id or --out"
            )
        stored, given = old.get("config") or {}, json.loads(json.dumps(config, default=str))  # as JSON holds it
        if old.get("config_digest") == digest and stored != given:
            # the digest matches but the configuration beside it does not: edited or damaged
            diff = sorted(k for k in set(given) | set(stored) if given.get(k) != stored.get(k))
            raise RunStoreError(f"{self.manifest_path} is damaged: its configuration does not match its digest "
                                f"(differs in: {', '.join(diff) or 'everything'}); use another --run-id or --out")
        return read_records(self.episodes_path)

    def open(self, config: dict[str, Any], digest: str, planned: int, extra: dict[str, Any],
             rerun_reasons: tuple[str, ...] = (), also: tuple[str, ...] = ()) -> list[dict[str, Any]]:
        """Create the run, or reopen it for resuming; returns the records already complete.

        Reopening refuses a configuration whose digest differs from the stored one. Records
        whose ``reason`` is in ``rerun_reasons`` (infrastructure failures such as
        ``worker_crashed``, not outcomes of the policy) are taken out of ``episodes.jsonl``
        (rewritten atomically) so that those episodes run again; the manifest counts them in
        ``rerun``.
        """
        self.path.mkdir(parents=True, exist_ok=True)
        self._lock = open(self.path / LOCK, "w")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            self._lock = None
            raise RunStoreError(f"{self.path} is in use by another lexibench process") from None
        records = self.existing_records(config, digest, also)
        if self.exists():
            self._truncate_partial_line()
            self.manifest = load_manifest(self.path)
            self.manifest.setdefault("resumed_at", []).append(now())
            again = [r for r in records if r.get("reason") in rerun_reasons]
            if again:
                records = [r for r in records if r.get("reason") not in rerun_reasons]
                text = "".join(json.dumps(r, separators=(",", ":"), default=str) + "\n" for r in records)
                atomic.write_text(self.episodes_path, text, fsync=True)
                rerun = self.manifest.setdefault("rerun", {})
                for r in again:
                    rerun[r["reason"]] = rerun.get(r["reason"], 0) + 1
        else:
            self.manifest = {
                "lexibench_run": 1,
                "run_id": self.path.name,
                "config": config,
                "config_digest": digest,
                "started_at": now(),
            }
        self.manifest.update(extra)
        self.manifest["planned"] = planned
        self.manifest["completed"] = len(records)
        self.manifest["finished_at"] = None
        self.manifest["status"] = "running"
        _atomic_write_json(self.manifest_path, self.manifest)
        self._file = open(self.episodes_path, "a")
        return records

    def _truncate_partial_line(self) -> None:
        p = self.episodes_path
        if not p.exists():
            return
        with open(p, "rb+") as f:
            data = f.read()
            if data and not data.endswith(b"\n"):
                f.truncate(data.rfind(b"\n") + 1)

    def append(self, record: dict[str, Any]) -> None:
        """Append one finished episode and flush it to the OS (survives SIGKILL); known secret
        values in it (an endpoint echoing its key into a reason) are scrubbed first."""
        from .redact import scrub_values

        self._file.write(json.dumps(scrub_values(record), separators=(",", ":"), default=str) + "\n")
        self._file.flush()
        self.manifest["completed"] += 1

    def close(self, status: str) -> None:
        """Record the end of this driver's session (``complete``, ``incomplete``, ``interrupted``)."""
        if self._file is not None:
            self._file.close()
            self._file = None
        if self.manifest:
            self.manifest["finished_at"] = now()
            self.manifest["status"] = status
            _atomic_write_json(self.manifest_path, self.manifest)
        if self._lock is not None:
            self._lock.close()
            self._lock = None


def load_manifest(path: str | os.PathLike) -> dict[str, Any]:
    """The manifest of a run directory; a clear error when missing or corrupt."""
    p = Path(path) / MANIFEST
    try:
        with open(p) as f:
            data = json.load(f)
    except FileNotFoundError:
        raise RunStoreError(f"{Path(path)} is not a lexibench run directory (no {MANIFEST})") from None
    except (OSError, ValueError) as exc:
        raise RunStoreError(f"{p}: unreadable manifest ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("config"), dict):
        raise RunStoreError(f"{p}: not a lexibench manifest")
    return data


def check_evaluation_manifest(path: str | os.PathLike, manifest: dict[str, Any]) -> dict[str, Any]:
    """The configuration of an evaluation run's manifest (suite, seeds, episodes, arms), or a
    one-line RunStoreError when it is damaged (other run kinds, e.g. the probe's, differ)."""
    cfg = manifest["config"]
    missing = [k for k in ("suite", "seeds", "episodes", "arms") if k not in cfg]
    if missing or not isinstance(cfg.get("arms"), list) or not isinstance(cfg.get("suite"), dict):
        raise RunStoreError(f"{Path(path) / MANIFEST}: damaged manifest (config lacks "
                            f"{', '.join(missing) or 'a valid arms/suite'})")
    return cfg


def iter_runs(paths: list[str]) -> Iterator[tuple[Path, dict[str, Any], list[dict[str, Any]]]]:
    """(directory, manifest, records) for each run directory given."""
    for raw in paths:
        p = Path(raw)
        yield p, load_manifest(p), read_records(p / EPISODES)

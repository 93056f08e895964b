"""Third-party log output goes to the run's log file, never to the terminal.

The simulator's dependencies log warnings at every keyframe on some plans (TOPP-RA's
"A numerical error occurs: The controllable set at step ... can't be computed", "Fail to
parametrize path ..."): thousands of lines on a full protocol, burying what lexibench
itself says. While a run's episodes execute, every worker routes the records of all
loggers but lexibench's own, at WARNING and above, and Python warnings, to
``<run dir>/third_party.log`` (appended, one line each, with the process id) and takes
the handlers that would print them to the terminal away. The driver counts the lines
and says so in one line at the end (``lexibench run``), and the manifest keeps the count.
Each episode record also says which keyframe the lines came from: a step's ``sim`` info
holds ``third_party_log: {"lines": N, "messages": [...]}`` (up to three distinct messages,
without the logger's timestamp) for the lines its execution produced, so a planner fallback
that the warnings stand for is found at its keyframe.
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

from .redact import scrub

#: Set by the driver for the run's workers: the log file's path.
ENV_VAR = "LEXIBENCH_THIRD_PARTY_LOG"
LOG_NAME = "third_party.log"


#: Lines emitted in this process since the last :func:`take` (messages kept for the first few).
_pending_count = 0
_pending_messages: list[str] = []
_KEPT_MESSAGES = 3


def take() -> dict | None:
    """The third-party lines emitted since the last call, as a step's ``sim`` info entry
    (``{"lines": N, "messages": [...]}``), or None when there were none; resets the count."""
    global _pending_count
    if not _pending_count:
        return None
    out = {"lines": _pending_count, "messages": list(_pending_messages)}
    _pending_count = 0
    _pending_messages.clear()
    return out


class _Scrubbed(logging.Formatter):
    """A formatter whose lines carry no known secret (:func:`lexibench.redact.scrub`)."""

    def format(self, record: logging.LogRecord) -> str:
        return scrub(super().format(record))


class _AppendHandler(logging.Handler):
    """Appends one formatted line per record (the folder is made on the first record)."""

    def __init__(self, path: str | os.PathLike):
        super().__init__(logging.WARNING)
        self.path = Path(path)
        self.setFormatter(_Scrubbed("%(asctime)s pid=%(process)d %(name)s %(levelname)s: %(message)s"))

    def emit(self, record: logging.LogRecord) -> None:
        global _pending_count
        try:
            _pending_count += 1
            message = f"{record.name}: {' '.join(record.getMessage().split())}"[:200]
            if len(_pending_messages) < _KEPT_MESSAGES and message not in _pending_messages:
                _pending_messages.append(message)
            line = " ".join(self.format(record).splitlines())
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with open(self.path, "a", encoding="utf-8") as f:
                f.write(line + "\n")
        except Exception:  # noqa: BLE001 - a log line must never cost an episode
            pass


def _to_terminal(handler: logging.Handler) -> bool:
    return (isinstance(handler, logging.StreamHandler) and not isinstance(handler, logging.FileHandler)
            and getattr(handler, "stream", None) in (sys.stderr, sys.stdout, sys.__stderr__, sys.__stdout__))


class _OwnHandler(logging.StreamHandler):
    """Warnings of lexibench's own loggers (``lexibench.*``, ``lexibench_plugins.*``) on stderr,
    secrets scrubbed (a planner's endpoint URL with credentials in it)."""

    def __init__(self) -> None:
        super().__init__(sys.stderr)
        self.setLevel(logging.WARNING)
        self.setFormatter(_Scrubbed("warning: %(message)s"))
        self.addFilter(lambda r: r.name.startswith("lexibench"))

    def emit(self, record: logging.LogRecord) -> None:
        self.stream = sys.stderr  # the stderr of now (a test runner or a CLI runner may have swapped it)
        super().emit(record)


def capture(path: str | os.PathLike | None = None) -> logging.Handler | None:
    """Route third-party logging and warnings to ``path`` (default: ``$LEXIBENCH_THIRD_PARTY_LOG``;
    None when neither is set). Returns the handler for :func:`release`; calling it again
    (after more modules were imported) detaches the terminal handlers that appeared since."""
    path = path or os.environ.get(ENV_VAR)
    if not path:
        return None
    root = logging.getLogger()
    handler = next((h for h in root.handlers if isinstance(h, _AppendHandler) and h.path == Path(path)), None)
    if handler is None:
        handler = _AppendHandler(path)
        handler.addFilter(lambda r: not r.name.startswith("lexibench"))
        root.addHandler(handler)
    for h in [h for h in root.handlers if _to_terminal(h) and not isinstance(h, _OwnHandler)]:
        root.removeHandler(h)
    if not any(isinstance(h, _OwnHandler) for h in root.handlers):
        # lexibench's own loggers (the core's and its plugins') keep a way to the terminal
        root.addHandler(_OwnHandler())
    for name, lg in list(logging.root.manager.loggerDict.items()):
        if isinstance(lg, logging.Logger) and not name.startswith("lexibench"):
            for h in [h for h in lg.handlers if _to_terminal(h)]:
                lg.removeHandler(h)
            lg.propagate = True
    logging.captureWarnings(True)
    return handler


def release(handler: logging.Handler | None) -> None:
    """Stop routing to the file (the terminal handlers taken away stay away)."""
    if handler is not None:
        logging.getLogger().removeHandler(handler)
        logging.captureWarnings(False)


def count_lines(path: str | os.PathLike) -> int:
    """Lines in a third-party log (0 when there is none)."""
    try:
        with open(path, "rb") as f:
            return sum(1 for _ in f)
    except OSError:
        return 0

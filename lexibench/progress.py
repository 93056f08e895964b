"""Progress display for the driver: per task, success so far and ETA (rich, on stderr)."""

from __future__ import annotations

from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn


class NullProgress:
    """No display (``--quiet`` and ``--json``)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def update(self, record: dict[str, Any]) -> None:
        pass


class TaskProgress(NullProgress):
    """One bar for the whole run and one per task, each with its success count."""

    def __init__(self, planned_per_task: dict[str, int], done_per_task: dict[str, tuple[int, int]]):
        self.console = Console(stderr=True)
        self.progress = Progress(
            TextColumn("{task.description:<32}"), BarColumn(), MofNCompleteColumn(),
            TextColumn("success {task.fields[succ]:>4}/{task.completed:<4}"),
            TimeElapsedColumn(), TimeRemainingColumn(), console=self.console, transient=False,
        )
        self.ids: dict[str, Any] = {}
        self.succ: dict[str, int] = {}
        total = sum(planned_per_task.values())
        done_total = sum(d for d, _ in done_per_task.values())
        succ_total = sum(s for _, s in done_per_task.values())
        self.succ["__all__"] = succ_total
        self.ids["__all__"] = self.progress.add_task("all tasks", total=total, completed=done_total, succ=succ_total)
        for task, planned in planned_per_task.items():
            done, succ = done_per_task.get(task, (0, 0))
            self.succ[task] = succ
            self.ids[task] = self.progress.add_task(f"  {task}", total=planned, completed=done, succ=succ)

    def __enter__(self):
        self.progress.start()
        return self

    def __exit__(self, *exc):
        self.progress.stop()
        return False

    def update(self, record: dict[str, Any]) -> None:
        for name in ("__all__", record["task"]):
            if record["success"]:
                self.succ[name] += 1
            self.progress.update(self.ids[name], advance=1, succ=self.succ[name])

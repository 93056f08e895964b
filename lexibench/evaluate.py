"""The driver of a run: plan, skip what is done, execute, append records, close the manifest."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from .executors import Executor, make_executor
from .plugins import Registry, get_registry
from .progress import NullProgress, TaskProgress
from .protocol import ArmConfig, RunConfig, pending_items
from .store import RunStore, environment_info


def results_root() -> Path:
    """Where run directories go by default: ``$LEXIBENCH_RESULTS`` or ./results."""
    return Path(os.environ.get("LEXIBENCH_RESULTS", "results"))


def slug(text: str) -> str:
    """A file-name-safe version of an arm or suite name."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", text).strip("-").lower() or "run"


def default_run_id(config: RunConfig) -> str:
    """``<suite>-<arms>-<digest8>``: the same command maps to the same directory."""
    arms = "+".join(slug(a.name) for a in config.arms) if len(config.arms) <= 2 else f"{len(config.arms)}arms"
    return f"{slug(config.suite.name)}-{arms}-{config.digest()[:8]}"


def arm_from_cli(backbone: str, lexicon: bool, planner: str | None, wrapper: str,
                 backbone_options: dict[str, Any]) -> ArmConfig:
    """The single arm of ``lexibench run``, named as the paper names its rows."""
    name = f"LexiconVLA ({backbone})" if lexicon else backbone
    return ArmConfig(name=name, backbone=backbone, backbone_options=backbone_options, lexicon=lexicon,
                     wrapper=wrapper if lexicon else None, planner=planner if lexicon else None)


@dataclass
class RunSummary:
    """What a finished (or interrupted) driver session did."""

    run_dir: Path
    planned: int
    completed: int
    ran: int
    status: str


def plugin_provenance(registry: Registry) -> list[dict[str, Any]]:
    """Names and versions of the loaded plugins, for the manifest."""
    return [{"name": p.name, "version": p.version, "distribution": p.distribution, "registered": p.registered}
            for p in registry.plugins()]


def evaluate(config: RunConfig, run_dir: Path, workers: int = 1, show_progress: bool = True,
             executor: Executor | None = None, registry: Registry | None = None,
             on_record: Callable[[dict[str, Any]], None] | None = None) -> RunSummary:
    """Run (or resume) ``config`` into ``run_dir``; returns when every planned episode is recorded.

    Records are appended as they finish; an interrupt closes the manifest as
    ``interrupted`` and re-raises, losing nothing that finished.
    """
    registry = registry or get_registry()
    # Resolve names before any process starts, so a typo fails in a second with one line.
    registry.get("simulator", config.simulator)
    for arm in config.arms:
        registry.get("backbone", arm.backbone)
        if arm.wrapper:
            registry.get("wrapper", arm.wrapper)
        if arm.planner:
            registry.get("planner", arm.planner)
    store = RunStore(run_dir)
    plan = config.plan()
    planned = len(plan) * len(config.arms)
    done = store.existing_records(config.to_dict(), config.digest())
    items = pending_items(config, [(r["arm"], r["key"]) for r in done])
    executor = executor or make_executor(workers)
    ran = 0
    status = "interrupted"
    with executor:
        if items:
            executor.start(config, len(items))  # builds everything before anything is written
        done = store.open(config.to_dict(), config.digest(), planned, {
            "environment": environment_info(), "plugins": plugin_provenance(registry), "workers": workers,
        })
        planned_per_task: dict[str, int] = {}
        for k in plan:
            planned_per_task[k.task] = planned_per_task.get(k.task, 0) + len(config.arms)
        done_per_task: dict[str, tuple[int, int]] = {}
        for r in done:
            d, s = done_per_task.get(r["task"], (0, 0))
            done_per_task[r["task"]] = (d + 1, s + int(bool(r["success"])))
        view = TaskProgress(planned_per_task, done_per_task) if show_progress and items else NullProgress()
        try:
            with view:
                for record in executor.run(items):
                    store.append(record)
                    ran += 1
                    view.update(record)
                    if on_record is not None:
                        on_record(record)
            status = "complete" if store.manifest["completed"] >= planned else "incomplete"
        finally:
            store.close(status)
    return RunSummary(run_dir, planned, store.manifest["completed"], ran, status)

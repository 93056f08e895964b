"""The driver of a run: plan, skip what is done, execute, append records, close the manifest."""

from __future__ import annotations

import dataclasses
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from . import thirdparty
from .errors import LexibenchError
from .executors import Executor, make_executor
from .plugins import Registry, get_registry
from .progress import NullProgress, TaskProgress
from .protocol import ArmConfig, RunConfig, pending_items
from .store import INFRASTRUCTURE_REASONS, RunStore, environment_info
from .video import RecordingRequest, mark_items, save_video

#: Reasons of episodes that ended in an exception (its ``error`` and ``traceback`` are in the record).
ERROR_REASONS = ("policy_error", "simulator_error")


def results_root() -> Path:
    """Where run directories go by default: ``$LEXIBENCH_RESULTS`` or ./results."""
    return Path(os.environ.get("LEXIBENCH_RESULTS", "results"))


def slug(text: str) -> str:
    """A file-name-safe version of an arm or suite name."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", text).strip("-").lower() or "run"


def default_run_id(config: RunConfig, root: Path | None = None) -> str:
    """``<suite>-<arms>-<digest8>``: the same command maps to the same directory (under
    ``root``, one named after the legacy digest when only that one exists)."""
    arms = "+".join(slug(a.name) for a in config.arms) if len(config.arms) <= 2 else f"{len(config.arms)}arms"
    current, legacy = (f"{slug(config.suite.name)}-{arms}-{d[:8]}" for d in (config.digest(), config.legacy_digest()))
    if root is not None and not (root / current).exists() and (root / legacy / "manifest.json").exists():
        return legacy
    return current


def arm_from_cli(backbone: str, lexicon: bool, planner: str | None, wrapper: str,
                 backbone_options: dict[str, Any]) -> ArmConfig:
    """The single arm of ``lexibench run``, named as the paper names its rows."""
    name = f"LexiconVLA ({backbone})" if lexicon else backbone
    return ArmConfig(name=name, backbone=backbone, backbone_options=backbone_options,
                     wrapper=wrapper if lexicon else None, planner=planner if lexicon else None)


def lexicon_run_arms(backbone: str, planner: str | None, wrapper: str,
                     backbone_options: dict[str, Any]) -> list[ArmConfig]:
    """The two arms of ``lexibench run --lexicon``: the base backbone and LexiconVLA around it,
    evaluated on one plan (identical episodes), so the report pairs them."""
    return [arm_from_cli(backbone, False, None, wrapper, dict(backbone_options)),
            arm_from_cli(backbone, True, planner, wrapper, dict(backbone_options))]


def check_names(registry: Registry, simulator: str, arms: Sequence[ArmConfig],
                simulator_options: Mapping[str, Any] | None = None) -> None:
    """One line for an unknown simulator, backbone, wrapper or planner name, or for an option
    its factory cannot take (:mod:`lexibench.options`), before anything is built (the CLI
    calls it before the plugins prepare the arms, which can take hours)."""
    registry.check_options("simulator", simulator, simulator_options or {})
    for arm in arms:
        registry.check_options("backbone", arm.backbone, arm.backbone_options)
        if arm.wrapper:
            registry.get("wrapper", arm.wrapper)
        if arm.planner:
            registry.check_options("planner", arm.planner, arm.planner_options)


def check_run_dir(run_dir: str | Path) -> None:
    """One line, before any worker is built, when ``run_dir`` cannot become a run directory:
    it is a file, lies under a file, or its nearest existing folder is not writable."""
    p = Path(run_dir)
    if p.exists() and not p.is_dir():
        raise LexibenchError(f"--out {p} is a file, not a run directory")
    probe = p
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise LexibenchError(f"--out {p}: {probe} is a file, so no run directory can be made under it")
    if not os.access(probe, os.W_OK | os.X_OK) or str(probe.resolve()).startswith(("/proc", "/sys")):
        raise LexibenchError(f"--out {p}: {probe} is not writable")


def run_arms(backbone: str, backbone_options: dict[str, Any], lexicon: bool = False, planner: str | None = None,
             wrapper: str = "lexiconvla", wrapper_options: dict[str, Any] | None = None,
             planner_options: dict[str, Any] | None = None) -> list[ArmConfig]:
    """The arms of ``lexibench run``: the backbone alone, or (``--lexicon``) the backbone and
    the wrapped arm, which alone takes the wrapper's and planner's options."""
    if planner and not lexicon:
        raise LexibenchError("--planner is only used with --lexicon")
    if (wrapper_options or planner_options) and not lexicon:
        raise LexibenchError("--wrapper-option and --planner-option are only used with --lexicon")
    if not lexicon:
        return [arm_from_cli(backbone, False, None, wrapper, backbone_options)]
    arms = lexicon_run_arms(backbone, planner, wrapper, backbone_options)
    for arm in arms:
        if arm.wrapper:
            arm.wrapper_options.update(wrapper_options or {})
            arm.planner_options.update(planner_options or {})
    return arms


@dataclass
class RunSummary:
    """What a finished (or interrupted) driver session did."""

    run_dir: Path
    planned: int
    completed: int
    ran: int
    status: str
    third_party_lines: int = 0  # lines in the run's third-party log (thirdparty.LOG_NAME)
    crashed: int = 0  # episodes recorded as lost to a worker crash (``--resume`` runs them again)
    worker_crashes: int = 0  # worker processes that died under an episode (their episodes ran again)
    errors: int = 0  # episodes of this session that ended in an exception of the policy or simulator


def plugin_provenance(registry: Registry) -> list[dict[str, Any]]:
    """Names and versions of the loaded plugins, for the manifest."""
    return [{"name": p.name, "version": p.version, "distribution": p.distribution, "registered": p.registered}
            for p in registry.plugins()]


def evaluate(config: RunConfig, run_dir: Path, workers: int = 1, show_progress: bool = True,
             executor: Executor | None = None, registry: Registry | None = None,
             on_record: Callable[[dict[str, Any]], None] | None = None,
             recording: RecordingRequest | None = None, episode_timeout_s: float | None = None) -> RunSummary:
    """Run (or resume) ``config`` into ``run_dir``; returns when every planned episode is recorded.

    Records are appended as they finish; an interrupt closes the manifest as
    ``interrupted`` and re-raises, losing nothing that finished. ``recording`` asks for
    rollout videos (:mod:`lexibench.video`); they are written here, by the driver, into
    ``run_dir/videos/`` before their record is appended. ``episode_timeout_s`` is the
    episode wall-clock limit of the executor built here when none is given; the manifest
    notes the limit of the executor that runs.
    """
    registry = registry or get_registry()
    from .redact import remember_secrets

    # the arms' credential values are scrubbed wherever they turn up in a record
    remember_secrets([dataclasses.asdict(arm) for arm in config.arms] + [dict(config.simulator_options)])
    # Resolve names before any process starts, so a typo fails in a second with one line.
    check_names(registry, config.simulator, config.arms, config.simulator_options)
    check_run_dir(run_dir)
    store = RunStore(run_dir)
    plan = config.plan()
    planned = len(plan) * len(config.arms)
    done = store.existing_records(config.to_dict(), config.digest(), (config.legacy_digest(),))
    # an episode lost to a dead worker is an infrastructure failure, not a policy's: it runs again
    finished = [(r["arm"], r["key"]) for r in done if r.get("reason") not in INFRASTRUCTURE_REASONS]
    items = mark_items(config, pending_items(config, finished), recording)
    executor = executor or make_executor(workers, time_limit_s=episode_timeout_s)
    log_path = Path(run_dir) / thirdparty.LOG_NAME
    before = thirdparty.count_lines(log_path)
    previous_env = os.environ.get(thirdparty.ENV_VAR)
    os.environ[thirdparty.ENV_VAR] = str(log_path.resolve())  # the workers (spawned now) inherit it
    try:
        return _evaluate(config, store, plan, planned, items, executor, run_dir, show_progress, on_record,
                         log_path, before, registry, {"workers": workers, "episode_timeout_s": executor.time_limit_s})
    finally:
        if previous_env is None:
            os.environ.pop(thirdparty.ENV_VAR, None)
        else:
            os.environ[thirdparty.ENV_VAR] = previous_env


def _evaluate(config, store, plan, planned, items, executor, run_dir, show_progress, on_record, log_path,
              before, registry, execution) -> RunSummary:
    ran = crashed = errors = 0
    status = "interrupted"
    with executor:
        if items:
            executor.start(config, len(items))  # builds everything before anything is written
        done = store.open(config.to_dict(), config.digest(), planned, {
            "environment": environment_info(registry), "plugins": plugin_provenance(registry), **execution,
        }, rerun_reasons=INFRASTRUCTURE_REASONS, also=(config.legacy_digest(),))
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
                    store.append(save_video(record, run_dir))
                    ran += 1
                    crashed += record.get("reason") in INFRASTRUCTURE_REASONS
                    errors += record.get("reason") in ERROR_REASONS
                    view.update(record)
                    if on_record is not None:
                        on_record(record)
            status = "complete" if store.manifest["completed"] >= planned else "incomplete"
        finally:
            deaths = sum(getattr(executor, "crashes", {}).values())  # workers lost under an episode
            if deaths:
                store.manifest["worker_crashes"] = store.manifest.get("worker_crashes", 0) + deaths
            lines = thirdparty.count_lines(log_path)
            if lines:
                store.manifest["third_party_log"] = {"file": thirdparty.LOG_NAME, "lines": lines}
            store.close(status)
    return RunSummary(run_dir, planned, store.manifest["completed"], ran, status, lines - before, crashed, deaths,
                      errors)

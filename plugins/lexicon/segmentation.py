"""Which subtask conditions each demo keyframe at evaluation: the scheduler replayed on a demo.

At evaluation the scheduler (:mod:`.scheduler`) advances the active subtask only when MONITOR
is triggered (gripper change, prolonged execution, inactivity, heartbeat) and decides NEXT, so
a subtask is held over the keyframes between two such decisions, and its codes are the ones
retrieved at the keyframe where it became active. Training each keyframe on its own phase
(``segments="keyframe"``) therefore conditions the policy differently from how it is run.

:func:`scheduled_steps` replays the real :class:`~.scheduler.Scheduler` on a demo: the plan is
the demo's own phase sequence (the reference planner's plan for that scene), the observations
are the demo's proprioception at reset and after each keyframe (what the scheduler's triggers
read), and MONITOR is the evaluation planner's own ``monitor``. The result is, per keyframe,
the plan step whose instruction (and codes) the policy receives when it chooses that keyframe;
:func:`segment_starts` turns it into the keyframe at which that step became active (the
observation its codes are retrieved from). ``segments="scheduled"`` trains on both.

Demos contain no failure, so the replay holds no RETRY from a failed attempt (the monitor's
grasp check never fires on an expert grasp); that half of "training that matches inference"
needs recorded failures.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from lexibench.errors import LexibenchError
from lexibench.interfaces import MonitorDecision, Observation, Planner, Subtask

from .scheduler import Scheduler, SchedulerConfig

SEGMENTS = ("scheduled", "keyframe")


class _DemoPlan(Planner):
    """PLAN: the demo's phases (an extension continues after the completed steps); MONITOR:
    the evaluation planner's."""

    def __init__(self, steps: Sequence[Subtask], monitor: Planner):
        self.steps = list(steps)
        self.monitor_planner = monitor

    def plan(self, instruction: str, observation: Observation, context: Mapping[str, Any]) -> list[Subtask]:
        if context.get("extend"):
            return self.steps[len(context.get("completed") or []):]
        return list(self.steps)

    def monitor(self, observation: Observation, plan: Sequence[Subtask], active: int, trigger: str,
                state: Mapping[str, Any]) -> MonitorDecision:
        return self.monitor_planner.monitor(observation, plan, active, trigger, state)


def demo_observations(demo: Any) -> list[Observation]:
    """The demo's K+1 keyframe observations as the scheduler reads them (proprio only)."""
    proprio = getattr(demo, "proprio", None) or {}
    k = len(demo.keyframe_ends)
    if not proprio or any(len(v) != k + 1 for v in proprio.values()):
        raise LexibenchError(f"demo of {demo.task} (seed {demo.env_seed}) has no per-keyframe proprioception; "
                             "collect the demos again (lexibench demos collect)")
    return [Observation(instruction=demo.instruction, keyframe_index=j,
                        proprio={name: np.asarray(arr[j]) for name, arr in proprio.items()})
            for j in range(k + 1)]


def scheduled_steps(demo: Any, monitor: Planner, config: SchedulerConfig | None = None) -> np.ndarray:
    """(K,) the plan step active when each of the demo's K keyframes is chosen, as the
    scheduler with ``config`` and MONITOR ``monitor`` would hold it (phase indices)."""
    steps = [Subtask(instruction=f"{label} {obj}".strip(), action=label, object=obj)
             for label, obj in zip(demo.phases, (list(demo.objects) + [""] * len(demo.phases))[: len(demo.phases)])]
    if not steps:
        raise LexibenchError(f"demo of {demo.task} (seed {demo.env_seed}) has no phases")
    observations = demo_observations(demo)
    sched = Scheduler(_DemoPlan(steps, monitor), config or SchedulerConfig())
    sched.start(demo.instruction, observations[0])
    out = np.zeros(len(observations) - 1, np.int64)
    for k in range(len(out)):
        if k:
            sched.after_keyframe(observations[k])
        out[k] = min(sched.active_index, len(steps) - 1)
    return out


def segment_starts(steps: np.ndarray) -> np.ndarray:
    """(K,) the keyframe at which each keyframe's step became active (where its codes are
    retrieved): a new segment starts wherever the step differs from the previous keyframe's."""
    steps = np.asarray(steps, dtype=np.int64)
    out = np.zeros(len(steps), np.int64)
    for k in range(1, len(steps)):
        out[k] = out[k - 1] if steps[k] == steps[k - 1] else k
    return out


def demo_segments(demos: Sequence[Any], segments: str = "scheduled", monitor: Planner | None = None,
                  config: SchedulerConfig | None = None) -> list[np.ndarray]:
    """Per demo, the step of each keyframe: the scheduler's replay (``scheduled``; MONITOR by
    ``monitor``, default the registry's ``reference`` planner, as the wrapper's default) or the
    keyframe's own phase (``keyframe``)."""
    if segments not in SEGMENTS:
        raise LexibenchError(f"segments must be one of {', '.join(SEGMENTS)}, not {segments!r}")
    if segments == "keyframe":
        return [np.arange(len(d.keyframe_ends), dtype=np.int64) for d in demos]
    if monitor is None:
        from lexibench.plugins import get_registry

        monitor = get_registry().build("planner", "reference")
    return [scheduled_steps(d, monitor, config) for d in demos]


def agreement(per_demo: Sequence[np.ndarray]) -> dict[str, float]:
    """How far a segmentation is from one step per keyframe: the share of keyframes whose
    step is their own phase, the mean lag (phase minus step) and the mean keyframes per segment."""
    ks = [np.arange(len(s)) for s in per_demo]
    steps = np.concatenate(list(per_demo)) if per_demo else np.zeros(0, np.int64)
    own = np.concatenate(ks) if ks else np.zeros(0, np.int64)
    segs = sum(len(np.unique(segment_starts(s))) for s in per_demo)
    n = max(1, len(steps))
    return {"keyframes": float(len(steps)), "own_phase": float(np.mean(steps == own)) if len(steps) else 0.0,
            "mean_lag": float(np.mean(own - steps)) if len(steps) else 0.0, "keyframes_per_segment": n / max(1, segs)}


def _command():
    import click

    @click.command("segments")
    @click.option("--demos", "demos_dir", required=True, type=click.Path(exists=True, file_okay=False),
                  help="Directory of <task>.h5 demo files.")
    @click.option("--scheduler-option", "scheduler_options", multiple=True, metavar="KEY=VALUE",
                  help="A scheduler setting to replay (as the wrapper option of the same name; repeatable).")
    @click.option("--per-task", type=click.IntRange(min=1), default=None, help="Demos per task (default: all).")
    @click.option("--json", "as_json", is_flag=True, help="Print JSON instead of the table.")
    def analyze_segments_cmd(demos_dir, scheduler_options, per_task, as_json):
        """How the scheduler segments the demos: per task, the share of keyframes conditioned on
        their own phase, the mean lag (phases behind) and keyframes per held subtask."""
        import json
        from pathlib import Path

        from tabulate import tabulate

        from lexibench.cli import input_error, parse_options
        from lexibench_plugins.backbones.samples import read_demos

        try:
            config = SchedulerConfig.from_options(known_scheduler_options(parse_options(scheduler_options)))
            files = sorted(Path(demos_dir).glob("*.h5"))
            if not files:
                raise LexibenchError(f"no <task>.h5 demo files in {demos_dir}")
            rows, every = [], []
            for f in files:
                segs = demo_segments(read_demos(f, per_task), config=config)
                every += segs
                rows.append({"task": f.stem, **agreement(segs)})
            rows.append({"task": "all", **agreement(every)})
        except LexibenchError as exc:
            raise input_error(exc) from None
        if as_json:
            click.echo(json.dumps(rows, indent=2))
            return
        click.echo(tabulate([[r["task"], int(r["keyframes"]), round(100 * r["own_phase"], 1), f"{r['mean_lag']:.2f}",
                              f"{r['keyframes_per_segment']:.2f}"] for r in rows],
                            ["task", "keyframes", "own phase %", "mean lag", "keyframes / segment"], tablefmt="simple"))

    return analyze_segments_cmd


def known_scheduler_options(options: Mapping[str, Any]) -> dict[str, Any]:
    """``options`` when every key is a :class:`SchedulerConfig` field (LexibenchError naming the others)."""
    unknown = sorted(set(options) - set(SchedulerConfig.__dataclass_fields__))
    if unknown:
        raise LexibenchError(f"unknown scheduler option(s) {unknown} (known: {sorted(SchedulerConfig.__dataclass_fields__)})")
    return dict(options)


def attach(cli) -> None:
    """Add ``analyze segments`` to the shared ``analyze`` group."""
    from lexibench.cli import ensure_group

    group = ensure_group(cli, "analyze", "Analyze trained lexicon components (codebook, ...).")
    if "segments" not in group.commands:
        group.add_command(_command())

"""The diagnostic probe: does full-task success imply reliable atomic actions? (``lexibench probe``)

Paper, Appendix "Diagnostic Probe of Atomic-Action Invocation" (its Table 3 and the
teaser's right panels). For each task, a fixed set of validation demonstrations (their own
env seeds, never those of the training demos or of an evaluation) is collected with the
scripted expert, keeping only demos with complete keyframe coverage. Then, per demo:

- **full task**: reset to the demo's env seed, run the policy with the task instruction
  for up to the suite's keyframe budget (25 policy calls), judged by the task's success
  predicate;
- **each atomic segment** i, independently: reset to the demo's env seed, replay the
  ground-truth keyframe prefix (keyframes 0..i-1) through the same keyframe executor,
  verify the handoff against the demo (end-effector position error < 2 cm, orientation
  error < 5 degrees, matching gripper state; invalid handoffs are excluded and counted),
  then prompt the policy with that atomic subtask alone (its instruction from the
  AtomAction description grammar; with ``--lexicon`` the wrapper retrieves its codes)
  for at most ``--atom-budget`` keyframes, and judge it strictly: the phase's completion
  predicate (``MSTask.phase_checks``) must hold and the gripper must be in the ground-truth
  endpoint's state.

Deviation from the paper: its judge is GPT-5.4 over three camera views with robot state;
here the judge is the simulator's phase-completion predicate (what a perfect visual judge
would see). The paper's RLBench success detection is the task's own success predicate.

The ``expert`` backbone is probed by replaying the demo's own keyframe for the segment
(a privileged oracle): its ~100% atomic success checks the probe itself (replay, handoff,
predicates and scoring agree), as ``random`` near 0% checks the floor.

Records go to a run directory like any run (``manifest.json`` + ``episodes.jsonl``, one
record per full-task episode or segment, resumable).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from lexibench import atomic
from lexibench.errors import LexibenchError
from lexibench.interfaces import (EpisodeContext, ExecutionStatus, KeyframeAction, Observation, Policy, Subtask,
                                  TaskSpec, context_for)

#: The paper's seven probe tasks.
PROBE_TASKS = ("reach_and_drag", "open_drawer", "place_wine_at_rack_location", "sweep_to_dustpan_of_size",
               "close_jar", "push_buttons", "slide_block_to_color_target")
POSITION_TOLERANCE_M = 0.02
ORIENTATION_TOLERANCE_DEG = 5.0
DEFAULT_ATOM_BUDGET = 3
PROBE_SEED_SUITE = "probe"  # demo seeds are derived under "probe/demos"


# -- handoff -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Handoff:
    """How far the replayed prefix landed from the demo's state at the segment's start."""

    position_error_m: float
    orientation_error_deg: float
    gripper_match: bool

    @property
    def valid(self) -> bool:
        return (self.position_error_m < POSITION_TOLERANCE_M and self.orientation_error_deg < ORIENTATION_TOLERANCE_DEG
                and self.gripper_match)

    def to_dict(self) -> dict[str, Any]:
        return {"valid": self.valid, "position_error_m": round(self.position_error_m, 5),
                "orientation_error_deg": round(self.orientation_error_deg, 3), "gripper_match": self.gripper_match}


def quaternion_angle_deg(q1: Sequence[float], q2: Sequence[float]) -> float:
    """The rotation angle between two unit quaternions (either sign), in degrees."""
    a, b = np.asarray(q1, dtype=np.float64), np.asarray(q2, dtype=np.float64)
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    return float(np.degrees(2.0 * math.acos(min(1.0, abs(float(a @ b))))))


def check_handoff(tcp_position, tcp_quaternion, gripper_open: bool, ref_position, ref_quaternion,
                  ref_gripper_open: bool) -> Handoff:
    """Compare the state after the replayed prefix with the demo's reference state."""
    err = float(np.linalg.norm(np.asarray(tcp_position, dtype=np.float64) - np.asarray(ref_position, dtype=np.float64)))
    return Handoff(err, quaternion_angle_deg(tcp_quaternion, ref_quaternion), bool(gripper_open) == bool(ref_gripper_open))


def reference_state(demo: Any, segment: int) -> tuple[np.ndarray, np.ndarray, bool]:
    """The demo's TCP pose and gripper command when segment ``segment`` starts."""
    if segment == 0:
        frame, gripper_open = 0, True  # every episode starts with the gripper open
    else:
        frame = int(demo.keyframe_ends[segment - 1])
        gripper_open = bool(demo.actions["gripper_open"][segment - 1])
    return demo.state["tcp_position"][frame], demo.state["tcp_quaternion"][frame], gripper_open


def strict_success(phase_holds: bool, gripper_open: bool, endpoint_gripper_open: bool) -> bool:
    """Strict scoring: the phase's effect holds and the gripper is in the GT endpoint's state."""
    return bool(phase_holds) and bool(gripper_open) == bool(endpoint_gripper_open)


def demo_is_complete(demo: Any) -> bool:
    """Complete keyframe coverage: every keyframe labelled, executed and reached; success."""
    k = len(demo.keyframe_ends)
    return (bool(demo.success) and k > 0 and len(demo.phases) == k and len(demo.actions["position"]) == k
            and all(s == ExecutionStatus.REACHED.value for s in demo.statuses))


def demo_action(demo: Any, i: int) -> KeyframeAction:
    """The demo's i-th keyframe as an action."""
    a = demo.actions
    return KeyframeAction(position=tuple(float(v) for v in a["position"][i]),
                          quaternion=tuple(float(v) for v in a["quaternion"][i]),
                          gripper_open=bool(a["gripper_open"][i]), ignore_collisions=bool(a["ignore_collisions"][i]))


def subtask_instructions(demo: Any) -> list[str]:
    """One instruction per phase: the instructional style of the AtomAction description grammar."""
    from .dataset.describe import describe_task

    rows = describe_task(demo.task, demo.instruction, list(demo.phases), list(demo.objects), variation=demo.variation)
    return [r["instructional"] for r in rows]


class DemoReplayOracle(Policy):
    """The expert in the probe: replays the demo's own keyframes of the active segment."""

    privileged = True

    def __init__(self) -> None:
        self._actions: list[KeyframeAction] = []

    def reset(self, context: EpisodeContext) -> None:
        self._actions = []

    def load(self, actions: Sequence[KeyframeAction]) -> None:
        self._actions = list(actions)

    def act(self, observation: Observation) -> KeyframeAction:
        if not self._actions:  # past the segment: hold still (the budget then ends the attempt)
            p = observation.proprio
            return KeyframeAction(position=tuple(float(v) for v in p["tcp_position"]),
                                  quaternion=tuple(float(v) for v in p["tcp_quaternion"]),
                                  gripper_open=bool(p["gripper_open"]))
        return self._actions.pop(0)

    def describe(self) -> dict[str, Any]:
        return {"backbone": "expert", "probe": "replays the demo's ground-truth keyframes (oracle)"}


# -- the probe run -----------------------------------------------------------------------
@dataclass
class ProbeConfig:
    """Everything that determines a probe's records."""

    suite: str
    tasks: tuple[str, ...]
    demos: int
    atom_budget: int
    arm: dict[str, Any]
    simulator_options: dict[str, Any]
    full_task: bool = True

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["tasks"] = list(self.tasks)
        d["probe"] = 1
        return d

    def digest(self) -> str:
        return _sha256(self.to_dict())

    def legacy_digest(self) -> str:
        """The digest while arms also stored a ``lexicon`` flag (a probe begun then resumes)."""
        from lexibench.protocol import legacy_arm_dict

        d = self.to_dict()
        d["arm"] = legacy_arm_dict(d["arm"])
        return _sha256(d)


def _sha256(d: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()


def _tcp(sim: Any) -> tuple[np.ndarray, np.ndarray]:
    raw = sim.env.agent.tcp.pose.raw_pose
    raw = raw.detach().cpu().numpy() if hasattr(raw, "detach") else np.asarray(raw)
    raw = raw.reshape(-1, 7)[0]
    return raw[:3], raw[3:7]


def _phase_holds(sim: Any, index: int) -> bool:
    checks = sim.ms_task.phase_checks
    if checks is None:
        raise LexibenchError(f"task {sim.ms_task.sim_task} has no phase predicates (phase_checks); it cannot be probed")
    preds = checks(sim.env)
    return bool(preds[index](sim.env))


def run_atomic(sim: Any, policy: Policy, task: TaskSpec, demo: Any, segment: int, instruction: str,
               budget: int, oracle: bool) -> dict[str, Any]:
    """One isolated atom: reset, replay the GT prefix, verify the handoff, prompt, judge strictly."""
    t0 = time.perf_counter()
    sim.reset(task, int(demo.env_seed), demo.instruction)
    for i in range(segment):  # replay without rendering: only the handoff is observed
        res = sim.executor.execute(demo_action(demo, i))
        if res.status is ExecutionStatus.UNREACHABLE:
            break
    pos, quat = _tcp(sim)
    ref_pos, ref_quat, ref_open = reference_state(demo, segment)
    handoff = check_handoff(pos, quat, sim.executor.gripper_open, ref_pos, ref_quat, ref_open)
    rec: dict[str, Any] = {"kind": "atomic", "segment": segment, "label": demo.phases[segment],
                           "object": demo.objects[segment], "subtask": instruction, "handoff": handoff.to_dict(),
                           "success": False, "keyframes": 0, "reason": None}
    if not handoff.valid:
        rec["reason"] = "invalid_handoff"
        rec["seconds"] = time.perf_counter() - t0
        return rec
    obs = dataclasses.replace(sim.observe(last_status=None), instruction=instruction)
    context = context_for(policy, EpisodeContext(task=task, instruction=instruction, env_seed=int(demo.env_seed),
                                                 episode_key=f"{task.name}/probe/{segment}", max_keyframes=budget,
                                                 simulator=sim))
    subtask = Subtask(instruction=instruction, action=demo.phases[segment], object=demo.objects[segment])
    if hasattr(policy, "reset_subtask"):  # LexiconVLA: a one-subtask plan, codes retrieved for it
        policy.reset_subtask(context, subtask)
    else:
        policy.reset(context)
    if oracle:
        policy.load([demo_action(demo, segment)])
    endpoint_open = bool(demo.actions["gripper_open"][segment])
    reason = "timeout"
    try:
        for _ in range(budget):
            action = policy.act(obs)
            result = sim.step(action)
            rec["keyframes"] += 1
            if strict_success(_phase_holds(sim, segment), sim.executor.gripper_open, endpoint_open):
                rec["success"], reason = True, "success"
                break
            if result.status is ExecutionStatus.UNREACHABLE:
                reason = "execution_failed"
                break
            obs = dataclasses.replace(result.observation, instruction=instruction)
    except LexibenchError:
        raise
    except Exception as exc:  # a policy failure is a failed atom, never a lost probe
        reason = f"policy_error: {type(exc).__name__}: {exc}"
    rec["reason"] = reason
    rec["seconds"] = time.perf_counter() - t0
    return rec


def collect_probe_demos(sim: Any, suite_name: str, task: TaskSpec, n: int, out_dir: Path) -> list[Any]:
    """The task's validation demos (collected once into ``out_dir``, complete ones only)."""
    from lexibench_plugins.maniskill.demos import collect_task, load_demos

    path = out_dir / f"{task.name}.h5"
    if not path.exists():
        collect_task(sim, f"{suite_name}/{PROBE_SEED_SUITE}", task, n, out_dir, observations=False)
    demos = [d for d in load_demos(path) if demo_is_complete(d)]
    return demos[:n]


def probe(config: ProbeConfig, run_dir: str | Path, registry=None, progress=None) -> dict[str, Any]:
    """Run (or resume) a probe into ``run_dir``; returns a summary."""
    from lexibench.executors import build_policy
    from lexibench.plugins import get_registry
    from lexibench.protocol import ArmConfig, EpisodeKey
    from lexibench.runner import run_episode
    from lexibench.store import RunStore, environment_info
    from lexibench.suite import resolve_suite

    registry = registry or get_registry()
    suite = resolve_suite(config.suite)
    unknown = [t for t in config.tasks if t not in {s.name for s in suite.tasks}]
    if unknown:
        raise LexibenchError(f"suite {suite.name} has no task {', '.join(unknown)}")
    arm = ArmConfig(**config.arm)
    store = RunStore(run_dir)
    done = {r["key"] for r in store.existing_records(config.to_dict(), config.digest(), (config.legacy_digest(),))}
    sim = registry.build("simulator", suite.simulator, **{**suite.simulator_options, **config.simulator_options})
    oracle = arm.backbone == "expert" and not arm.wrapper
    policy = DemoReplayOracle() if oracle else build_policy(registry, arm)
    status = "interrupted"
    ran = 0
    try:
        sim.check()
        store.open(config.to_dict(), config.digest(), 0, {"environment": environment_info(), "kind": "probe"},
                   also=(config.legacy_digest(),))
        for name in config.tasks:
            task = suite.task(name)
            sim.validate_task(task)
            demos = collect_probe_demos(sim, suite.name, task, config.demos, Path(run_dir) / "demos")
            for d_index, demo in enumerate(demos):
                base = {"arm": arm.name, "task": task.name, "split": task.split, "demo": d_index,
                        "env_seed": int(demo.env_seed), "seed": 0, "episode": d_index}
                if config.full_task and f"{task.name}/demo{d_index}/full" not in done:
                    key = EpisodeKey(task.name, 0, d_index)
                    if oracle:
                        rec = {"kind": "full", "success": bool(demo.success), "keyframes": len(demo.phases),
                               "reason": "success" if demo.success else "timeout", "note": "the expert's own demo"}
                    else:
                        rec = run_episode(sim, policy, task, key, int(demo.env_seed), arm.name)
                        rec = {k: v for k, v in rec.items() if k not in ("key", "seed", "episode")}
                        rec["kind"] = "full"
                    store.append({**base, **rec, "key": f"{task.name}/demo{d_index}/full"})
                    ran += 1
                instructions = subtask_instructions(demo)
                for seg in range(len(demo.phases)):
                    key = f"{task.name}/demo{d_index}/seg{seg}"
                    if key in done:
                        continue
                    rec = run_atomic(sim, policy, task, demo, seg, instructions[seg], config.atom_budget, oracle)
                    store.append({**base, **rec, "key": key})
                    ran += 1
                    if progress:
                        progress(task.name, d_index, seg, rec)
        status = "complete"
    finally:
        store.close(status)
        sim.close()
        policy.close()
    return {"run_dir": str(run_dir), "ran": ran, "status": status}


# -- tables and picture ------------------------------------------------------------------
def probe_frames(runs: Sequence[str | Path]):
    """(per-task table, per-action table) DataFrames over one or more probe run directories."""
    import pandas as pd

    from lexibench.store import iter_runs

    rows = []
    for path, manifest, records in iter_runs([str(r) for r in runs]):
        if manifest.get("kind") != "probe":
            raise LexibenchError(f"{path} is not a probe run (run `lexibench probe` first)")
        rows.extend(records)
    if not rows:
        raise LexibenchError("the probe runs hold no records yet")
    df = pd.DataFrame(rows)
    full = df[df["kind"] == "full"]
    atoms = df[df["kind"] == "atomic"].copy()
    atoms["valid"] = atoms["handoff"].map(lambda h: bool(h and h.get("valid")))
    valid = atoms[atoms["valid"]]
    per_task = pd.DataFrame({
        "full_sr": full.groupby(["task", "arm"])["success"].mean() * 100,
        "atomic_sr": valid.groupby(["task", "arm"])["success"].mean() * 100,
        "segments": atoms.groupby(["task", "arm"]).size(),
        "invalid_handoffs": atoms[~atoms["valid"]].groupby(["task", "arm"]).size(),
    }).fillna({"invalid_handoffs": 0}).reset_index()
    per_action = (valid.groupby(["label", "arm", "task"])["success"].mean() * 100).reset_index(name="atomic_sr")
    return per_task, per_action


def render_probe(runs: Sequence[str | Path]) -> str:
    """The Table-3-style text: per task 'full SR / atomic SR' per policy, then atomic SR per action."""
    from tabulate import tabulate

    per_task, per_action = probe_frames(runs)
    arms = sorted(per_task["arm"].unique())
    lines = ["Diagnostic probe: full-task SR / atomic SR (%), valid handoffs only"]
    rows = []
    for task, grp in per_task.groupby("task"):
        cells = {r.arm: f"{_fmt(r.full_sr)} / {_fmt(r.atomic_sr)}" for r in grp.itertuples()}
        inval = int(grp["invalid_handoffs"].sum())
        rows.append([task, *[cells.get(a, "-") for a in arms], int(grp["segments"].max()), inval])
    lines.append(tabulate(rows, headers=["task", *arms, "segments", "invalid handoffs"]))
    lines.append("")
    lines.append("Atomic SR per action type across tasks (%): mean, min-max over tasks")
    rows = []
    for label, grp in per_action.groupby("label"):
        cells = []
        for a in arms:
            g = grp[grp["arm"] == a]["atomic_sr"]
            cells.append(f"{g.mean():.1f} ({g.min():.0f}-{g.max():.0f}, {len(g)} tasks)" if len(g) else "-")
        rows.append([label, *cells])
    lines.append(tabulate(rows, headers=["action", *arms]))
    return "\n".join(lines)


def _fmt(v: float) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.1f}"


def plot_probe(runs: Sequence[str | Path], out_png: str | Path) -> Path:
    """The teaser's bottom-right picture: full-task SR against mean atomic SR, one point per policy."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    per_task, _ = probe_frames(runs)
    fig, ax = plt.subplots(figsize=(4.5, 4))
    for arm, grp in per_task.groupby("arm"):
        x, y = grp["atomic_sr"].mean(), grp["full_sr"].mean()
        ax.scatter([x], [y], s=60)
        ax.annotate(arm, (x, y), textcoords="offset points", xytext=(5, 5))
    ax.plot([0, 100], [0, 100], ls="--", c="grey", lw=0.8)
    ax.set_xlim(-5, 105), ax.set_ylim(-5, 105)
    ax.set_xlabel("mean atomic SR (%)"), ax.set_ylabel("full-task SR (%)")
    ax.set_title("Full-task vs atomic success")
    fig.tight_layout()
    out = Path(out_png)
    with atomic.atomic_path(out, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=120)
    plt.close(fig)
    return out


# -- CLI ---------------------------------------------------------------------------------
import click  # noqa: E402  (click is a core dependency; kept below the library code)


@click.command("probe")
@click.option("--backbone", required=True, help="Backbone plugin name (expert = the oracle check, random = the floor).")
@click.option("--backbone-option", "backbone_options", multiple=True, metavar="KEY=VALUE",
              help="Option passed to the backbone factory (repeatable).")
@click.option("--lexicon", is_flag=True, help="Wrap the backbone with LexiconVLA (codes retrieved per atom).")
@click.option("--planner", default=None, help="Planner plugin for --lexicon.")
@click.option("--wrapper", default="lexiconvla", show_default=True, help="Wrapper plugin used by --lexicon.")
@click.option("--suite", "suite_name", default="rlbench26", show_default=True, help="Suite the tasks come from.")
@click.option("--tasks", "task_names", default=",".join(PROBE_TASKS), show_default=True,
              help="Comma-separated tasks (default: the paper's seven probe tasks).")
@click.option("--demos", "n_demos", type=click.IntRange(min=1), default=10, show_default=True,
              help="Validation demos per task.")
@click.option("--atom-budget", type=click.IntRange(min=1, max=25), default=DEFAULT_ATOM_BUDGET, show_default=True,
              help="Keyframes a policy gets for one isolated atom.")
@click.option("--no-full-task", is_flag=True, help="Probe the atoms only.")
@click.option("--sim-option", "sim_options", multiple=True, metavar="KEY=VALUE", help="Simulator option override.")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="Run directory [default: results/probe-<backbone>[-lexicon]]; an existing one is resumed.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None,
              help="Also write the full-vs-atomic picture here [default: <run>/probe.png].")
def probe_cmd(backbone, backbone_options, lexicon, planner, wrapper, suite_name, task_names, n_demos, atom_budget,
              no_full_task, sim_options, out, plot_path):
    """Diagnostic probe: full-task success vs each atomic action executed alone from its demo start state."""
    from lexibench.cli import parse_options
    from lexibench.evaluate import arm_from_cli, results_root

    if planner and not lexicon:
        raise LexibenchError("--planner is only used with --lexicon")
    arm = arm_from_cli(backbone, lexicon, planner, wrapper, parse_options(backbone_options))
    tasks = tuple(t.strip() for t in task_names.split(",") if t.strip())
    if not tasks:
        raise LexibenchError(f"--tasks {task_names!r} names no task")
    config = ProbeConfig(suite=suite_name, tasks=tasks, demos=n_demos, atom_budget=atom_budget, arm=arm.to_dict(),
                         simulator_options=parse_options(sim_options), full_task=not no_full_task)
    run_dir = Path(out) if out else results_root() / f"probe-{backbone}{'-lexicon' if lexicon else ''}"

    def progress(task, demo, seg, rec):
        mark = "ok" if rec["success"] else ("--" if rec["reason"] == "invalid_handoff" else "x")
        click.echo(f"  {task} demo {demo} segment {seg} ({rec['label']}): {mark}", err=True)

    probe(config, run_dir, progress=progress)
    click.echo(render_probe([run_dir]))
    png = plot_probe([run_dir], plot_path or Path(run_dir) / "probe.png")
    click.echo(f"run directory: {run_dir}; picture: {png}")


@click.command("probe-table")
@click.argument("runs", nargs=-1, required=True, type=click.Path())
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None, help="Write the picture here.")
def probe_table_cmd(runs, plot_path):
    """Print the probe table of one or more probe runs (one column per policy)."""
    click.echo(render_probe(runs))
    if plot_path:
        click.echo(f"picture: {plot_probe(runs, plot_path)}")

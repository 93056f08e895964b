"""A gallery of a suite: a start and an end image per task from one rollout, and a page.

``lexibench suites show NAME --render DIR`` runs one episode per task (seed 0, episode 0,
the same derived env seed a run uses) with a backbone (the scripted expert by default),
saves the first camera's RGB at reset and after the last keyframe, and writes
``DIR/README.md`` showing them, so a person can see what each task is.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .errors import LexibenchError
from .executors import build_policy
from .interfaces import EpisodeContext, ExecutionStatus, Observation, context_for
from .plugins import get_registry
from .protocol import ArmConfig, EpisodeKey, derive_env_seed, variation_index
from .suite import Suite


def _frame(obs: Observation | None) -> np.ndarray | None:
    if obs is None or not obs.cameras:
        return None
    name = "front" if "front" in obs.cameras else next(iter(obs.cameras))
    rgb = obs.cameras[name].get("rgb")
    return None if rgb is None else np.asarray(rgb)[..., :3].astype(np.uint8)


def render_gallery(suite: Suite, out: Path, backbone: str = "expert", sim_options: dict[str, Any] | None = None,
                   progress=None) -> list[dict[str, Any]]:
    """Roll out every task once and write the images and ``README.md``; returns one row per task."""
    from PIL import Image

    registry = get_registry()
    sim = registry.build("simulator", suite.simulator, **{**suite.simulator_options, **(sim_options or {})})
    rows = []
    try:
        sim.check()
        policy = build_policy(registry, ArmConfig(backbone, backbone))
        out.mkdir(parents=True, exist_ok=True)
        for task in suite.tasks:
            key = EpisodeKey(task.name, 0, 0)
            env_seed = derive_env_seed(suite.name, task.name, 0, 0)
            instruction = task.instruction_for(variation_index(env_seed, 1 + len(task.variations)))
            obs = sim.reset(task, env_seed, instruction)
            start, last = _frame(obs), obs
            policy.reset(context_for(policy, EpisodeContext(task, obs.instruction or instruction, env_seed, str(key),
                                                            task.max_keyframes, sim)))
            success, k = False, 0
            for k in range(1, task.max_keyframes + 1):
                result = sim.step(policy.act(last))
                last = result.observation or last
                if result.success or result.status == ExecutionStatus.UNREACHABLE:
                    success = result.success
                    break
            end = _frame(last)
            if start is None or end is None:
                raise LexibenchError(f"simulator {suite.simulator!r} returned no camera image for {task.name}")
            Image.fromarray(start).save(out / f"{task.name}_start.png")
            Image.fromarray(end).save(out / f"{task.name}_end.png")
            rows.append({"task": task.name, "split": task.split, "instruction": obs.instruction or instruction,
                         "success": success, "keyframes": k})
            if progress:
                progress(rows[-1])
        policy.close()
    finally:
        sim.close()
    lines = [f"# Gallery: suite `{suite.name}`", "",
             f"One rollout per task with the `{backbone}` backbone (seed 0, episode 0): the scene at reset "
             "and after the last keyframe.", "",
             "| task | split | instruction | start | end | success | keyframes |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['task']} | {r['split']} | {r['instruction']} | ![]({r['task']}_start.png) | "
                     f"![]({r['task']}_end.png) | {'yes' if r['success'] else 'no'} | {r['keyframes']} |")
    (out / "README.md").write_text("\n".join(lines) + "\n")
    return rows

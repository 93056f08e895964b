"""PullCubeTool: use an L-shaped tool to pull an out-of-reach cube closer.

**Task Description**
A blue cube lies beyond the Panda's comfortable reach; a red L-shaped tool (a 20 cm
handle with a 5 cm hook) lies near the robot. The Panda grasps the tool, hooks it behind
the cube and drags the cube toward its base. The goal is defined relative to the robot
(within 0.6 m of its base), which the cameras see, so the built-in ``PullCubeTool-v1`` is
used unchanged.

**Randomizations**
- the tool's xy position is uniform in [-0.3, -0.1]^2, its orientation fixed
- the cube's x is uniform in [0.05, 0.25], y in [-0.25, 0.05], its yaw in +-30 degrees

**Success Conditions**
- the cube's xy is within 0.6 m of the robot base's xy

**Atomic-Action Sequence**
approach (tool) -> grasp (tool) -> lift (tool) -> transfer (tool, over the far side of the
cube) -> approach (cube, the hook lowered behind it) -> pull (cube, toward the robot);
if the cube is still too far (closed loop), once more: lift (tool) -> transfer (tool) ->
approach (cube) -> pull (cube)

**Phase predicates** (``phase_checks``): keyed by each phase's (label, object), not by its
position, because the expert's closed-loop retry appends phases after the declared six:
the returned list holds the declared phases' predicates in order, and indexing past its
end gives the predicate of the retry phase found there (lift, transfer, approach, pull,
repeating), so keyframe ``k`` of an episode with any number of retries is judged by
``checks[k]``.

- approach (tool): the open hand within 3 cm of the pre-grasp above the handle (computed
  at reset, as the expert computes it), not holding the tool
- grasp (tool): the tool is held
- lift (tool): held, 3 cm above its height at reset
- transfer (tool): held, the TCP within 3 cm of the point beyond the cube's far side at
  carry height (from the cube's current position)
- approach (cube): held, the TCP within 3 cm of one of the hook-lowering points behind the
  cube
- pull (cube): the task's success (the cube within 0.6 m of the robot base); a pull that
  leaves the cube too far fails it, which is why the expert retries
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np

from ..experts.common import back_off
from ..experts.pull_cube_tool import expert, hook_points, over_cube_point, tool_grasp_pose
from .base import MSTask, register_task
from .parts_builtins import held, pos, success
from .parts_surface import tcp_near

#: The declared phases (one hook-and-pull) and the phases each retry appends, as
#: (label, object) pairs.
PHASES = (("approach", "tool"), ("grasp", "tool"), ("lift", "tool"), ("transfer", "tool"), ("approach", "cube"),
          ("pull", "cube"))
RETRY_PHASES = (("lift", "tool"), ("transfer", "tool"), ("approach", "cube"), ("pull", "cube"))


class LabelKeyedChecks(list):
    """The declared phases' predicates, in order (a plain list of them to iterate or take
    ``len`` of), where an index past the end names a retry phase: ``checks[k]`` for
    ``k >= len(checks)`` is the predicate of ``RETRY_PHASES[(k - len) % 4]``'s (label,
    object). ``for_phase(label, obj)`` looks a predicate up by its key directly."""

    def __init__(self, by_key: dict, declared: Sequence[tuple[str, str]], retry: Sequence[tuple[str, str]]):
        super().__init__(by_key[k] for k in declared)
        self.by_key = dict(by_key)
        self.retry = tuple(retry)

    def key_at(self, k: int) -> tuple[str, str]:
        """The (label, object) of keyframe ``k`` of an episode (declared phases, then retries)."""
        n = len(self)
        return PHASES[k] if k < n else self.retry[(k - n) % len(self.retry)]

    def __getitem__(self, k):
        if isinstance(k, (int, np.integer)) and k >= len(self):
            return self.by_key[self.key_at(int(k))]
        return super().__getitem__(k)

    def for_phase(self, label: str, obj: str) -> Callable[[Any], bool]:
        return self.by_key[(label, obj)]


def phase_checks(env: Any) -> LabelKeyedChecks:
    """The predicates of PullCubeTool's phases, built right after reset (see the module doc)."""
    e = getattr(env, "unwrapped", env)
    tool = e.l_shape_tool
    pre = np.asarray(back_off(tool_grasp_pose(e), 0.05).p, dtype=np.float64)  # as the expert aims at reset
    rest = float(pos(tool)[2])

    def u(env):
        return getattr(env, "unwrapped", env)

    by_key = {
        ("approach", "tool"): lambda env: tcp_near(u(env), pre) and not held(env, tool),
        ("grasp", "tool"): lambda env: held(env, tool),
        ("lift", "tool"): lambda env: held(env, tool) and float(pos(tool)[2]) > rest + 0.03,
        ("transfer", "tool"): lambda env: held(env, tool) and tcp_near(u(env), over_cube_point(u(env))),
        ("approach", "cube"): lambda env: held(env, tool) and any(tcp_near(u(env), p) for p in hook_points(u(env))),
        ("pull", "cube"): success,
    }
    return LabelKeyedChecks(by_key, PHASES, RETRY_PHASES)


TASK = register_task(MSTask(
    sim_task="PullCubeTool-v1",
    env_id="PullCubeTool-v1",
    instruction="use the L-shaped tool to pull the cube toward you",
    variations=(
        "grab the hook and drag the blue cube closer",
        "hook the far cube with the red tool and pull it back",
        "pick up the tool and use it to bring the cube within reach",
    ),
    expert=expert,
    phases=tuple(label for label, _ in PHASES),
    phase_objects=tuple(obj for _, obj in PHASES),
    phase_checks=phase_checks,
))

"""PushButtons: press one to three coloured buttons in the named order.

**Task Description**
Three push buttons stand on the table, each a grey square housing with a round coloured
cap that slides down into it against a return spring (a prismatic joint with a PD drive
back to its rest height). The instruction names one, two or three of them in order
("push the red button, then the blue button"); the Panda closes its gripper and presses
each named cap down in turn. As in RLBench's ``push_buttons`` the buttons not named are
distractors.

**Randomizations**
- the three caps' colours: three distinct colours of ``PALETTE`` (RLBench's colour names)
- how many buttons to press, uniform in {1, 2, 3}; the targets are the first ones of the
  three in a random order
- each button's xy uniform in x in [-0.12, 0.12], y in [-0.2, 0.2] (at least 0.12 m apart),
  its yaw uniform

**Success Conditions**
- every named button has been pressed (its cap went down past ``PRESSED_FRACTION`` of
  its travel) in the named order, and no other button has been pressed. A press is
  latched when it happens (the spring pushes the cap back up afterwards), as RLBench
  registers a button press.

**Atomic-Action Sequence**
per named button: approach (hover over its cap, the gripper closes) -> press (down on the cap)
"""

from __future__ import annotations

from typing import Any

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.push_buttons import expert, hover_pose
from .base import MSTask, register_task
from .parts_mechanisms import BUTTON_TRAVEL, button_links, cap_rest_top_z, set_color, spring, tcp_near
from .scene import LexiTableEnv, build_articulation, joint, link, set_pose, yaw_quat


@register_env("PushButtons-v1", max_episode_steps=200)
class PushButtonsEnv(LexiTableEnv):
    """Three spring-loaded buttons; press the named ones in order."""

    NUM_BUTTONS = 3
    PALETTE = ("red", "maroon", "lime", "green", "blue", "navy", "yellow", "cyan", "magenta", "orange",
               "purple", "teal", "azure", "violet", "rose", "olive", "white", "black")
    X_RANGE = (-0.12, 0.12)
    Y_RANGE = (-0.2, 0.2)
    MIN_SPACING = 0.12
    #: The cap must go down past this fraction of its travel for a press to count.
    PRESSED_FRACTION = 0.5
    SPRING_STIFFNESS = 300.0  # N/m
    SPRING_DAMPING = 5.0

    def _load_objects(self, options: dict):
        self.buttons = []
        for i in range(self.NUM_BUTTONS):
            art = build_articulation(self.scene, f"button{i}", button_links("", "red"),
                                     initial_pose=sapien.Pose([0.0, 0.25 * i, 0.0]))
            spring(joint(art, "cap"), self.SPRING_STIFFNESS, self.SPRING_DAMPING)
            self.buttons.append(art)
        self.colors: list[str] = []
        self.targets: list[int] = []
        self.press_order: list[int] = []

    def _init_objects(self, rng: np.random.Generator):
        colors = rng.choice(len(self.PALETTE), self.NUM_BUTTONS, replace=False)
        self.colors = [self.PALETTE[int(c)] for c in colors]
        n = int(rng.randint(1, self.NUM_BUTTONS + 1))
        self.targets = list(range(n))
        xy = _spread(rng, self.NUM_BUTTONS, self.X_RANGE, self.Y_RANGE, self.MIN_SPACING)
        for art, color, p in zip(self.buttons, self.colors, xy):
            set_pose(art, [p[0], p[1], 0.0], yaw_quat(float(rng.uniform(-np.pi, np.pi))))
            art.set_qpos(np.zeros(1))
            art.set_qvel(np.zeros(1))
            set_color(link(art, "cap"), color)
        self.press_order = []

    # ---- state
    def depression(self, i: int) -> float:
        return float(self.buttons[i].get_qpos()[0, 0])

    def cap_top(self, i: int) -> np.ndarray:
        """World position of button ``i``'s cap top centre at rest."""
        p = self.buttons[i].pose.sp.p
        return np.array([p[0], p[1], p[2] + cap_rest_top_z()])

    def _latch(self) -> None:
        for i in range(self.NUM_BUTTONS):
            if i not in self.press_order and self.depression(i) > self.PRESSED_FRACTION * BUTTON_TRAVEL:
                self.press_order.append(i)

    def evaluate(self):
        self._latch()  # called after every physics step by ManiSkill's step()
        return super().evaluate()

    def _success(self) -> bool:
        return self.press_order == self.targets

    def instruction_fields(self) -> dict[str, str]:
        names = [self.colors[i] for i in self.targets]
        return {"buttons": ", then the ".join(f"{c} button" for c in names), "colors": ", ".join(names)}


def _spread(rng: np.random.Generator, n: int, xr, yr, spacing: float) -> list[np.ndarray]:
    """``n`` xy points uniform in the box, pairwise at least ``spacing`` apart (rejection)."""
    for _ in range(1000):
        pts = [np.array([rng.uniform(*xr), rng.uniform(*yr)]) for _ in range(n)]
        if all(np.linalg.norm(a - b) >= spacing for k, a in enumerate(pts) for b in pts[k + 1:]):
            return pts
    raise RuntimeError("could not place the buttons")


def phases(env: Any) -> tuple[str, ...]:
    return ("approach", "press") * len(env.unwrapped.targets)


def phase_objects(env: Any) -> tuple[str, ...]:
    e = env.unwrapped
    return tuple(f"{e.colors[i]} button" for i in e.targets for _ in range(2))


def phase_checks(env: Any) -> list:
    e = env.unwrapped
    checks = []
    for k, i in enumerate(e.targets):
        checks.append(lambda env, i=i: tcp_near(env, hover_pose(env.unwrapped, i)))
        checks.append(lambda env, k=k: env.unwrapped.press_order[:k + 1] == env.unwrapped.targets[:k + 1])
    return checks


TASK = register_task(MSTask(
    sim_task="PushButtons-v1",
    env_id="PushButtons-v1",
    instruction="push the {buttons}",
    variations=(
        "press the {buttons}",
        "push down the {buttons}",
        "hit the {buttons}",
    ),
    expert=expert,
    phases=phases,
    phase_objects=("button",) * 6,  # the longest episode (three buttons); see phase_objects()
    phase_checks=phase_checks,
))

"""A third-party lexibench backbone: grasp the highest point of the scene from above.

It uses only what its observations hold (the fused point cloud), as every learned policy
must. Keyframes: pre-grasp 10 cm above the highest point, descend, close, lift.
"""

from __future__ import annotations

import numpy as np

from lexibench.hookspecs import hookimpl
from lexibench.interfaces import EpisodeContext, KeyframeAction, Observation, Policy

__version__ = "0.1.0"

#: The gripper pointing straight down: 180 degrees about x, as (w, x, y, z).
TOP_DOWN = np.array([0.0, 1.0, 0.0, 0.0])


class TopGrasp(Policy):
    """Pre-grasp above the highest point, descend, close the gripper, lift."""

    def __init__(self, approach_height: float = 0.10, lift_height: float = 0.15, min_z: float = 0.005):
        self.approach_height = approach_height
        self.lift_height = lift_height
        self.min_z = min_z  # ignore the table plane

    def reset(self, context: EpisodeContext) -> None:
        self.target: np.ndarray | None = None
        self.step = 0

    def act(self, observation: Observation) -> KeyframeAction:
        if self.target is None:
            cloud = observation.point_cloud
            if cloud is None or len(cloud) == 0:
                raise ValueError("TopGrasp needs a point cloud in its observations")
            above = cloud[cloud[:, 2] > self.min_z]
            pts = above if len(above) else cloud
            self.target = pts[np.argmax(pts[:, 2]), :3].astype(np.float64)
        offsets = [self.approach_height, 0.0, 0.0, self.lift_height]
        opens = [True, True, False, False]
        i = min(self.step, len(offsets) - 1)
        self.step += 1
        pos = self.target + np.array([0.0, 0.0, offsets[i]])
        return KeyframeAction(pos, TOP_DOWN, gripper_open=opens[i], ignore_collisions=i in (1, 2),
                              info={"phase": ["approach", "approach", "grasp", "lift"][i]})

    def describe(self) -> dict:
        return {"approach_height": self.approach_height, "lift_height": self.lift_height}


@hookimpl
def register_backbones(register):
    register("topgrasp", TopGrasp, "grasp the highest point of the point cloud from above (example plugin)")

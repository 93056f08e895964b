"""An episode as ManiSkill's trajectory format holds it: env actions, env states, flags.

ManiSkill's tools (``mani_skill.trajectory.replay_trajectory``, which replays a
demonstration and converts its observation and control modes, and
``ManiSkillTrajectoryDataset``) read, per ``traj_<i>`` group of an ``.h5`` file:
``actions`` (T, action dim) in the recorded control mode, ``terminated`` / ``truncated`` /
``success`` (T,), ``env_states`` (the env's state dict before the first step and after
each one: ``actors/<name>`` and ``articulations/<name>``, (T + 1, dim)) and ``obs``; and in
the JSON sidecar ``env_info`` (``env_id``, ``env_kwargs``, ``max_episode_steps``) and, per
episode, ``episode_id``, ``episode_seed``, ``reset_kwargs`` and ``control_mode``.

:class:`EnvTrajectory` records the first four while a keyframe executor steps the env
(``pd_joint_pos``: 7 arm joint targets and the gripper command per control step). Lexibench's
demos write them beside their own keyframe data (:mod:`.demos`), so ManiSkill's replay of a
demo file reproduces the expert's episode step for step.
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from .observations import as_numpy

#: The env kwargs lexibench builds every ManiSkill env with (``simulator._build`` adds the
#: observation mode, the backends, the env count and the task's own kwargs).
BUILD_KWARGS = {"control_mode": "pd_joint_pos", "robot_uids": "panda",
                # keyframe episodes are judged by evaluate(); dense rewards would cost ~0.3 ms a step
                "reward_mode": "none"}
#: What a replay of a recorded episode builds its env with: the kwargs that matter to the
#: physics; cameras and render settings only change what is rendered.
REPLAY_ENV_KWARGS = {**BUILD_KWARGS, "obs_mode": "none", "sim_backend": "physx_cpu"}

#: ``reset_kwargs`` options of every recorded episode: the simulator rebuilds the scene at
#: each reset (``fresh_scene``), and a replay must build the same scene from the same seed.
RESET_OPTIONS = {"reconfigure": True}


def _state_row(state: Mapping[str, Any]) -> dict[str, Any]:
    """One env's state dict (nested; leading batch dim of 1 dropped) as float32 numpy."""
    out: dict[str, Any] = {}
    for key, value in state.items():
        if isinstance(value, Mapping):
            out[key] = _state_row(value)
        else:
            arr = as_numpy(value).astype(np.float32)
            out[key] = arr[0] if arr.ndim > 1 else arr
    return out


def _stack(rows: list[dict[str, Any]]) -> dict[str, Any]:
    first = rows[0]
    return {k: (_stack([r[k] for r in rows]) if isinstance(v, dict) else np.stack([r[k] for r in rows]))
            for k, v in first.items()}


class EnvTrajectory:
    """What one env did since the episode's reset, in ManiSkill's trajectory terms."""

    def __init__(self, env: Any):
        self.env = env
        self.actions: list[np.ndarray] = []
        self.terminated: list[bool] = []
        self.success: list[bool] = []
        self.states: list[dict[str, Any]] = []

    def start(self) -> None:
        """Call right after the env's reset: forget the last episode, keep the first state."""
        self.actions, self.terminated, self.success = [], [], []
        self.states = [_state_row(self.env.unwrapped.get_state_dict())]

    def record(self, action: np.ndarray, step_return: tuple) -> None:
        """One control step: the action sent and what ``env.step`` returned."""
        _obs, _reward, terminated, _truncated, info = step_return
        self.actions.append(np.asarray(action, dtype=np.float32).copy())
        self.terminated.append(bool(as_numpy(terminated).reshape(-1)[0]))
        self.success.append(bool(as_numpy(info.get("success", False)).reshape(-1)[0]))
        self.states.append(_state_row(self.env.unwrapped.get_state_dict()))

    def arrays(self) -> dict[str, Any] | None:
        """``actions``, ``terminated``, ``truncated``, ``success`` (T,) and ``env_states``
        (nested, (T + 1, dim)); None before the first reset."""
        if not self.states:
            return None
        t = len(self.actions)
        return {
            "actions": np.stack(self.actions) if t else np.zeros((0, 8), dtype=np.float32),
            "terminated": np.asarray(self.terminated, dtype=bool),
            # no time limit wraps a keyframe episode: it ends at success or at the keyframe cap
            "truncated": np.zeros(t, dtype=bool),
            "success": np.asarray(self.success, dtype=bool),
            "env_states": _stack(self.states),
        }


def write_group(g: Any, traj: Mapping[str, Any]) -> None:
    """Write ``traj`` (:meth:`EnvTrajectory.arrays`) into h5 group ``g`` the way ManiSkill does."""
    for name in ("actions", "terminated", "truncated", "success"):
        g.create_dataset(name, data=np.asarray(traj[name]))

    def nested(parent: Any, name: str, value: Any) -> None:
        if isinstance(value, Mapping):
            sub = parent.create_group(name)
            for k, v in value.items():
                nested(sub, k, v)
        else:
            parent.create_dataset(name, data=np.asarray(value, dtype=np.float32), compression="gzip")

    nested(g, "env_states", traj["env_states"])


def read_group(g: Any) -> dict[str, Any] | None:
    """What :func:`write_group` wrote into ``g`` (None when the group holds none of it)."""
    import h5py

    if "env_states" not in g or not isinstance(g.get("actions"), h5py.Dataset):
        return None

    def nested(node: Any) -> Any:
        return {k: nested(v) for k, v in node.items()} if isinstance(node, h5py.Group) else node[()]

    return {"actions": g["actions"][()], "terminated": g["terminated"][()], "truncated": g["truncated"][()],
            "success": g["success"][()], "env_states": nested(g["env_states"])}


def episode_entry(seed: int) -> dict[str, Any]:
    """The ManiSkill fields of one episode's JSON entry."""
    return {"episode_seed": int(seed), "reset_kwargs": {"seed": int(seed), "options": dict(RESET_OPTIONS)},
            "control_mode": REPLAY_ENV_KWARGS["control_mode"]}

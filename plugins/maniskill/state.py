"""Dense robot state, read after every physics (control) step, for the atomic-action dataset.

Raw values only; the 39-D encoder vector (6-D rotation etc.) is derived later from these.

Fields (name: dimension), all float32:

- ``tcp_position`` (3), ``tcp_quaternion`` (4, wxyz): the ``panda_hand_tcp`` link, world frame.
- ``joint_positions`` (7), ``joint_velocities`` (7): the arm joints.
- ``joint_torques`` (7): measured joint torques, the component about the joint axis of
  the force the parent link exerts on the child through each arm joint
  (``PhysxArticulation.get_link_incoming_joint_forces``). ``robot.get_qf()`` is not used:
  it holds only user-applied forces and is always zero. ManiSkill disables gravity on the
  robot's links (its "balance passive force" gravity compensation), so these torques are
  what the joint drives exert for inertia, contacts and held objects, not the arm's own
  weight.
- ``finger_positions`` (2): the two finger joints (0.04 m = open).
- ``gripper_contact_forces`` (6): the net contact force on the left finger link (3, N,
  world frame) then on the right finger link (3).
- ``gripper_closed`` (1): the gripper command in force at that step (1 = closed).
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: name -> dimension of every recorded field, in a fixed order.
STATE_FIELDS: dict[str, int] = {
    "tcp_position": 3,
    "tcp_quaternion": 4,
    "joint_positions": 7,
    "joint_velocities": 7,
    "joint_torques": 7,
    "finger_positions": 2,
    "gripper_contact_forces": 6,
    "gripper_closed": 1,
}

ARM_DOF = 7


def empty_trajectory() -> dict[str, np.ndarray]:
    """A trajectory with zero steps (every field shaped (0, dim))."""
    return {k: np.zeros((0, d), dtype=np.float32) for k, d in STATE_FIELDS.items()}


class RobotStateRecorder:
    """Reads :data:`STATE_FIELDS` from a Panda agent; one instance per env.

    On the CPU backend it reads the SAPIEN objects directly (numpy, no torch round trips)
    because it runs every physics step and must stay cheap (well under a millisecond).
    On the GPU backend it reads ManiSkill's batched tensors for sub-scene 0.
    """

    def __init__(self, env: Any):
        self.env = env
        agent = env.agent
        self.agent = agent
        self.robot = agent.robot
        self.gpu = bool(env.scene.gpu_sim_enabled)
        active = self.robot.get_active_joints()
        if len(active) < ARM_DOF + 2:
            raise ValueError(f"expected a 7-DoF arm with two finger joints, got {len(active)} active joints")
        links = self.robot.get_links()
        index = {link.name: i for i, link in enumerate(links)}
        # The incoming joint force of a link is indexed by the link (its child side).
        self._torque_rows = np.array([index[j.child_link.name] for j in active[:ARM_DOF]])
        self._finger_names = [agent.finger1_link.name, agent.finger2_link.name]
        self._frames: list[np.ndarray] = []
        if not self.gpu:
            self._art = self.robot._objs[0]
            self._tcp = agent.tcp._objs[0]

    def read(self, gripper_closed: bool) -> np.ndarray:
        """The current state as one flat float32 vector in :data:`STATE_FIELDS` order."""
        if self.gpu:
            return self._read_gpu(gripper_closed)
        art = self._art
        qpos = art.get_qpos()
        qvel = art.get_qvel()
        pose = self._tcp.entity_pose
        torques = art.get_link_incoming_joint_forces()[self._torque_rows, 3]
        forces = self.robot.get_net_contact_forces(self._finger_names).numpy().reshape(-1)
        return np.concatenate(
            [pose.p, pose.q, qpos[:ARM_DOF], qvel[:ARM_DOF], torques, qpos[ARM_DOF:ARM_DOF + 2],
             forces, [1.0 if gripper_closed else 0.0]]
        ).astype(np.float32)

    def _read_gpu(self, gripper_closed: bool) -> np.ndarray:
        # Not exercised on the CPU-only test machines; follows ManiSkill's GPU data layout
        # (articulation-major tensors indexed by the articulation's _data_index).
        import torch

        px = self.env.scene.px
        qpos = self.robot.get_qpos()[0]
        qvel = self.robot.get_qvel()[0]
        raw = self.agent.tcp.pose.raw_pose[0]
        px.gpu_fetch_articulation_link_incoming_joint_forces()
        f = px.cuda_articulation_link_incoming_joint_forces.torch()
        rows = torch.as_tensor(self._torque_rows, device=f.device)
        torques = f[self.robot._data_index[0], rows, 3]
        forces = self.robot.get_net_contact_forces(self._finger_names)[0].reshape(-1)
        vec = torch.cat(
            [raw, qpos[:ARM_DOF], qvel[:ARM_DOF], torques.to(qpos.device), qpos[ARM_DOF:ARM_DOF + 2],
             forces.to(qpos.device), torch.tensor([1.0 if gripper_closed else 0.0], device=qpos.device)]
        )
        return vec.detach().cpu().numpy().astype(np.float32)

    # -- accumulation ---------------------------------------------------------------
    def clear(self) -> None:
        """Forget recorded frames (at the start of a keyframe)."""
        self._frames = []

    def record(self, gripper_closed: bool) -> None:
        """Append the current state."""
        self._frames.append(self.read(gripper_closed))

    def __len__(self) -> int:
        return len(self._frames)

    def trajectory(self) -> dict[str, np.ndarray]:
        """The recorded frames as name -> (T, dim) float32 arrays."""
        if not self._frames:
            return empty_trajectory()
        return split_state(np.stack(self._frames))


def split_state(flat: np.ndarray) -> dict[str, np.ndarray]:
    """Split (T, 37) flat state rows into the named fields of :data:`STATE_FIELDS`."""
    out, i = {}, 0
    for name, dim in STATE_FIELDS.items():
        out[name] = np.ascontiguousarray(flat[:, i:i + dim], dtype=np.float32)
        i += dim
    return out

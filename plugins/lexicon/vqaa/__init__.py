"""VQAA: the Vector-Quantized Atomic Action model that learns the LexiconVLA lexicon.

Two frozen codebooks learned from atomic-action segments: a global codebook (one code per
segment) and a shared detail codebook (``N_d`` codes per segment), trained with NSVQ through
a conditional flow-matching trajectory decoder (Atomic Action-NSVQ) and the visual objectives
of V3A (Visual-Atomic Action Alignment). See ``docs/vqaa.md``.

Importing this package imports nothing heavy; the submodules import torch.
"""

from __future__ import annotations

#: The 39-D layout of one timestep of an atomic-action segment (paper, Eq. 1): name -> slice.
LAYOUT = {
    "ee_pos": slice(0, 3),
    "ee_rot6d": slice(3, 9),
    "joint_pos": slice(9, 16),
    "joint_vel": slice(16, 23),
    "joint_torque": slice(23, 30),
    "gripper_qpos": slice(30, 32),
    "gripper_force": slice(32, 38),
    "gripper_state": slice(38, 39),
}
#: Grouped feature projections Phi: end effector (9), joints (21), gripper measurements (8).
GROUPS = {"ee": slice(0, 9), "joints": slice(9, 30), "gripper": slice(30, 38)}
GRIPPER_STATE = 38
INPUT_DIM = 39
EE_DIM = 9

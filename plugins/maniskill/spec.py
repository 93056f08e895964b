"""The ManiSkill simulator's observation and action spec (``lexibench spec``).

One plain-data description of what a policy receives and returns, built from the
simulator's options (cameras, image size, workspace crop, execution limits), so it always
says what this simulator instance does. ``CONTRIBUTING.md`` documents every field named
here (``tests/maniskill/test_spec.py`` keeps the two equal).
"""

from __future__ import annotations

from typing import Any

from .execution import GRIPPER_STEPS, POSITION_TOLERANCE, ROTATION_TOLERANCE_DEG

#: The Franka Panda's reach from its shoulder (Franka's data sheet), where the robot stands,
#: and its shoulder (the joint-2 axis, 0.333 m above the base: Franka's kinematics, d1).
PANDA_REACH_M = 0.855
ROBOT_BASE_XYZ = (-0.615, 0.0, 0.0)
PANDA_SHOULDER_XYZ = (-0.615, 0.0, 0.333)


def _hw(image_size: Any) -> tuple[int, int]:
    if isinstance(image_size, int):
        return image_size, image_size
    width, height = image_size
    return int(height), int(width)


def simulator_spec(sim: Any) -> dict[str, Any]:
    """The spec of a :class:`~.simulator.ManiSkillSimulator` with its current options."""
    h, w = _hw(sim.image_size)
    lo, hi = ([round(float(v), 4) for v in b] for b in sim.workspace_bounds.tolist())
    camera = {
        "rgb": {"shape": [h, w, 3], "dtype": "uint8", "range": [0, 255]},
        "depth": {"shape": [h, w], "dtype": "float32", "unit": "m", "note": "0 where the ray hits nothing"},
        "segmentation": {"shape": [h, w], "dtype": "int32",
                         "note": "ManiSkill's per-scene actor/link ids (the robot's links are ids of its articulation)"},
        "intrinsic": {"shape": [3, 3], "dtype": "float32", "unit": "px", "note": "OpenCV pinhole"},
        "extrinsic": {"shape": [4, 4], "dtype": "float32", "frame": "world -> camera",
                      "note": "OpenCV convention: x right, y down, z forward"},
    }
    observation = {
        "instruction": {"dtype": "str", "note": "the episode's instruction; a task has variations of its wording, "
                                                "one chosen per episode from the env seed"},
        "keyframe_index": {"dtype": "int", "range": [0, None], "note": "keyframes executed so far in the episode"},
        "cameras": {"names": list(sim.cameras), "per_camera": camera,
                    "note": "fixed cameras in the world frame; the wrist camera rides on the panda_hand link"},
        "point_cloud": {
            "shape": ["N", 6], "dtype": "float32", "frame": "world", "unit": "m (xyz), [0, 1] (rgb)",
            "columns": ["x", "y", "z", "r", "g", "b"], "enabled": bool(sim.compute_point_cloud),
            "note": "fused from every camera's depth; pixels with no depth return and the robot's own links are "
                    "dropped; the table and every object are kept; cropped to workspace_bounds",
        },
        "proprio": {
            "gripper_open": {"dtype": "bool", "note": "the gripper command in force"},
            "finger_positions": {"shape": [2], "dtype": "float32", "unit": "m", "range": [0.0, 0.04],
                                 "note": "each finger's joint position (0 closed, 0.04 fully open)"},
            "joint_positions": {"shape": [7], "dtype": "float32", "unit": "rad", "note": "the arm's joints"},
            "tcp_position": {"shape": [3], "dtype": "float32", "unit": "m", "frame": "world"},
            "tcp_quaternion": {"shape": [4], "dtype": "float32", "frame": "world", "order": "w, x, y, z"},
            "keyframe_index": {"dtype": "int", "note": "as Observation.keyframe_index"},
        },
        "last_status": {"dtype": "ExecutionStatus | None",
                        "values": ["reached", "unreachable", "timed_out"],
                        "note": "how the previous keyframe ended; None right after reset"},
        "extras": {"dtype": "dict", "note": "empty from the simulator; a wrapper may add entries "
                                            "(LexiconVLA: extras['lexicon'] with the subtask and its codes)"},
    }
    action = {
        "position": {"shape": [3], "dtype": "float", "unit": "m", "frame": "world",
                     "note": "the end effector's (TCP's) target position"},
        "quaternion": {"shape": [4], "dtype": "float", "frame": "world", "order": "w, x, y, z",
                       "note": "the TCP's target orientation (normalised by the executor)"},
        "gripper_open": {"dtype": "bool", "note": "the gripper command after the motion"},
        "ignore_collisions": {"dtype": "bool",
                              "note": "false: the planner avoids every scene object it is not touching; true: only "
                                      "the robot's self-collisions are checked (PerAct's convention)"},
        "info": {"dtype": "dict", "note": "JSON-serialisable; logged in the record's steps[].info"},
    }
    execution = {
        "order": "move the TCP to the pose (screw motion, else RRTConnect), then set the gripper",
        "max_steps_per_keyframe": int(sim.max_steps_per_keyframe),
        "gripper_steps": int(GRIPPER_STEPS),
        "rrt_planning_time_s": float(sim.rrt_planning_time),
        "reached_tolerance": {"position_m": float(POSITION_TOLERANCE), "rotation_deg": float(ROTATION_TOLERANCE_DEG)},
        "statuses": {"reached": "the pose was reached within the tolerance",
                     "unreachable": "no plan to the pose (IK or planning failed): the episode ends (execution_failed)",
                     "timed_out": "the motion used up max_steps_per_keyframe before reaching the pose"},
        "workspace_bounds": {"low": lo, "high": hi, "unit": "m", "frame": "world",
                             "note": "the point-cloud crop (sim option workspace_bounds)"},
        "reachable_region": {"robot_base": list(ROBOT_BASE_XYZ), "shoulder": list(PANDA_SHOULDER_XYZ),
                             "reach_m": PANDA_REACH_M,
                             "note": "Franka Panda standing at robot_base facing +x; poses farther than reach_m "
                                     "from its shoulder, or that IK cannot solve with the gripper's orientation, "
                                     "are unreachable"},
        "success": "the task's own predicate, evaluated after every keyframe",
    }
    return {"simulator": sim.name, "observation": observation, "action": action, "execution": execution}

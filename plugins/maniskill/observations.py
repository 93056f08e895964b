"""Cameras, fused point cloud and proprioception for any ManiSkill env, without per-task code.

Cameras are installed by subclassing the env's class at run time and overriding
``_default_sensor_configs``: the env then builds exactly our cameras (and not its own
default ones, which would cost render time at every observation). The wrist camera is a
plain camera mounted on the ``panda_hand`` link at the pose of ManiSkill's
``panda_wristcam`` RealSense, without that robot's 425k-triangle camera mesh.

Fixed cameras are placed in the world frame of ManiSkill's table-top convention (robot
base at x = -0.615 facing +x, table top at z = 0, objects around the origin). Every view
can be moved with ``camera_poses`` overrides.
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping, Sequence

import numpy as np

#: Every view a simulator can be asked for; front and wrist are the default pair.
CAMERA_NAMES = ("front", "left_shoulder", "right_shoulder", "overhead", "wrist")

#: Fixed views: world-frame eye, target and vertical field of view (radians).
FIXED_VIEWS: dict[str, dict[str, Any]] = {
    # Facing the robot from the far side of the table, like RLBench's front camera.
    "front": {"eye": [0.6, 0.0, 0.45], "target": [-0.1, 0.0, 0.1], "fov": 1.0},
    # Behind and beside the robot's shoulders, looking down at the table.
    "left_shoulder": {"eye": [-0.45, 0.55, 0.65], "target": [0.05, 0.0, 0.0], "fov": 1.0},
    "right_shoulder": {"eye": [-0.45, -0.55, 0.65], "target": [0.05, 0.0, 0.0], "fov": 1.0},
    # Nearly straight down (a small x offset keeps look_at's up vector well defined).
    "overhead": {"eye": [0.02, 0.0, 1.05], "target": [0.0, 0.0, 0.0], "fov": 1.0},
}

#: The wrist camera, mounted on this link (the pose is ManiSkill's panda_wristcam camera).
WRIST_LINK = "panda_hand"
WRIST_FOV = float(np.pi / 2)

#: Default point-cloud crop: the table-top workspace in front of the robot (metres).
DEFAULT_WORKSPACE_BOUNDS = ((-0.35, -0.45, -0.005), (0.35, 0.45, 0.6))


def wrist_mount_pose():
    """The camera pose in the ``panda_hand`` frame (from panda_v3.urdf's camera_link).

    SAPIEN cameras look along their local +x axis; this pose makes it look along the
    hand's +z (the approach direction), from just behind the fingers.
    """
    import sapien
    from transforms3d.euler import euler2quat

    mount = sapien.Pose([0.035, 0.0, 0.036], euler2quat(0.0, -np.pi / 2, np.pi))
    return mount * sapien.Pose([0.0, 0.02, 0.0115])


def validate_camera_names(cameras: Iterable[str]) -> tuple[str, ...]:
    """The camera names as a tuple; unknown or duplicate names are a ValueError."""
    names = tuple(cameras)
    unknown = [c for c in names if c not in CAMERA_NAMES]
    if unknown:
        raise ValueError(f"unknown camera(s) {unknown}; choose from {list(CAMERA_NAMES)}")
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate camera names in {list(names)}")
    if not names:
        raise ValueError(f"cameras is empty; give at least one of {list(CAMERA_NAMES)}")
    return names


def validate_camera_poses(camera_poses: Any, cameras: Sequence[str]) -> dict[str, dict[str, Any]]:
    """``camera_poses`` checked: a mapping from a camera of ``cameras`` to ``eye`` / ``target``
    (3 numbers, metres; not for the wrist camera) and ``fov`` (radians in (0, pi)); else ValueError."""
    import math

    if camera_poses is None:
        return {}
    if not isinstance(camera_poses, Mapping):
        raise ValueError(f"camera_poses must map a camera name to its pose, not {camera_poses!r}")
    out: dict[str, dict[str, Any]] = {}
    for name, view in camera_poses.items():
        if name not in cameras:
            raise ValueError(f"camera_poses names {name!r}, which is not one of the cameras {list(cameras)}")
        if not isinstance(view, Mapping):
            raise ValueError(f"camera_poses[{name}] must be a mapping of eye, target, fov, not {view!r}")
        allowed = ("fov",) if name == "wrist" else ("eye", "target", "fov")
        unknown = sorted(set(view) - set(allowed))
        if unknown:
            raise ValueError(f"camera_poses[{name}] has unknown key(s) {unknown} (allowed: {list(allowed)})")
        for key in ("eye", "target"):
            if key in view:
                v = view[key]
                if not (isinstance(v, (list, tuple)) and len(v) == 3 and all(
                        isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)):
                    raise ValueError(f"camera_poses[{name}].{key} must be 3 numbers (metres), not {v!r}")
        if "fov" in view:
            f = view["fov"]
            if isinstance(f, bool) or not isinstance(f, (int, float)) or not 0.0 < f < math.pi:
                raise ValueError(f"camera_poses[{name}].fov must be radians in (0, pi), not {f!r}")
        if "eye" in view and "target" in view and list(view["eye"]) == list(view["target"]):
            raise ValueError(f"camera_poses[{name}]: eye and target are the same point")
        out[name] = dict(view)
    return out


def camera_configs(env: Any, cameras: Sequence[str], image_size: int | Sequence[int],
                   camera_poses: Mapping[str, Mapping[str, Any]] | None = None) -> list:
    """ManiSkill CameraConfigs for ``cameras`` (called inside the env, once the agent is loaded)."""
    from mani_skill.sensors.camera import CameraConfig
    from mani_skill.utils import sapien_utils

    if isinstance(image_size, int):
        width = height = int(image_size)
    else:
        width, height = (int(v) for v in image_size)
    overrides = dict(camera_poses or {})
    configs = []
    for name in cameras:
        view = {**FIXED_VIEWS.get(name, {}), **dict(overrides.get(name, {}))}
        if name == "wrist":
            link = env.agent.robot.links_map[WRIST_LINK]
            configs.append(CameraConfig(name, wrist_mount_pose(), width, height, float(view.get("fov", WRIST_FOV)),
                                        0.01, 10.0, mount=link))
        else:
            pose = sapien_utils.look_at(eye=view["eye"], target=view["target"])
            configs.append(CameraConfig(name, pose, width, height, float(view["fov"]), 0.01, 10.0))
    return configs


_SUBCLASSES: dict[tuple, type] = {}


def env_class_with_cameras(env_cls: type, cameras: Sequence[str], image_size: int | Sequence[int],
                           camera_poses: Mapping[str, Mapping[str, Any]] | None = None) -> type:
    """A subclass of ``env_cls`` whose sensors are exactly ``cameras``.

    Works for any ManiSkill ``BaseEnv`` subclass: the override only replaces the list of
    sensor configs the env builds in ``_setup_sensors``; agent-mounted sensors of the
    robot (none for plain ``panda``) are kept by ManiSkill as usual.
    """
    key = (env_cls, tuple(cameras), repr(image_size), repr(sorted((camera_poses or {}).items())))
    if key not in _SUBCLASSES:
        names, size, poses = tuple(cameras), image_size, dict(camera_poses or {})

        def _default_sensor_configs(self):
            return camera_configs(self, names, size, poses)

        _SUBCLASSES[key] = type(
            f"Lexibench{env_cls.__name__}",
            (env_cls,),
            {"_default_sensor_configs": property(_default_sensor_configs), "__module__": __name__},
        )
    return _SUBCLASSES[key]


def robot_segmentation_ids(env: Any) -> np.ndarray:
    """Segmentation ids of every link of the robot (to drop robot points from the cloud)."""
    from mani_skill.utils.structs import Link

    robot = env.agent.robot
    ids = [i for i, obj in env.segmentation_id_map.items()
           if isinstance(obj, Link) and obj.articulation is robot]
    return np.array(sorted(ids), dtype=np.int32)


def as_numpy(x: Any) -> np.ndarray:
    """A ManiSkill value (a torch tensor on any device, or array-like) as a numpy array."""
    return x.detach().cpu().numpy() if hasattr(x, "detach") else np.asarray(x)


def camera_images(obs: Mapping[str, Any], cameras: Sequence[str]) -> dict[str, dict[str, np.ndarray]]:
    """Per-camera numpy images and calibration from ManiSkill's unflattened observation.

    rgb: HxWx3 uint8; depth: HxW float32 metres (0 = no return); segmentation: HxW int32
    (ManiSkill per-scene ids); intrinsic: 3x3; extrinsic: 4x4 world-to-camera in the
    OpenCV convention (x right, y down, z forward).
    """
    out = {}
    for name in cameras:
        data = obs["sensor_data"][name]
        param = obs["sensor_param"][name]
        extrinsic = np.eye(4, dtype=np.float32)
        extrinsic[:3, :] = as_numpy(param["extrinsic_cv"])[0]
        out[name] = {
            "rgb": np.ascontiguousarray(as_numpy(data["rgb"])[0], dtype=np.uint8),
            # ManiSkill encodes depth as int16 millimetres.
            "depth": as_numpy(data["depth"])[0, ..., 0].astype(np.float32) / 1000.0,
            "segmentation": as_numpy(data["segmentation"])[0, ..., 0].astype(np.int32),
            "intrinsic": as_numpy(param["intrinsic_cv"])[0].astype(np.float32),
            "extrinsic": extrinsic,
        }
    return out


def depth_to_world(depth: np.ndarray, intrinsic: np.ndarray, extrinsic: np.ndarray) -> np.ndarray:
    """Back-project an HxW depth image (metres) to HxWx3 world points (OpenCV pinhole model)."""
    h, w = depth.shape
    u, v = np.meshgrid(np.arange(w, dtype=np.float32) + 0.5, np.arange(h, dtype=np.float32) + 0.5)
    fx, fy, cx, cy = intrinsic[0, 0], intrinsic[1, 1], intrinsic[0, 2], intrinsic[1, 2]
    cam = np.stack([(u - cx) / fx * depth, (v - cy) / fy * depth, depth], axis=-1)
    cam_to_world = np.linalg.inv(extrinsic.astype(np.float64))
    return (cam.reshape(-1, 3) @ cam_to_world[:3, :3].T + cam_to_world[:3, 3]).reshape(h, w, 3).astype(np.float32)


def fused_point_cloud(images: Mapping[str, Mapping[str, np.ndarray]], bounds: Sequence[Sequence[float]],
                      exclude_ids: np.ndarray | None = None) -> np.ndarray:
    """(N, 6) float32 world xyz + rgb in [0, 1] from every camera, cropped to ``bounds``.

    Pixels without a depth return and pixels whose segmentation id is in ``exclude_ids``
    (the robot's links) are dropped.
    """
    lo, hi = np.asarray(bounds[0], dtype=np.float32), np.asarray(bounds[1], dtype=np.float32)
    parts = []
    for cam in images.values():
        depth = cam["depth"]
        xyz = depth_to_world(depth, cam["intrinsic"], cam["extrinsic"]).reshape(-1, 3)
        keep = depth.reshape(-1) > 0
        if exclude_ids is not None and len(exclude_ids):
            keep &= ~np.isin(cam["segmentation"].reshape(-1), exclude_ids)
        keep &= np.all((xyz >= lo) & (xyz <= hi), axis=1)
        rgb = cam["rgb"].reshape(-1, 3)[keep].astype(np.float32) / 255.0
        parts.append(np.concatenate([xyz[keep], rgb], axis=1))
    if not parts:
        return np.zeros((0, 6), dtype=np.float32)
    return np.concatenate(parts, axis=0).astype(np.float32)


def proprio(env: Any, gripper_open: bool, keyframe_index: int) -> dict[str, Any]:
    """What a real robot also knows: gripper command, finger and arm joints, TCP pose."""
    qpos = as_numpy(env.agent.robot.get_qpos())[0]
    raw = as_numpy(env.agent.tcp.pose.raw_pose)[0]
    return {
        "gripper_open": bool(gripper_open),
        "finger_positions": qpos[7:9].astype(np.float32),
        "joint_positions": qpos[:7].astype(np.float32),
        "tcp_position": raw[:3].astype(np.float32),
        "tcp_quaternion": raw[3:7].astype(np.float32),
        "keyframe_index": int(keyframe_index),
    }

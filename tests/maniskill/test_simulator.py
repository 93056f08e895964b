"""The ManiSkill simulator on the CPU backend: keyframe execution, state, observations.

One simulator (one PickCube env, about 5 s to build) serves the whole module; each test
resets it. A throwaway MSTask is registered for the module so these tests do not depend
on the task library's choices (instructions, variants).
"""

from __future__ import annotations


import numpy as np
import pytest

pytest.importorskip("mani_skill")

from lexibench.errors import LexibenchError  # noqa: E402
from lexibench.interfaces import ExecutionStatus, KeyframeAction, TaskSpec  # noqa: E402

SIM_TASK = "lexibench-test/PickCube"
BOUNDS = ((-0.3, -0.3, 0.0), (0.3, 0.3, 0.5))


@pytest.fixture(scope="module")
def sim():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator
    from lexibench_plugins.maniskill.tasks import TASKS, MSTask, load_all

    load_all()  # so get_task's lazy loading cannot collide with our entry later
    TASKS[SIM_TASK] = MSTask(sim_task=SIM_TASK, env_id="PickCube-v1", instruction="pick up the red cube")
    simulator = ManiSkillSimulator(sim_backend="cpu", cameras=("front", "wrist"), workspace_bounds=BOUNDS)
    try:
        yield simulator
    finally:
        simulator.close()
        TASKS.pop(SIM_TASK, None)


SPEC = TaskSpec(name="pick", sim_task=SIM_TASK, split="seen")


def _tcp(sim):
    raw = sim.env.agent.tcp.pose.raw_pose[0].numpy().astype(np.float64)
    return raw[:3], raw[3:]


def _quat_about_z(q, deg):
    """Rotate wxyz quaternion q by ``deg`` about the world z axis."""
    a = np.radians(deg) / 2
    w1, x1, y1, z1 = np.cos(a), 0.0, 0.0, np.sin(a)
    w2, x2, y2, z2 = q
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def test_keyframe_reaches_target_within_1cm_and_5deg(sim):
    from lexibench_plugins.maniskill.execution import pose_error

    sim.reset(SPEC, env_seed=1, instruction="pick up the red cube")
    p0, q0 = _tcp(sim)
    target_p, target_q = p0 + np.array([0.08, -0.06, -0.07]), _quat_about_z(q0, 30.0)
    result = sim.step(KeyframeAction(target_p, target_q, gripper_open=True, ignore_collisions=False))
    assert result.status is ExecutionStatus.REACHED, result.info
    p, q = _tcp(sim)
    dp, dr = pose_error(p, q, target_p, target_q)
    assert dp <= 0.01 and dr <= 5.0
    assert 0 < result.sim_steps <= sim.max_steps_per_keyframe
    assert result.info["planner"] in ("screw", "rrt_connect")
    assert result.observation is not None and result.observation.last_status is ExecutionStatus.REACHED
    assert result.observation.keyframe_index == 1


def test_a_keyframe_at_the_current_pose_is_reached(sim):
    """A policy that repeats its keyframe asks for (nearly) the pose the arm is at: 0.1 mm
    away, mplib's screw planner succeeds with an empty path, which holds the arm (it raised
    an IndexError, a simulator_error that ended the episode)."""
    sim.reset(SPEC, env_seed=1, instruction="")
    p0, q0 = _tcp(sim)
    result = sim.step(KeyframeAction(p0 + [1e-4, 0.0, 0.0], q0, gripper_open=True))
    assert result.status is ExecutionStatus.REACHED, result.info
    assert result.info["planner"] == "screw" and result.info["waypoints"] == 1, result.info


def test_unreachable_pose_fails_fast_without_moving(sim):
    sim.reset(SPEC, env_seed=2, instruction="")
    p0, q0 = _tcp(sim)
    result = sim.step(KeyframeAction(p0 + np.array([2.0, 0.0, 0.0]), q0, gripper_open=False))
    assert result.status is ExecutionStatus.UNREACHABLE
    assert result.sim_steps == 0
    # IK rejects it before any path planner runs (mplib's screw planner alone would take seconds)
    assert result.info["ik"] != "Success" and "screw" not in result.info and "rrt_connect" not in result.info
    p, _ = _tcp(sim)
    assert np.linalg.norm(p - p0) < 1e-3
    assert result.observation.proprio["gripper_open"] is True  # unreachable: the gripper is not actuated


def test_planner_crash_falls_back_to_rrt_not_a_simulator_error(sim, monkeypatch):
    """mplib's screw planner can raise (TOPP: "Fail to parameterize path"); the keyframe
    then goes to RRTConnect, as any failed screw plan does, instead of ending the episode."""
    sim.reset(SPEC, env_seed=1, instruction="")
    p0, q0 = _tcp(sim)
    planner = sim._current.executor.planner

    def broken(*a, **k):
        raise RuntimeError("Fail to parameterize path")

    monkeypatch.setattr(planner, "plan_screw", broken)
    result = sim.step(KeyframeAction(p0 + np.array([0.05, 0.0, -0.03]), q0, gripper_open=True))
    assert result.info["screw"] == "RuntimeError: Fail to parameterize path"
    assert result.info["planner"] == "rrt_connect" and result.status is ExecutionStatus.REACHED


def test_rrt_failure_is_retried_with_a_longer_time_limit(sim, monkeypatch):
    """RRTConnect's limit is wall-clock: a failed first try (as under CPU load) is retried
    once with RRT_RETRY_FACTOR times the limit; the keyframe is reached, and the info says so."""
    from lexibench_plugins.maniskill.execution import RRT_RETRY_FACTOR

    sim.reset(SPEC, env_seed=1, instruction="")
    p0, q0 = _tcp(sim)
    planner = sim._current.executor.planner
    real, limits = planner.plan_qpos_to_qpos, []

    def slow_first(*a, planning_time, **k):
        limits.append(planning_time)
        return {"status": "RRT Failed. Approximate solution"} if len(limits) == 1 else real(*a, planning_time=planning_time, **k)

    monkeypatch.setattr(planner, "plan_screw", lambda *a, **k: {"status": "screw plan failed"})
    monkeypatch.setattr(planner, "plan_qpos_to_qpos", slow_first)
    result = sim.step(KeyframeAction(p0 + np.array([0.05, 0.0, -0.03]), q0, gripper_open=True))
    base = sim._current.executor.rrt_planning_time
    assert limits == [base, RRT_RETRY_FACTOR * base]
    assert result.info["rrt_retry"] is True and result.info["rrt_connect"] == "RRT Failed. Approximate solution"
    assert result.info["planner"] == "rrt_connect" and result.status is ExecutionStatus.REACHED


def test_one_planning_query_gets_one_rrt_plan(sim, monkeypatch):
    """mplib's IK restarts (C rand) and RRTConnect's samples (OMPL's clock-seeded generator)
    are seeded from the query before every keyframe: planning the same query twice around
    an obstacle, with other random draws in between, gives the same joint path."""
    import mplib.pymp.collision_detection.fcl as fcl

    from lexibench_plugins.maniskill.execution import query_seed, seed_planning

    sim.reset(SPEC, env_seed=1, instruction="")
    executor = sim._current.executor
    _, q0 = _tcp(sim)
    wall = fcl.CollisionObject(fcl.Box(np.array([0.3, 0.02, 0.24])), np.array([0.1, -0.12, 0.12]),
                               np.array([1.0, 0.0, 0.0, 0.0]))
    executor.planner.set_normal_object("test-wall", wall)
    monkeypatch.setattr(executor.planner, "plan_screw", lambda *a, **k: {"status": "screw plan failed"})
    action = KeyframeAction(np.array([-0.1, -0.3, 0.05]), q0, gripper_open=True, ignore_collisions=False)
    try:
        paths = []
        for other in (11, 12):
            seed_planning(other)  # whatever drew random numbers before must not matter
            executor.planner.pinocchio_model.get_random_configuration()
            plan, planner, _ = executor.plan(action)
            assert planner == "rrt_connect" and plan is not None
            paths.append(plan["position"])
    finally:
        executor.planner.remove_normal_object("test-wall")
    assert paths[0].shape == paths[1].shape and np.array_equal(paths[0], paths[1])
    assert query_seed(np.zeros(9), np.ones(7)) == query_seed(np.zeros(9), np.ones(7)) > 0
    assert query_seed(np.zeros(9), np.ones(7)) != query_seed(np.zeros(9), np.full(7, 0.5))


def test_collision_flag_is_respected(sim):
    """A TCP target at the table top collides with the table unless collisions are ignored."""
    sim.reset(SPEC, env_seed=3, instruction="")
    _, q0 = _tcp(sim)
    target = np.array([0.0, -0.15, -0.002])
    checked = sim.step(KeyframeAction(target, q0, gripper_open=True, ignore_collisions=False))
    assert checked.status is ExecutionStatus.UNREACHABLE
    assert checked.info["collision_shapes"] >= 2  # table and cube at least
    ignored = sim.step(KeyframeAction(target, q0, gripper_open=True, ignore_collisions=True))
    # A plan exists when collisions are ignored; the table then stops the fingers.
    assert ignored.status in (ExecutionStatus.TIMED_OUT, ExecutionStatus.REACHED)
    assert ignored.sim_steps > 0


def _pick_and_place(sim, env_seed):
    """Reset with ``env_seed`` and grasp the cube and carry it to the goal: the results."""
    sim.reset(SPEC, env_seed=env_seed, instruction="")
    env = sim.env
    cube = env.cube.pose.raw_pose[0].numpy()
    _, q0 = _tcp(sim)
    # Align the gripper's closing axis with a cube face: rotate by the cube's yaw.
    yaw = np.degrees(2 * np.arctan2(cube[6], cube[3])) % 90.0
    q = _quat_about_z(q0, -yaw)
    steps = [
        KeyframeAction(cube[:3] + [0, 0, 0.08], q, True, False),
        KeyframeAction(cube[:3], q, False, True),
        KeyframeAction(env.goal_site.pose.p[0].numpy(), q, False, True),
    ]
    return [sim.step(a) for a in steps]


def test_pick_and_place_success_is_judged_by_evaluate(sim):
    results = _pick_and_place(sim, 4)
    env = sim.env
    assert all(r.status is ExecutionStatus.REACHED for r in results), [r.info for r in results]
    assert bool(env.agent.is_grasping(env.cube)[0])
    assert results[-1].success is True
    assert results[0].success is False
    # The grasp keyframe closed the gripper: state flag and contact forces show it.
    traj = results[1].trajectory
    assert traj["gripper_closed"][0, 0] == 0.0  # the motion runs with the gripper still open
    assert traj["gripper_closed"][-1, 0] == 1.0  # then it closes
    forces = traj["gripper_contact_forces"][-1]
    assert np.linalg.norm(forces[:3]) > 1.0 and np.linalg.norm(forces[3:]) > 1.0
    assert results[-1].observation.proprio["gripper_open"] is False


def test_state_fields_and_shapes(sim):
    from lexibench_plugins.maniskill.state import STATE_FIELDS

    sim.reset(SPEC, env_seed=5, instruction="")
    p0, q0 = _tcp(sim)
    result = sim.step(KeyframeAction(p0 + [0.05, 0.05, -0.05], q0, gripper_open=False))
    traj = result.trajectory
    assert list(traj) == list(STATE_FIELDS)
    assert STATE_FIELDS == {"tcp_position": 3, "tcp_quaternion": 4, "joint_positions": 7, "joint_velocities": 7,
                            "joint_torques": 7, "finger_positions": 2, "gripper_contact_forces": 6,
                            "gripper_closed": 1}
    for name, dim in STATE_FIELDS.items():
        assert traj[name].shape == (result.sim_steps, dim), name
        assert traj[name].dtype == np.float32
        assert np.all(np.isfinite(traj[name]))
    np.testing.assert_allclose(np.linalg.norm(traj["tcp_quaternion"], axis=1), 1.0, atol=1e-4)
    np.testing.assert_allclose(traj["tcp_position"][-1], _tcp(sim)[0], atol=1e-5)
    assert np.abs(traj["joint_torques"]).max() > 0.1  # not get_qf(), which is always zero
    assert set(np.unique(traj["gripper_closed"])) <= {0.0, 1.0}
    assert traj["gripper_closed"][-1, 0] == 1.0  # the keyframe closed the gripper
    assert traj["finger_positions"][-1].max() < 0.03  # and the fingers closed


def test_measured_torques_match_the_joint_drives(sim):
    """Measured torques agree with the PD drive law computed from the same state."""
    from lexibench_plugins.maniskill.state import RobotStateRecorder, split_state

    sim.reset(SPEC, env_seed=6, instruction="")
    env = sim.env
    art = env.agent.robot._objs[0]
    joints = art.get_active_joints()[:7]
    recorder = RobotStateRecorder(env)
    q0 = art.get_qpos()[:7].copy()
    measured, drive = [], []
    env._obs_mode = "none"  # stepping the env directly: do not render every step
    for i in range(30):
        env.step(np.hstack([q0 + 0.2 * np.sin(0.2 * i + np.arange(7)), 1.0]))
        measured.append(split_state(recorder.read(False)[None])["joint_torques"][0])
        q, qd = art.get_qpos()[:7], art.get_qvel()[:7]
        drive.append([np.clip(j.stiffness * (j.get_drive_target()[0] - q[k])
                              + j.damping * (j.get_drive_velocity_target()[0] - qd[k]),
                              -j.force_limit, j.force_limit) for k, j in enumerate(joints)])
    env._obs_mode = "rgb+depth+segmentation"
    measured, drive = np.array(measured), np.array(drive)
    # Compared where the drives do real work (> 2 N m on average); the wrist joints carry
    # almost nothing, so their torques are dominated by the one-substep offset between the
    # measurement (taken during the last physics substep) and the state after it.
    loaded = np.abs(drive).mean(axis=0) > 2.0
    assert loaded.sum() >= 3
    for k in np.flatnonzero(loaded):
        assert np.corrcoef(measured[:, k], drive[:, k])[0, 1] > 0.9, k


def test_observation_images_point_cloud_and_proprio(sim):
    from lexibench_plugins.maniskill.observations import depth_to_world

    obs = sim.reset(SPEC, env_seed=7, instruction="pick up the red cube")
    assert obs.instruction == "pick up the red cube" and obs.keyframe_index == 0 and obs.last_status is None
    assert set(obs.cameras) == {"front", "wrist"}
    for cam in obs.cameras.values():
        assert cam["rgb"].shape == (128, 128, 3) and cam["rgb"].dtype == np.uint8
        assert cam["depth"].shape == (128, 128) and cam["depth"].dtype == np.float32
        assert cam["segmentation"].shape == (128, 128) and cam["segmentation"].dtype == np.int32
        assert cam["intrinsic"].shape == (3, 3) and cam["extrinsic"].shape == (4, 4)
        rot = cam["extrinsic"][:3, :3]
        np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-4)
        assert np.all(cam["depth"] >= 0) and cam["depth"].max() < 10.0
    env = sim.env
    from lexibench_plugins.maniskill.observations import robot_segmentation_ids

    robot_ids = robot_segmentation_ids(env)
    assert len(robot_ids) >= 10
    assert np.isin(obs.cameras["front"]["segmentation"], robot_ids).any()  # the robot is in view...

    cloud = obs.point_cloud
    assert cloud.ndim == 2 and cloud.shape[1] == 6 and cloud.dtype == np.float32 and len(cloud) > 1000
    lo, hi = np.array(BOUNDS[0]), np.array(BOUNDS[1])
    assert np.all(cloud[:, :3] >= lo - 1e-6) and np.all(cloud[:, :3] <= hi + 1e-6)
    assert cloud[:, 3:].min() >= 0.0 and cloud[:, 3:].max() <= 1.0
    # ...but none of its points are in the cloud: nothing near the hand or the TCP.
    for link in ("panda_hand", "panda_hand_tcp", "panda_leftfinger", "panda_rightfinger"):
        centre = env.agent.robot.links_map[link].pose.p[0].numpy()
        assert np.linalg.norm(cloud[:, :3] - centre, axis=1).min() > 0.03, link
    # The cube's points are where the cube is, red, and its top face is at z = 4 cm.
    cube = env.cube.pose.p[0].numpy()
    near = cloud[np.linalg.norm(cloud[:, :3] - cube, axis=1) < 0.03]
    assert len(near) > 20
    red = near[(near[:, 3] > 0.5) & (near[:, 4] < 0.3)]
    assert len(red) > 10
    assert abs(red[:, 2].max() - 0.04) < 0.004
    # Back-projection agrees with the cube's segmentation mask.
    cam = obs.cameras["front"]
    cube_id = [i for i, o in env.segmentation_id_map.items() if getattr(o, "name", "") == "cube"][0]
    pts = depth_to_world(cam["depth"], cam["intrinsic"], cam["extrinsic"])[cam["segmentation"] == cube_id]
    assert len(pts) > 5 and np.linalg.norm(pts.mean(axis=0)[:2] - cube[:2]) < 0.02

    pr = obs.proprio
    assert pr["gripper_open"] is True and pr["keyframe_index"] == 0
    assert pr["finger_positions"].shape == (2,) and pr["tcp_position"].shape == (3,)
    assert pr["tcp_quaternion"].shape == (4,) and pr["joint_positions"].shape == (7,)


def test_reset_is_deterministic_in_env_seed(sim):
    sim.reset(SPEC, env_seed=11, instruction="")
    a = (sim.env.cube.pose.raw_pose.numpy().copy(), sim.env.agent.robot.get_qpos().numpy().copy())
    first = sim.reset(SPEC, env_seed=11, instruction="")
    # Move the robot, then reset again with the same seed: the scene comes back identically.
    sim.step(KeyframeAction(first.proprio["tcp_position"] + [0.05, 0, 0], first.proprio["tcp_quaternion"], False))
    again = sim.reset(SPEC, env_seed=11, instruction="")
    b = (sim.env.cube.pose.raw_pose.numpy().copy(), sim.env.agent.robot.get_qpos().numpy().copy())
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    np.testing.assert_array_equal(first.cameras["front"]["rgb"], again.cameras["front"]["rgb"])
    assert again.proprio["gripper_open"] is True
    sim.reset(SPEC, env_seed=12, instruction="")
    assert not np.array_equal(sim.env.cube.pose.raw_pose.numpy(), a[0])


def test_an_episode_does_not_depend_on_the_episodes_before_it(sim):
    """fresh_scene (the default) rebuilds the scene at each reset: a grasp-and-carry
    episode repeats bit for bit after other episodes ran in the same env (PhysX keeps
    contact and solver state across a plain reset)."""
    assert sim.fresh_scene is True

    first = _pick_and_place(sim, 4)
    state = sim.env.get_state().numpy()  # every actor's and articulation's pose and velocities
    for between in ([], [6]):  # right after itself (differs without fresh_scene), after another
        for seed in between:
            _pick_and_place(sim, seed)
        again = _pick_and_place(sim, 4)
        np.testing.assert_array_equal(state, sim.env.get_state().numpy())
        for a, b in zip(first, again):
            np.testing.assert_array_equal(a.trajectory["joint_positions"], b.trajectory["joint_positions"])


def test_unknown_and_unavailable_tasks_are_refused(sim):
    from lexibench_plugins.maniskill.tasks import TASKS, MSTask

    with pytest.raises(LexibenchError, match="unknown ManiSkill task"):
        sim.validate_task(TaskSpec(name="x", sim_task="NoSuchTask-v0", split="seen"))
    TASKS["lexibench-test/needs-assets"] = MSTask("lexibench-test/needs-assets", "OpenCabinetDrawer-v1", "open",
                                                  unavailable="needs PartNet-Mobility assets")
    try:
        with pytest.raises(LexibenchError, match="unavailable here: needs PartNet-Mobility"):
            sim.reset(TaskSpec(name="y", sim_task="lexibench-test/needs-assets", split="seen"), 0, "")
    finally:
        TASKS.pop("lexibench-test/needs-assets")


def test_tasks_with_missing_assets_are_refused_without_download():
    from lexibench_plugins.maniskill.simulator import _missing_assets

    assert _missing_assets("PickCube-v1") == []
    assert _missing_assets("OpenCabinetDrawer-v1")  # PartNet-Mobility is not downloaded here


def test_bad_options_are_one_line_errors():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    with pytest.raises(LexibenchError, match="unknown camera"):
        ManiSkillSimulator(cameras=("front", "ceiling"))
    with pytest.raises(LexibenchError, match="sim_backend"):
        ManiSkillSimulator(sim_backend="tpu")
    with pytest.raises(LexibenchError, match="workspace_bounds"):
        ManiSkillSimulator(workspace_bounds=[[0, 0, 0], [0, 1, 1]])
    with pytest.raises(LexibenchError, match="fresh_scene must be true or false"):
        ManiSkillSimulator(fresh_scene="yes")


def test_plugin_registers_lazily():
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from lexibench.plugins import load_plugin_manager, Registry\n"
        "r = Registry(load_plugin_manager()[0])\n"
        "assert 'maniskill' in r.names('simulator'), r.names('simulator')\n"
        "assert 'random' in r.names('backbone'), r.names('backbone')\n"
        "heavy = [m for m in ('mani_skill', 'sapien', 'torch') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
        "p = r.build('backbone', 'random')\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         env={**__import__("os").environ, "LEXIBENCH_PLUGINS": "maniskill"})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_random_policy_is_seeded_and_in_bounds():
    from lexibench.interfaces import EpisodeContext, Observation
    from lexibench_plugins.maniskill.random_policy import DEFAULT_BOUNDS, RandomPolicy

    def episode(seed):
        policy = RandomPolicy()
        policy.reset(EpisodeContext(task=SPEC, instruction="", env_seed=seed, episode_key="k", max_keyframes=25))
        return [policy.act(Observation(instruction="", keyframe_index=i)) for i in range(20)]

    a, b, c = episode(3), episode(3), episode(4)
    assert all(np.array_equal(x.position, y.position) and np.array_equal(x.quaternion, y.quaternion)
               and x.gripper_open == y.gripper_open for x, y in zip(a, b))
    assert not np.array_equal(a[0].position, c[0].position)
    lo, hi = np.array(DEFAULT_BOUNDS[0]), np.array(DEFAULT_BOUNDS[1])
    for act in a + c:
        assert np.all(act.position >= lo) and np.all(act.position <= hi)
        # Near top-down: the TCP's z axis points within 15 degrees of straight down.
        w, x, y, z = act.quaternion
        tool_z = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
        assert np.degrees(np.arccos(-tool_z[2])) <= 15.0 + 1e-6
    assert {x.gripper_open for x in a + c} == {True, False}


def test_random_policy_episode_runs_through_the_simulator(sim):
    from lexibench.interfaces import EpisodeContext
    from lexibench_plugins.maniskill.random_policy import RandomPolicy

    policy = RandomPolicy()
    obs = sim.reset(SPEC, env_seed=21, instruction="")
    policy.reset(EpisodeContext(task=SPEC, instruction="", env_seed=21, episode_key="k", max_keyframes=25))
    for i in range(6):
        result = sim.step(policy.act(obs))
        assert isinstance(result.status, ExecutionStatus)
        assert 0 <= result.sim_steps <= sim.max_steps_per_keyframe
        assert all(len(v) == result.sim_steps for v in result.trajectory.values())
        obs = result.observation
        assert obs.keyframe_index == i + 1 and obs.last_status is result.status


@pytest.mark.parametrize("option, value, fragment", [
    ("image_size", -5, "image_size"), ("image_size", [64], "image_size"), ("image_size", 4096, "image_size"),
    ("image_size", True, "image_size"), ("max_steps_per_keyframe", -1, "max_steps_per_keyframe"),
    ("max_steps_per_keyframe", 2.5, "max_steps_per_keyframe"), ("rrt_planning_time", 0, "rrt_planning_time"),
    ("rrt_planning_time", "soon", "rrt_planning_time"), ("video_every", 0, "video_every"),
])
def test_out_of_range_options_are_refused_when_the_simulator_is_built(option, value, fragment):
    from lexibench.errors import LexibenchError
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    with pytest.raises(LexibenchError, match=fragment) as exc:
        ManiSkillSimulator(**{option: value})
    assert "\n" not in str(exc.value)
    assert ManiSkillSimulator(image_size=[96, 64]).image_size == (96, 64)

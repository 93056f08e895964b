"""The batched GPU path of the ManiSkill backend (plugins/maniskill/batched.py).

On a CPU-only machine: the path is refused (or, with ``sim_backend=auto``, falls back to
one env) with one clear line; option validation; the pure-Python lockstep logic with fake
scenes, checked against the serial executor's own step sequence. With CUDA: two
sub-scenes of PickCube-v1 against the serial GPU path.
"""

from __future__ import annotations

import sys
import warnings

import numpy as np
import pytest

pytest.importorskip("mani_skill")
torch = pytest.importorskip("torch")

from lexibench.errors import LexibenchError  # noqa: E402
from lexibench.interfaces import EpisodeContext, ExecutionStatus, KeyframeAction, TaskSpec  # noqa: E402
from lexibench_plugins.maniskill import batched  # noqa: E402
from lexibench_plugins.maniskill.execution import (CLOSED, GRIPPER_STEPS, OPEN, SETTLE_STEPS,  # noqa: E402
                                                   KeyframeExecutor)

from ..helpers import lexibench  # noqa: E402

CUDA = torch.cuda.is_available()
no_cuda_only = pytest.mark.skipif(CUDA, reason="checks the CPU-only refusal; this machine has CUDA")

Q = np.array([0.0, 1.0, 0.0, 0.0])


# ---------------------------------------------------------------------------------- refusal


@no_cuda_only
@pytest.mark.parametrize("options", [{"sim_backend": "gpu"}, {"sim_backend": "gpu", "num_envs": 4}])
def test_gpu_backend_without_cuda_is_one_line(options):
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    with pytest.raises(LexibenchError) as err:
        ManiSkillSimulator(**options)
    message = str(err.value)
    assert "needs CUDA" in message and "\n" not in message
    assert "sim_backend=gpu" in message


@no_cuda_only
def test_auto_with_num_envs_falls_back_to_one_env_with_a_warning():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    with pytest.warns(RuntimeWarning, match="needs CUDA"):
        sim = ManiSkillSimulator(sim_backend="auto", num_envs=4)
    assert sim.num_envs == 1
    assert sim.batch_capacity(TaskSpec(name="p", sim_task="PickCube-v1", split="seen")) == 1
    assert "num_envs" not in sim.describe()  # the manifest of a serial run is unchanged
    with pytest.raises(LexibenchError, match="side by side"):  # nothing batched runs at capacity 1
        sim.reset_batch(TaskSpec(name="p", sim_task="PickCube-v1", split="seen"), [0, 1], ["", ""])


def test_default_simulator_is_serial_and_silent():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sim = ManiSkillSimulator(sim_backend="cpu")
    assert sim.num_envs == 1
    assert sim.batch_capacity(TaskSpec(name="p", sim_task="PickCube-v1", split="seen")) == 1


@pytest.mark.parametrize("value", [0, -2, 2.5, "4", True, None])
def test_num_envs_must_be_a_positive_integer(value):
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    with pytest.raises(LexibenchError, match="num_envs must be an integer >= 1"):
        ManiSkillSimulator(sim_backend="cpu", num_envs=value)


def test_num_envs_on_the_cpu_backend_is_refused():
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    with pytest.raises(LexibenchError, match="needs sim_backend=gpu"):
        ManiSkillSimulator(sim_backend="cpu", num_envs=2)


@pytest.mark.slow  # a whole CLI process (torch, ManiSkill imports): ~5 s of CPU, much more wall time when shared
@no_cuda_only
def test_cli_refuses_the_gpu_path_in_one_line(tmp_path):
    proc = lexibench("run", "--suite", "smoke", "--backbone", "random", "--sim-option", "sim_backend=gpu",
                     "--sim-option", "num_envs=2", "--out", str(tmp_path / "runs"), timeout=300)
    assert proc.returncode != 0
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert "needs CUDA" in lines[0] and "Traceback" not in proc.stderr + proc.stdout


def test_only_tasks_with_per_scene_state_are_batchable():
    from lexibench_plugins.maniskill.simulator import _batchable
    from lexibench_plugins.maniskill.tasks import TASKS, load_all
    from lexibench_plugins.maniskill.tasks.scene import LexiTableEnv
    from mani_skill.utils.registration import REGISTERED_ENVS

    load_all()
    assert _batchable(TASKS["PickCube-v1"].env_id)  # ManiSkill's own PickCube, goal made visible
    lexi = [t for t in TASKS.values() if t.env_id in REGISTERED_ENVS
            and issubclass(REGISTERED_ENVS[t.env_id].cls, LexiTableEnv)]
    assert lexi, "the library has LexiTableEnv tasks"
    assert not any(_batchable(t.env_id) for t in lexi)
    assert not _batchable("NoSuchEnv-v0")


# ---------------------------------------------------------------------------------- fake scenes


class FakeArm:
    """A point TCP that follows the commanded waypoint's first three numbers with a lag.

    The lag makes the settle phase happen: after the path the TCP is short of the target.
    """

    def __init__(self, lag: float = 0.5, start=(0.0, 0.0, 0.0)):
        self.lag = lag
        self.p = np.asarray(start, dtype=np.float64)
        self.q = Q.copy()
        self.commands: list[tuple[np.ndarray, float]] = []

    def apply(self, arm: np.ndarray, gripper: float) -> None:
        self.commands.append((np.asarray(arm, dtype=np.float64).copy(), gripper))
        self.p = self.p + self.lag * (np.asarray(arm[:3], dtype=np.float64) - self.p)

    def error(self, action: KeyframeAction):
        from lexibench_plugins.maniskill.execution import pose_error

        return pose_error(self.p, self.q, action.position, action.quaternion)


def _path(target, n: int) -> np.ndarray:
    """n waypoints from the origin to ``target`` (xyz in the first three of 7 'joints')."""
    out = np.zeros((n, 7))
    out[:, :3] = np.linspace(0.0, 1.0, n + 1)[1:, None] * np.asarray(target)[None]
    return out


def _serial(path, action, max_steps, gripper, lag):
    """The serial executor's _execute on a fake arm: (ExecutionResult, commands, gripper after)."""
    arm = FakeArm(lag)
    ex = object.__new__(KeyframeExecutor)  # only _execute's collaborators are set up
    ex.max_steps, ex.record_state, ex.gripper = max_steps, False, gripper
    ex.recorder = type("R", (), {"clear": lambda self: None})()
    ex.plan = lambda a: ({"position": path}, "screw", {})
    ex.tcp_pose = lambda: (arm.p, arm.q)
    ex._step = lambda wp: arm.apply(wp, ex.gripper)
    result = ex._execute(action)
    return result, arm.commands, ex.gripper


CASES = [  # (waypoints, gripper_open wanted, lag, max_steps)
    (3, True, 1.0, 300),  # reaches exactly, no gripper change
    (5, False, 0.5, 300),  # settles, then closes the gripper
    (12, True, 0.3, 300),  # settles for all SETTLE_STEPS and times out
    (40, False, 1.0, 20),  # the path does not fit the step budget
]


@pytest.mark.parametrize("n, want_open, lag, max_steps", CASES)
def test_keyframe_program_is_the_serial_step_sequence(n, want_open, lag, max_steps):
    target = np.array([0.1, -0.05, 0.2])
    action = KeyframeAction(target, Q, gripper_open=want_open)
    path = _path(target, n)
    expected, expected_commands, expected_gripper = _serial(path, action, max_steps, OPEN, lag)

    arm = FakeArm(lag)
    prog = batched.keyframe_program(path, OPEN, OPEN if want_open else CLOSED, max_steps, lambda: arm.error(action))
    hold = [(np.zeros(7), OPEN)]
    out = batched.run_lockstep([prog], hold, lambda cmds, active: arm.apply(*cmds[0]))[0]
    assert out.status == expected.status
    assert out.steps == expected.sim_steps == len(arm.commands) == len(expected_commands)
    assert out.settle_steps == expected.info["settle_steps"]
    assert out.waypoints == expected.info["waypoints"]
    assert out.gripper == expected_gripper
    assert out.position_error_m == pytest.approx(expected.info["position_error_m"])
    for (a, g), (b, h) in zip(arm.commands, expected_commands):
        np.testing.assert_array_equal(a, b)
        assert g == h
    np.testing.assert_array_equal(hold[0][0], arm.commands[-1][0])  # it holds its last waypoint
    assert hold[0][1] == expected_gripper


def test_lockstep_pads_unequal_paths_and_holds_finished_scenes():
    cases = [(3, True, 1.0), (9, False, 0.5), None, (40, True, 0.3)]  # scene 2 has nothing to do
    actions, arms, programs = [], [], []
    for c in cases:
        if c is None:
            actions.append(None), arms.append(FakeArm()), programs.append(None)
            continue
        n, want_open, lag = c
        target = np.array([0.05 * n / 10, 0.1, 0.15])
        a = KeyframeAction(target, Q, gripper_open=want_open)
        arm = FakeArm(lag)
        actions.append(a), arms.append(arm)
        programs.append(batched.keyframe_program(_path(target, n), OPEN, OPEN if want_open else CLOSED, 30,
                                                 (lambda arm=arm, a=a: arm.error(a))))
    start = np.full(7, 0.5)
    hold = [(start.copy(), OPEN) for _ in cases]
    seen_active: list[list[bool]] = []

    def step(cmds, active):
        seen_active.append(active)
        for arm, (wp, g) in zip(arms, cmds):
            arm.apply(wp, g)

    outs = batched.run_lockstep(programs, hold, step)
    total = len(seen_active)
    assert total == max(o.steps for o in outs if o is not None)  # lockstep ends with the longest program
    assert all(len(arm.commands) == total for arm in arms)  # every scene is stepped every time
    assert outs[2] is None and not any(a[2] for a in seen_active)
    for i, out in enumerate(outs):
        if out is None:
            # an idle scene holds the command it had
            assert all(np.array_equal(wp, start) and g == OPEN for wp, g in arms[i].commands)
            continue
        assert sum(a[i] for a in seen_active) == out.steps  # only its own steps count as its
        assert all(a[i] for a in seen_active[:out.steps]) and not any(a[i] for a in seen_active[out.steps:])
        for wp, g in arms[i].commands[out.steps:]:  # finished: holds its last waypoint and gripper
            np.testing.assert_array_equal(wp, out.final)
            assert g == out.gripper
        np.testing.assert_array_equal(hold[i][0], out.final)
    assert outs[0].status == ExecutionStatus.REACHED and outs[0].steps == 3
    assert outs[1].gripper == CLOSED and outs[1].steps > 9 + GRIPPER_STEPS - 1
    assert outs[3].status == ExecutionStatus.TIMED_OUT and outs[3].steps == 30  # path over budget
    assert outs[3].settle_steps == 0 and SETTLE_STEPS > 0


def test_lockstep_rejects_mismatched_hold():
    with pytest.raises(ValueError):
        batched.run_lockstep([None, None], [(np.zeros(7), OPEN)], lambda c, a: None)
    with pytest.raises(ValueError):
        next(batched.keyframe_program(np.zeros((0, 7)), OPEN, OPEN, 30, lambda: (0.0, 0.0)))


class FakePlanner:
    """ScenePlanner's interface over FakeArms: plans a straight path, or None for x > 0.5."""

    def __init__(self, arms):
        self.arms, self.index, self.contacts = arms, 0, {}

    def select(self, i):
        self.index = i

    def plan(self, action):
        if action.position[0] > 0.5:
            return None, "", {"ik": "Fail"}
        return {"position": _path(action.position, 4)}, "screw", {"ik": "Success"}

    def tcp_pose(self):
        return self.arms[self.index].p, self.arms[self.index].q

    def _qpos(self):
        return np.zeros(9)


class FakeEnv:
    def __init__(self, arms):
        self.arms, self.num_envs, self.device, self._obs_mode = arms, len(arms), "cpu", "rgb"
        self.control_mode = "pd_joint_pos"
        self.modes_while_stepping = set()
        env = self

        class _Pose:
            @property
            def raw_pose(self):
                return torch.tensor(np.stack([np.concatenate([a.p, a.q]) for a in env.arms]))

        self.agent = type("A", (), {"tcp": type("T", (), {"pose": _Pose()})()})()

    def step(self, action):
        self.modes_while_stepping.add(self._obs_mode)
        act = action.numpy().astype(np.float64)
        assert act.shape == (self.num_envs, 8)
        for arm, row in zip(self.arms, act):
            arm.apply(row[:7], float(row[7]))


def test_batched_executor_gives_each_scene_its_own_result():
    arms = [FakeArm(1.0) for _ in range(3)]
    env = FakeEnv(arms)
    ex = object.__new__(batched.BatchedKeyframeExecutor)  # the GPU-only parts replaced by fakes
    ex.env, ex.num_envs, ex.max_steps, ex.record_state, ex.reader = env, 3, 50, False, None
    ex.planner, ex.grippers = FakePlanner(arms), [OPEN] * 3
    ex.hold, ex._tcp = [(np.zeros(7), OPEN)] * 3, np.zeros((3, 7))
    ok = KeyframeAction([0.1, 0.0, 0.2], Q, gripper_open=False)
    far = KeyframeAction([0.9, 0.0, 0.2], Q, gripper_open=True)
    results = ex.execute([ok, far])  # fewer actions than sub-scenes: the rest hold
    assert env._obs_mode == "rgb" and env.modes_while_stepping == {"none"}  # no rendering while stepping
    assert len(results) == 3 and results[2] is None
    assert results[0].status == ExecutionStatus.REACHED and results[0].sim_steps == 4 + GRIPPER_STEPS
    assert results[0].info["planner"] == "screw" and results[0].info["waypoints"] == 4
    assert results[1].status == ExecutionStatus.UNREACHABLE and results[1].sim_steps == 0
    assert results[1].info["ik"] == "Fail" and results[1].info["position_error_m"] > 0.5
    assert not ex.gripper_open(0) and ex.gripper_open(1)
    assert len(arms[1].commands) == len(arms[0].commands)  # stepped alongside, holding
    np.testing.assert_allclose(arms[0].p, [0.1, 0.0, 0.2])


# ---------------------------------------------------------------------------------- per-scene slices


def test_slice_obs_and_camera_images_read_one_sub_scene():
    from lexibench_plugins.maniskill.observations import camera_images

    n, h, w = 3, 4, 5
    raw = {"sensor_data": {"front": {
        "rgb": torch.arange(n * h * w * 3, dtype=torch.int64).reshape(n, h, w, 3) % 255,
        "depth": torch.arange(n * h * w, dtype=torch.int16).reshape(n, h, w, 1),
        "segmentation": torch.arange(n * h * w, dtype=torch.int16).reshape(n, h, w, 1)}},
        "sensor_param": {"front": {"extrinsic_cv": torch.rand(n, 3, 4), "intrinsic_cv": torch.rand(n, 3, 3)}},
        "scalar": 7}
    one = batched.slice_obs(raw, 1)
    assert one["scalar"] == 7
    img = camera_images(one, ["front"])["front"]
    np.testing.assert_array_equal(img["rgb"], raw["sensor_data"]["front"]["rgb"][1].numpy().astype(np.uint8))
    np.testing.assert_allclose(img["depth"], raw["sensor_data"]["front"]["depth"][1, ..., 0].numpy() / 1000.0)
    np.testing.assert_allclose(img["extrinsic"][:3], raw["sensor_param"]["front"]["extrinsic_cv"][1].numpy())


def test_struct_views_pick_their_sub_scene():
    class Struct:
        def __init__(self, idxs, rows):
            self._scene_idxs = torch.tensor(idxs)
            self._objs = [f"obj{i}" for i in idxs]
            self.pose = type("P", (), {"raw_pose": torch.tensor(rows, dtype=torch.float32)})()
            self.name = "s"

    rows = [[float(i), 0, 0, 1, 0, 0, 0] for i in range(3)]
    s = Struct([0, 1, 2], rows)
    assert batched._slot(s, 2) == 2 and batched._slot(Struct([1], rows[:1]), 0) is None
    view = batched._StructAt(s, 2)
    assert view._objs == ["obj2"] and view.name == "s"
    np.testing.assert_allclose(view.pose.raw_pose.numpy(), [rows[2]])
    shared = batched._StructAt(Struct([0, 1, 2], rows[:1]), 2)  # a static actor's single pose
    np.testing.assert_allclose(shared.pose.raw_pose.numpy(), [rows[0]])


def test_per_episode_batch_refuses_privileged_policies():
    class Expert(batched.Policy):
        privileged = True

        def act(self, observation):
            raise AssertionError("never called")

    with pytest.raises(LexibenchError, match="privileged"):
        batched.PerEpisodeBatch(Expert)


def test_per_episode_batch_gives_the_serial_actions():
    from lexibench_plugins.maniskill.random_policy import RandomPolicy

    task = TaskSpec(name="p", sim_task="PickCube-v1", split="seen")
    ctx = [EpisodeContext(task=task, instruction="x", env_seed=s, episode_key=f"k{s}", max_keyframes=3)
           for s in (11, 12, 13)]
    pol = batched.PerEpisodeBatch(RandomPolicy)
    pol.reset_batch(ctx)
    got = [pol.act_batch([object(), None, object()]) for _ in range(3)]
    for j, c in enumerate(ctx):
        if j == 1:
            assert all(g[1] is None for g in got)
            continue
        ref = RandomPolicy()
        ref.reset(c)
        for g in got:
            want = ref.act(None)
            np.testing.assert_array_equal(g[j].position, want.position)
            assert g[j].gripper_open == want.gripper_open


# ---------------------------------------------------------------------------------- a real env, CPU backend


@pytest.fixture(scope="module")
def cpu_sim():
    """One PickCube env on the CPU backend, shared by the serial and the batched code paths.

    ManiSkill refuses num_envs > 1 on the CPU, so this is a batch of one: it runs the
    batched executor, the per-sub-scene views and observation slicing on real ManiSkill
    objects (everything but the GPU-only state reader and multi-scene resets).
    """
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator, _CachedEnv

    # fresh_scene off: both paths must run on this one env, and a serial reset that rebuilt
    # the scene would leave the batched executor bound to the old one (the batched path,
    # like GPU sub-scenes, never rebuilds)
    sim = ManiSkillSimulator(sim_backend="cpu", cameras=("front",), image_size=64, fresh_scene=False)
    sim.reset(PICK, 3, "")
    env = sim.env
    sim._batch_envs[PICK.sim_task] = _CachedEnv(env, batched.BatchedKeyframeExecutor(env, record_state=False))
    sim.batch_capacity = lambda task: 1  # a batch of one is all the CPU backend allows
    try:
        yield sim
    finally:
        sim._batch_envs.clear()  # the same env as the serial cache's: closed once
        sim.close()


PICK = TaskSpec(name="pick_cube", sim_task="PickCube-v1", split="seen")


def _scene_state(env):
    cube = env.cube.pose.raw_pose.numpy().copy()
    return cube, env.agent.robot.get_qpos().numpy().copy()


def test_scene_planner_plans_like_the_serial_executor(cpu_sim):
    cpu_sim.reset(PICK, 7, "")
    p0 = cpu_sim.observe().proprio["tcp_position"].astype(np.float64)
    cube = cpu_sim.env.cube.pose.p.numpy()[0]
    for action in (KeyframeAction(cube + [0.0, 0.0, 0.08], Q, True),  # with the scene's collision shapes
                   KeyframeAction(p0 + [0.05, 0.05, -0.05], Q, True, ignore_collisions=True)):
        plan_s, name_s, diag_s = cpu_sim.executor.plan(action)
        planner = batched.ScenePlanner(cpu_sim.env)
        planner.select(0)
        plan_b, name_b, diag_b = planner.plan(action)
        assert name_b == name_s and plan_s is not None and plan_b is not None
        assert diag_b == diag_s
        np.testing.assert_allclose(plan_b["position"], plan_s["position"], atol=1e-6)


def test_batch_of_one_matches_the_serial_path_on_cpu(cpu_sim):
    cpu_sim.reset(PICK, 11, "")
    state_serial = _scene_state(cpu_sim.env)
    cube = cpu_sim.env.cube.pose.p.numpy()[0]
    actions = [KeyframeAction(cube + [0.0, 0.0, 0.06], Q, True), KeyframeAction(cube + [0.0, 0.0, 0.01], Q, False)]
    # A first episode grasps the cube: its contacts must not leak into the next episode's
    # first collision world (the executors ignore contacts until an episode has stepped).
    for a in actions:
        cpu_sim.step(a)
    cpu_sim.reset(PICK, 11, "")
    serial = [cpu_sim.step(a) for a in actions]

    first = cpu_sim.reset_batch(PICK, [11], [""])
    cube_b, qpos_b = _scene_state(cpu_sim.env)
    np.testing.assert_array_equal(cube_b, state_serial[0])  # reset_sub_scenes == reset(seed)
    np.testing.assert_array_equal(qpos_b, state_serial[1])
    assert first[0].keyframe_index == 0 and first[0].last_status is None
    results = [cpu_sim.step_batch([a])[0] for a in actions]
    for s, b in zip(serial, results):
        assert b.status == s.status and b.success == s.success
        assert b.sim_steps == s.sim_steps and b.sim_steps > 0
        for k in ("planner", "waypoints", "settle_steps", "collision_shapes"):
            assert b.info.get(k) == s.info.get(k), k
        assert b.observation.keyframe_index == s.observation.keyframe_index
        assert b.observation.last_status == s.observation.last_status
        assert b.observation.instruction == s.observation.instruction
        for name in ("joint_positions", "tcp_position", "finger_positions"):
            np.testing.assert_allclose(b.observation.proprio[name], s.observation.proprio[name], atol=1e-4)
        assert b.observation.proprio["gripper_open"] == s.observation.proprio["gripper_open"]
        assert b.observation.cameras["front"]["rgb"].shape == s.observation.cameras["front"]["rgb"].shape
        assert b.observation.point_cloud.shape[1] == 6
    assert cpu_sim.step_batch([None]) == [None]
    with pytest.raises(LexibenchError, match="2 actions for a batch of 1"):
        cpu_sim.step_batch([None, None])


# ---------------------------------------------------------------------------------- on a GPU


@pytest.mark.skipif(not CUDA, reason="the batched GPU path needs CUDA (none on this machine)")
def test_two_sub_scenes_of_pick_cube_match_the_serial_gpu_path():
    """Two episodes of PickCube-v1 side by side vs one at a time, both on the GPU backend.

    Same keys, seeds, instructions and initial scenes; the first keyframe's execution
    (before any scene had to hold for another) step for step. Later keyframes may differ
    by the holding steps (see batched.py), so only their count and statuses are compared
    where the first keyframes agree.
    """
    from lexibench.protocol import EpisodeKey
    from lexibench.runner import run_episode, run_episode_batch
    from lexibench_plugins.maniskill.random_policy import RandomPolicy
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    task = TaskSpec(name="pick_cube", sim_task="PickCube-v1", split="seen", max_keyframes=3)
    keys = [EpisodeKey("pick_cube", 0, 0), EpisodeKey("pick_cube", 0, 1)]
    seeds = [101, 202]
    kw = dict(sim_backend="gpu", cameras=("front",), image_size=64, rrt_planning_time=0.2)
    sim = ManiSkillSimulator(num_envs=2, **kw)
    try:
        assert sim.batch_capacity(task) == 2
        first = sim.reset_batch(task, seeds, ["", ""])
        batch_records = run_episode_batch(sim, batched.PerEpisodeBatch(RandomPolicy), task, keys, seeds, "random")
    finally:
        sim.close()
    serial_sim = ManiSkillSimulator(num_envs=1, **kw)
    try:
        serial_first = [serial_sim.reset(task, s, "") for s in seeds]
        serial_records = [run_episode(serial_sim, RandomPolicy(), task, k, s, "random") for k, s in zip(keys, seeds)]
    finally:
        serial_sim.close()
    for b, s in zip(first, serial_first):
        assert b.instruction == s.instruction
        for name in ("joint_positions", "tcp_position", "finger_positions"):
            np.testing.assert_allclose(b.proprio[name], s.proprio[name], atol=1e-5)
        np.testing.assert_allclose(b.cameras["front"]["depth"], s.cameras["front"]["depth"], atol=1e-3)
    for b, s in zip(batch_records, serial_records):
        assert "error" not in b, b.get("traceback")
        for field in ("key", "env_seed", "variation", "instruction"):
            assert b[field] == s[field]
        assert b["steps"][0]["status"] == s["steps"][0]["status"]
        bs, ss = b["steps"][0]["sim"], s["steps"][0]["sim"]
        assert bs.get("waypoints") == ss.get("waypoints") and bs.get("settle_steps") == ss.get("settle_steps")
        if all(x["status"] == y["status"] for x, y in zip(b["steps"], s["steps"])):
            assert b["keyframes"] == s["keyframes"] and b["reason"] == s["reason"]


if __name__ == "__main__":  # pragma: no cover
    sys.exit(pytest.main([__file__, "-q"]))

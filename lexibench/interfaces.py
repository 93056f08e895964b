"""The contracts that plugins implement.

These are the only types a plugin needs from the core. They are deliberately small:
a simulator resets a task scene and executes keyframe actions; a policy (a backbone, or
a wrapper around one) maps an observation to the next keyframe action; a planner
decomposes an instruction into atomic subtasks and monitors their execution.

Keyframe actions follow PerAct's convention: a target end-effector pose in the world
frame, a gripper command and an ignore-collisions flag, executed by a motion planner.
"""

from __future__ import annotations

import enum
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar, Mapping, Sequence

import numpy as np

__all__ = [
    "KeyframeAction",
    "ExecutionStatus",
    "Observation",
    "StepResult",
    "TaskSpec",
    "EpisodeContext",
    "Simulator",
    "Policy",
    "Subtask",
    "Decision",
    "MonitorDecision",
    "Planner",
    "Wrapper",
]


@dataclass
class KeyframeAction:
    """One keyframe: where the end effector goes next and what the gripper does there.

    ``position`` is (3,) metres and ``quaternion`` is (4,) in (w, x, y, z) order, both in
    the world frame. ``gripper_open`` is the gripper command after the motion;
    ``ignore_collisions`` lets the motion planner ignore collisions with the scene (PerAct's
    fourth head). ``info`` carries anything a policy wants logged (e.g. its active subtask);
    it must be JSON-serialisable.
    """

    position: np.ndarray
    quaternion: np.ndarray
    gripper_open: bool
    ignore_collisions: bool = False
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.position = np.asarray(self.position, dtype=np.float64).reshape(3)
        q = np.asarray(self.quaternion, dtype=np.float64).reshape(4)
        n = float(np.linalg.norm(q))
        if not np.isfinite(n) or n < 1e-8:
            raise ValueError("keyframe quaternion must be finite and non-zero")
        self.quaternion = q / n
        if not np.all(np.isfinite(self.position)):
            raise ValueError("keyframe position must be finite")
        self.gripper_open = bool(self.gripper_open)
        self.ignore_collisions = bool(self.ignore_collisions)


class ExecutionStatus(str, enum.Enum):
    """How the simulator's motion planner fared with one keyframe."""

    REACHED = "reached"
    UNREACHABLE = "unreachable"  # no plan found (IK or path planning failed)
    TIMED_OUT = "timed_out"  # a plan was found but the pose was not reached within the step bound


@dataclass
class Observation:
    """What a policy may see at a keyframe. Nothing privileged lives here.

    ``cameras`` maps a camera name to its images: ``{"front": {"rgb": HxWx3 uint8,
    "depth": HxW float32 metres, "segmentation": HxW int32}}`` plus, where the simulator
    provides them, ``"intrinsic"`` (3x3) and ``"extrinsic"`` (4x4 world-to-camera).
    ``point_cloud`` is an (N, 6) float32 array of world-frame xyz and rgb in [0, 1],
    cropped to the workspace. ``proprio`` holds robot state a real robot also has
    (gripper open, finger positions, end-effector pose). ``last_status`` is the
    execution status of the previous keyframe (None right after reset).
    """

    instruction: str
    keyframe_index: int
    cameras: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    point_cloud: np.ndarray | None = None
    proprio: dict[str, Any] = field(default_factory=dict)
    last_status: ExecutionStatus | None = None
    extras: dict[str, Any] = field(default_factory=dict)


@dataclass
class StepResult:
    """The outcome of executing one keyframe.

    ``success`` is the task's own success predicate evaluated after the keyframe;
    ``trajectory`` optionally holds the dense per-step robot state the execution produced.
    """

    observation: Observation | None
    status: ExecutionStatus
    success: bool
    sim_steps: int = 0
    trajectory: Mapping[str, np.ndarray] | None = None
    info: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class TaskSpec:
    """One task of a suite, as the suite file declares it."""

    name: str
    sim_task: str
    split: str  # "seen", "unseen" or "extra" (AtomAction-only)
    category: str = ""
    instruction: str = ""
    variations: tuple[str, ...] = ()
    max_keyframes: int = 25
    options: Mapping[str, Any] = field(default_factory=dict)

    def instruction_for(self, variation: int) -> str:
        """The instruction of a variation index (0 is the main instruction)."""
        pool = (self.instruction,) + tuple(self.variations)
        return pool[variation % len(pool)]


@dataclass
class EpisodeContext:
    """What a policy is told when an episode starts.

    ``simulator`` is set only for policies that declare ``privileged = True`` (scripted
    experts); a learned policy never receives it and sees only its observations. The task's
    identity (``task.name``, ``task.sim_task``, its split, category and wordings, and the
    task in ``episode_key``) reaches only policies that declare ``privileged`` or
    ``sees_task``; every other policy gets :func:`public_context`: the episode's
    instruction, a seed for its own randomness (not the scene's), the keyframe budget and an
    opaque episode id.
    """

    task: TaskSpec
    instruction: str
    env_seed: int
    episode_key: str
    max_keyframes: int
    simulator: "Simulator | None" = None


#: Salt of the opaque episode ids, fresh in every process: an id cannot be recomputed from
#: public names (the task's, the seed's), so it identifies nothing.
_EPISODE_SALT = __import__("secrets").token_hex(16)


def policy_seed(episode_key: str) -> int:
    """The seed a non-privileged policy gets for its own randomness: derived from the episode's
    seed and index only (the last two parts of ``task/seed/episode``), so it is the same on
    every task and says nothing about which task this is, and a rerun draws the same numbers."""
    import hashlib

    parts = str(episode_key).split("/")
    tail = "/".join(parts[-2:]) if len(parts) >= 3 else ""
    return int.from_bytes(hashlib.sha256(f"lexibench-policy|{tail}".encode()).digest()[:4], "big")


def public_context(context: EpisodeContext) -> EpisodeContext:
    """``context`` without anything that identifies the task beyond the instruction: a blank
    task (no name, simulator id, split, category, wordings or options; the keyframe budget
    stays), ``env_seed`` replaced by :func:`policy_seed` (the scene's seed is a hash of the
    task's name, so it could be inverted by trying every task), an opaque ``episode_key``
    (unique per episode, salted per process so it cannot be inverted either) and no
    simulator."""
    import dataclasses
    import hashlib

    blank = dataclasses.replace(context.task, name="", sim_task="", split="", category="", instruction="",
                                variations=(), options={})
    opaque = hashlib.sha256(f"lexibench-episode|{_EPISODE_SALT}|{context.episode_key}".encode()).hexdigest()[:16]
    return dataclasses.replace(context, task=blank, env_seed=policy_seed(context.episode_key), episode_key=opaque,
                               simulator=None)


def context_for(policy: "Policy", context: EpisodeContext) -> EpisodeContext:
    """What ``policy`` may be told: the whole context for a privileged policy, the task's
    identity without the simulator for one that declares ``sees_task``, else
    :func:`public_context`."""
    import dataclasses

    if getattr(policy, "privileged", False):
        return context
    if getattr(policy, "sees_task", False):
        return dataclasses.replace(context, simulator=None)
    return public_context(context)


class Simulator(ABC):
    """A simulator backend: builds task scenes and executes keyframe actions.

    A simulator instance lives for the lifetime of one worker and serves many episodes
    and tasks; it may cache environments per task. ``reset`` must be deterministic in
    ``env_seed``: the same seed gives the same initial scene in every process.
    """

    name: ClassVar[str] = ""

    def check(self) -> None:
        """Fail fast, before the first episode, if the backend cannot run here.

        Raise :class:`lexibench.errors.LexibenchError` with one line saying what is
        missing and how to install it.
        """

    def validate_task(self, task: TaskSpec) -> None:
        """Raise :class:`lexibench.errors.LexibenchError` if the task cannot be built."""

    def spec(self) -> dict[str, Any] | None:
        """What goes in and out, machine-readable (as gymnasium's observation and action
        spaces): ``{"observation": {field: {...}}, "action": {field: {...}}, "execution":
        {...}}``, each field with its shape, dtype, unit, frame and range where they apply.
        ``lexibench spec`` prints it; every policy gets it before its first episode
        (:meth:`Policy.bind_spec`). None: the simulator publishes none."""
        return None

    @abstractmethod
    def reset(self, task: TaskSpec, env_seed: int, instruction: str) -> Observation:
        """Build (or reuse) the task's scene, reset it with ``env_seed`` and observe."""

    @abstractmethod
    def step(self, action: KeyframeAction) -> StepResult:
        """Execute one keyframe action and evaluate the task's success predicate."""

    def close(self) -> None:
        """Release every resource (environments, renderers)."""

    # ---- optional: batched scenes (e.g. N environments in one GPU-simulated scene)

    def batch_capacity(self, task: TaskSpec) -> int:
        """How many episodes of ``task`` this simulator runs side by side (1: no batching)."""
        return 1

    def reset_batch(self, task: TaskSpec, env_seeds: Sequence[int], instructions: Sequence[str]) -> list[Observation]:
        """Reset ``len(env_seeds)`` scenes of ``task`` at once; scene i must equal ``reset(task, env_seeds[i])``."""
        raise NotImplementedError

    def step_batch(self, actions: Sequence[KeyframeAction | None]) -> list[StepResult | None]:
        """Execute one keyframe in every scene; ``None`` marks a finished episode (its scene holds)."""
        raise NotImplementedError

    # ---- optional: rollout videos (lexibench run --record-video); called only for recorded episodes

    def render_frame(self) -> np.ndarray | None:
        """The current scene from a fixed third-person video camera (HxWx3 uint8).

        None (the default) means the simulator has no video camera: no video is written.
        Not a policy observation: it may show what policies never see (goal markers).
        """
        return None

    def set_frame_sink(self, sink: Callable[[np.ndarray], None] | None) -> None:
        """While ``sink`` is set, call it with a few :meth:`render_frame` images sampled
        during each keyframe's execution (not every physics step); ``None`` stops it.

        The default samples nothing, so videos hold one frame per keyframe.
        """


class Policy(ABC):
    """A keyframe policy: one call per keyframe, one action per call."""

    #: Whether the policy needs privileged simulator state (scripted experts only).
    privileged: ClassVar[bool] = False
    #: Whether the policy needs the task's identity (its name and simulator id), e.g. a
    #: wrapper whose planner reads the task library; a learned policy must not.
    sees_task: ClassVar[bool] = False

    def reset(self, context: EpisodeContext) -> None:
        """Start a new episode."""

    @abstractmethod
    def act(self, observation: Observation) -> KeyframeAction:
        """Return the next keyframe action for ``observation``."""

    def describe(self) -> dict[str, Any]:
        """Configuration and provenance to store in the run manifest (JSON-serialisable)."""
        return {}

    def bind_spec(self, spec: dict[str, Any] | None) -> None:
        """Receive the simulator's :meth:`Simulator.spec` once, before the first episode (the
        default keeps it as ``self.spec``); a policy may check that it can act on it."""
        self.spec = spec

    def close(self) -> None:
        """Release resources."""

    # ---- optional: batched prediction across side-by-side episodes

    #: Whether :meth:`reset_batch` / :meth:`act_batch` are implemented.
    supports_batch: ClassVar[bool] = False

    def reset_batch(self, contexts: Sequence[EpisodeContext]) -> None:
        """Start ``len(contexts)`` episodes that run side by side."""
        raise NotImplementedError

    def act_batch(self, observations: Sequence[Observation | None]) -> list[KeyframeAction | None]:
        """One action per running episode (``None`` in, ``None`` out for finished ones)."""
        raise NotImplementedError


@dataclass(frozen=True)
class Subtask:
    """One atomic subtask of a plan: its instruction, atomic-action type and object."""

    instruction: str
    action: str = ""
    object: str = ""


#: The step info a wrapper that schedules subtasks (LexiconVLA) declares in each
#: ``KeyframeAction.info``, which the core shows in the HTML report's decision log and the
#: rollout videos' captions: ``info[SUBTASK_INFO]`` is the active subtask
#: (:func:`subtask_info`) and ``info[MONITOR_INFO]`` the monitor's latest decision
#: (``{"decision", "reason", "trigger", "step"}``, e.g. ``"NEXT"``, ``"gripper closed on
#: nothing"``, ``"heartbeat"``, 7). Any other info key appears as "other info".
SUBTASK_INFO = "subtask"
MONITOR_INFO = "monitor"


def subtask_info(index: int, subtask: "Subtask") -> dict[str, Any]:
    """``info[SUBTASK_INFO]`` of the plan's step ``index``."""
    return {"index": int(index), "instruction": subtask.instruction, "action": subtask.action,
            "object": subtask.object}


class Decision(str, enum.Enum):
    """The monitor's scheduling skills (paper, Appendix "LexiconVLA Scheduling")."""

    NEXT = "NEXT"
    CONTINUE = "CONTINUE"
    RETRY = "RETRY"
    REPLAN = "REPLAN"
    EXTEND = "EXTEND"


@dataclass(frozen=True)
class MonitorDecision:
    """MONITOR's reply: a skill, an optional target subtask index and a reason."""

    decision: Decision
    target: int | None = None
    reason: str = ""


class Planner(ABC):
    """PLAN and MONITOR: decompose a task into atomic subtasks and judge their progress."""

    #: Whether the planner reads the simulator's privileged state (a wrapper around it is
    #: then ``privileged``; only the planner receives the simulator).
    needs_simulator: ClassVar[bool] = False
    #: Whether the planner needs the task's identity (its name or simulator id, e.g. to read
    #: a task library); a wrapper around it then declares ``sees_task``.
    needs_task: ClassVar[bool] = False

    @abstractmethod
    def plan(self, instruction: str, observation: Observation, context: Mapping[str, Any]) -> list[Subtask]:
        """PLAN: the atomic subtasks for ``instruction`` given the current observation."""

    @abstractmethod
    def monitor(self, observation: Observation, plan: Sequence[Subtask], active: int,
                trigger: str, state: Mapping[str, Any]) -> MonitorDecision:
        """MONITOR: a scheduling decision for the active subtask after ``trigger``."""

    def reset(self, context: EpisodeContext) -> None:
        """Start a new episode."""

    def describe(self) -> dict[str, Any]:
        """Configuration and provenance for the manifest."""
        return {}


class Wrapper(ABC):
    """Wraps a backbone policy into another policy (LexiconVLA wraps with a lexicon)."""

    @abstractmethod
    def wrap(self, policy: Policy, planner: Planner | None, options: Mapping[str, Any]) -> Policy:
        """Return the wrapped policy."""


#: A factory a plugin registers: called with keyword options, returns the object.
Factory = Callable[..., Any]

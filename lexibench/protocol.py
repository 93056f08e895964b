"""The episode protocol: what a run evaluates and with which seeds.

The plan of a run is the set of episode keys (task, seed, episode), one set shared by
every arm. Each key gets an environment seed derived deterministically from
(suite, task, seed, episode), so every arm of a comparison sees identical initial scenes
in every process, on every machine.
"""

from __future__ import annotations

import hashlib
import json
import random
from dataclasses import asdict, dataclass, field
from typing import Any, Iterable, Sequence

from .errors import LexibenchError
from .suite import Suite


@dataclass(frozen=True, order=True)
class EpisodeKey:
    """One episode of the plan: a task, a seed (the paper's "random seed") and an index."""

    task: str
    seed: int
    episode: int

    def __str__(self) -> str:
        return f"{self.task}/{self.seed}/{self.episode}"

    @classmethod
    def parse(cls, text: str) -> "EpisodeKey":
        """Inverse of ``str(key)``."""
        task, seed, episode = text.rsplit("/", 2)
        return cls(task, int(seed), int(episode))


def derive_env_seed(suite: str, task: str, seed: int, episode: int) -> int:
    """The environment seed of one episode: a stable hash of its coordinates, in [0, 2**31)."""
    digest = hashlib.sha256(f"lexibench|{suite}|{task}|{seed}|{episode}".encode()).digest()
    return int.from_bytes(digest[:4], "big") & 0x7FFFFFFF


def variation_index(env_seed: int, n_instructions: int) -> int:
    """Which instruction variation an episode uses (0 = the main instruction)."""
    return env_seed % max(1, n_instructions)


@dataclass
class ArmConfig:
    """One evaluated method: a backbone, optionally wrapped by a wrapper plugin (with a planner).

    An ablation is a list of named arms evaluated over one plan.
    """

    name: str
    backbone: str
    backbone_options: dict[str, Any] = field(default_factory=dict)
    wrapper: str | None = None
    wrapper_options: dict[str, Any] = field(default_factory=dict)
    planner: str | None = None
    planner_options: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain data for the manifest, credentials redacted (:mod:`lexibench.redact`)."""
        from .redact import redact

        return redact(asdict(self))

    @property
    def wrapped(self) -> bool:
        """Whether a wrapper plugin wraps the backbone (a LexiconVLA arm, with the lexicon plugin)."""
        return self.wrapper is not None


def legacy_arm_dict(arm: dict[str, Any]) -> dict[str, Any]:
    """An arm's stored dict as manifests held it while arms also carried a ``lexicon`` flag
    (true exactly when the arm is wrapped): what the legacy digests of runs and probes hash."""
    return {**arm, "lexicon": arm.get("wrapper") is not None}


@dataclass
class RunConfig:
    """Everything that determines a run's records (and nothing that does not, like workers)."""

    suite: Suite
    seeds: tuple[int, ...]
    episodes: int
    arms: list[ArmConfig]
    simulator: str
    simulator_options: dict[str, Any] = field(default_factory=dict)
    tasks: tuple[str, ...] | None = None  # a subset of the suite's tasks, None = all

    def __post_init__(self) -> None:
        names = [a.name for a in self.arms]
        if not names:
            raise LexibenchError("a run needs at least one arm")
        if len(set(names)) != len(names):
            raise LexibenchError(f"arm names must be unique, got {names}")
        if self.episodes < 1:
            raise LexibenchError(f"--episodes must be at least 1, got {self.episodes}")
        if not self.seeds or len(set(self.seeds)) != len(self.seeds) or min(self.seeds) < 0:
            raise LexibenchError(f"--seeds must be distinct non-negative integers, got {list(self.seeds)}")
        if self.tasks is not None:
            known = {t.name for t in self.suite.tasks}
            unknown = [t for t in self.tasks if t not in known]
            if unknown:
                raise LexibenchError(f"unknown task(s) {unknown} for suite {self.suite.name!r}")

    def task_specs(self):
        """The suite's tasks this run evaluates, in suite order."""
        return [t for t in self.suite.tasks if self.tasks is None or t.name in self.tasks]

    def to_dict(self) -> dict[str, Any]:
        """The configuration as stored in the manifest (credentials redacted, so a key neither
        reaches a file nor changes the run's identity); :meth:`digest` hashes exactly this."""
        from .redact import redact

        return {
            "suite": self.suite.to_dict(),
            "suite_digest": self.suite.digest(),
            "seeds": list(self.seeds),
            "episodes": self.episodes,
            "tasks": list(self.tasks) if self.tasks is not None else None,
            "simulator": self.simulator,
            "simulator_options": redact(self.simulator_options),
            "arms": [a.to_dict() for a in self.arms],
        }

    def digest(self) -> str:
        """SHA-256 of the configuration: a resumed run must match it exactly."""
        return _sha256(self.to_dict())

    def legacy_digest(self) -> str:
        """The digest this configuration had while each arm also stored a ``lexicon`` flag (true
        exactly when the arm is wrapped): a run begun then resumes under it."""
        config = self.to_dict()
        config["arms"] = [legacy_arm_dict(a) for a in config["arms"]]
        return _sha256(config)

    def plan(self) -> list[EpisodeKey]:
        """Every episode key, in a stable order."""
        return [EpisodeKey(t.name, s, e) for t in self.task_specs() for s in self.seeds for e in range(self.episodes)]

    def env_seed(self, key: EpisodeKey) -> int:
        """The derived environment seed of ``key``."""
        return derive_env_seed(self.suite.name, key.task, key.seed, key.episode)


def _sha256(config: dict[str, Any]) -> str:
    blob = json.dumps(config, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()


@dataclass(frozen=True)
class WorkItem:
    """One unit of work: an arm on an episode key."""

    arm: str
    key: EpisodeKey


def make_shards(items: Sequence[WorkItem], n_workers: int, shard_size: int | None = None,
                shuffle_seed: int = 0) -> list[list[WorkItem]]:
    """Shuffle the work with a fixed seed and cut it into shards.

    Shuffling keeps a worker from receiving all episodes of one (possibly hard or slow)
    task; the fixed seed keeps the shard layout reproducible. Shards are small enough
    that workers finishing early pick up more (about four shards per worker).
    """
    order = list(items)
    random.Random(shuffle_seed).shuffle(order)
    if shard_size is None:
        shard_size = max(1, len(order) // max(1, 4 * n_workers))
    return [order[i:i + shard_size] for i in range(0, len(order), shard_size)]


def pending_items(config: RunConfig, done: Iterable[tuple[str, str]]) -> list[WorkItem]:
    """The work items of ``config`` whose (arm, key) is not in ``done``."""
    finished = set(done)
    return [WorkItem(a.name, k) for a in config.arms for k in config.plan() if (a.name, str(k)) not in finished]

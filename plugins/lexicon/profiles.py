"""Scale profiles of the LexiconVLA artifact pipeline (``--profile smoke|quick|paper``).

A profile fixes every budget of the pipeline (:mod:`.pipeline`): demos per task, the demos per
task the dataset and the policies use, the VQAA training steps (and CPU-size overrides of
its config), the adapter epochs and size, the policies' optimisation budget, and the
evaluation seeds x episodes.

- ``paper``: the paper's scale where it states one: 100 demos per task, 3 seeds x 25 episodes,
  the adapter's 4-layer 512-d 8-head Transformer for 100 epochs. The VQAA and policy budgets
  the paper gives in GPU hours; here they are step counts sized for a GPU machine.
- ``quick``: sized for a 2-core CPU running the 26-task protocol in about one to two hours
  (the 20 shared demos per task are enough; one seed x 5 episodes).
- ``smoke``: the smoke suite (``lexibench/suites/smoke.yaml``, three tasks) end to end, artifacts
  included, in minutes: a handful of demos and training steps. Its numbers say the pipeline
  runs, not how well LexiconVLA works.

Profiles are plain data; :func:`resolve_profile` is the only way in, so an unknown name is
one clear error.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from lexibench.errors import LexibenchError

__all__ = ["Profile", "PROFILES", "resolve_profile", "DEFAULT_PROFILE"]


@dataclass(frozen=True)
class Profile:
    """Every budget of one pipeline scale (see the module docstring)."""

    name: str
    description: str
    #: successful expert demos collected per task (the shared demo directory is used when it has as many)
    demos_per_task: int
    #: demos per task the AtomAction dataset and the policies read (<= demos_per_task)
    train_demos_per_task: int
    #: VQAA training steps and config overrides (CPU sizes; the paper's sizes stay in VQAAConfig)
    vqaa_steps: int
    vqaa_overrides: dict[str, Any] = field(default_factory=dict)
    #: scene-aware adapter epochs; ``adapter_paper_size`` = the paper's 4 x 512 x 8 Transformer
    adapter_epochs: int = 30
    adapter_paper_size: bool = False
    #: policy training: optimizer steps, batch size and seed (the SAME for the base and lexicon arms)
    policy_steps: int = 1000
    policy_batch_size: int = 16
    policy_seed: int = 0
    #: backbone config overrides for CPU-sized training (e.g. fewer cloud points)
    backbone_overrides: dict[str, Any] = field(default_factory=dict)
    #: evaluation plan
    seeds: tuple[int, ...] = (0, 1, 2)
    episodes: int = 25
    #: workers for demo collection and dataset building
    workers: int = 1
    #: the demos of which tasks are collected: "library" (every AtomAction task: the dataset's
    #: coverage) or "suite" (only the evaluated suite's tasks: the smoke profile)
    demo_tasks: str = "library"

    def to_dict(self) -> dict[str, Any]:
        """Plain data (for the pipeline's cache keys and the manifest)."""
        d = dataclasses.asdict(self)
        d["seeds"] = list(self.seeds)
        return d


PROFILES: dict[str, Profile] = {
    "smoke": Profile(
        name="smoke", description="the smoke suite end to end in minutes (tiny budgets; says it runs, not how well)",
        demos_per_task=3, train_demos_per_task=3,
        vqaa_steps=30, vqaa_overrides={"batch_size": 8, "warmup_steps": 5, "replace_every": 10, "log_every": 5,
                                       "save_every": 15},
        adapter_epochs=3, policy_steps=20, policy_batch_size=4,
        backbone_overrides={"num_points": 2048},
        seeds=(0,), episodes=2, demo_tasks="suite"),
    "quick": Profile(
        name="quick", description="the 26-task protocol on a 2-core CPU in about one to two hours",
        demos_per_task=20, train_demos_per_task=10,
        vqaa_steps=400, vqaa_overrides={"batch_size": 16, "warmup_steps": 40, "replace_every": 50},
        adapter_epochs=10, policy_steps=400, policy_batch_size=8,
        backbone_overrides={"num_points": 4096},
        seeds=(0,), episodes=5, demo_tasks="library"),
    "paper": Profile(
        name="paper", description="the paper's scale: 100 demos per task, 3 seeds x 25 episodes (GPU-sized budgets)",
        demos_per_task=100, train_demos_per_task=100,
        vqaa_steps=20000, vqaa_overrides={},
        adapter_epochs=100, adapter_paper_size=True, policy_steps=20000, policy_batch_size=16,
        seeds=(0, 1, 2), episodes=25, workers=2, demo_tasks="library"),
}

#: What ``run --lexicon`` builds at when no ``--profile`` is given (the issue: "at a --profile quick scale").
DEFAULT_PROFILE = "quick"


def resolve_profile(name: str | None) -> Profile:
    """The profile called ``name`` (None: :data:`DEFAULT_PROFILE`); unknown -> LexibenchError."""
    key = DEFAULT_PROFILE if name is None else str(name).strip().lower()
    try:
        return PROFILES[key]
    except KeyError:
        raise LexibenchError(f"unknown profile {name!r} (choose from {', '.join(PROFILES)})") from None

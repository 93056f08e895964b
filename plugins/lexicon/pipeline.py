"""The LexiconVLA artifact pipeline: what ``run --lexicon`` and ``ablate`` build when it is missing.

Steps, each cached under ``<artifacts>/pipeline/<step>/<key>/`` (``$LEXIBENCH_ARTIFACTS``
overrides ``artifacts/``), the key a hash of everything the step's output depends on (its
inputs' keys included, so a changed demo set re-keys everything downstream):

1. ``demos``: expert demos of the AtomAction tasks (profile ``demo_tasks``: every library task,
   or for ``smoke`` only the evaluated suite's tasks). Tasks whose demos exist in
   ``$LEXIBENCH_DEMOS`` with enough episodes are linked, not collected again.
2. ``dataset``: the AtomAction dataset built from them (template descriptions: no endpoint
   needed, the same result on every machine).
3. ``codebook/<variant>``: a VQAA model of the variant an arm needs (default, no-global,
   no-detail, no-v3a, size-x0.25 ... size-x2), trained on the dataset's train split.
4. ``adapter/<variant>``: the scene-aware adapter labelled by that frozen codebook.
5. ``policy``: the policies, all on the SAME demos of the suite's SEEN tasks (unseen tasks
   are never trained on by a policy; their segments are in the dataset), the same seed (so
   the same sample order and augmentations, see ``backbones.training``) and the same
   optimisation budget: ``base`` (no injector), ``codes`` (``--subtask-codes`` with the codes
   of a codebook variant) and ``subtask`` (``--subtask-only``: the w/o-codebooks control).

Resume: a step's directory holds a marker file, ``DONE.json``, written last (atomically).
A directory without it is an interrupted step: the step runs again and continues whatever
its builder can resume (demo files per task, dataset tasks, VQAA and policy checkpoints);
a directory with it is skipped.

Deviation from the paper's training protocol (Sec. 5.1 / "Simulation Setup and Evaluation
Protocol"): the paper pretrains the policy on atomic segments and then adapts it; here each
policy is trained once on the seen tasks' keyframe samples within the profile's budget (the
base and the code-conditioned arm still share demos, sample order and budget). Restoring it
means adding a pretraining step on the dataset's segments ahead of step 5.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from lexibench import atomic
from lexibench.errors import LexibenchError

from .profiles import Profile, resolve_profile

__all__ = ["Step", "cache_key", "run_step", "Pipeline", "prepare_arms", "artifacts_root", "MARKER",
           "CODEBOOK_VARIANT_OPTION", "arm_needs"]

PIPELINE_VERSION = 1
MARKER = "DONE.json"
#: Wrapper option of an ablation arm naming the VQAA variant it needs (consumed by :func:`prepare_arms`).
CODEBOOK_VARIANT_OPTION = "codebook_variant"
LIBRARY_SUITE = "atomaction"
SEEN_SUITE = "seen"
#: Which subtask each training keyframe is conditioned on: the default scheduler's replay on
#: the demo (``lexicon.segmentation``), as the arms' default scheduler holds it at evaluation.
SEGMENTS = "scheduled"

Progress = Callable[[str], None]


def artifacts_root() -> Path:
    """The artifacts root (:func:`lexibench.paths.artifacts_root`)."""
    from lexibench.paths import artifacts_root as root

    return root()


def cache_key(kind: str, inputs: Mapping[str, Any]) -> str:
    """A 12-hex-digit key of ``inputs`` (JSON, keys sorted): same inputs, same key."""
    blob = json.dumps({"pipeline": PIPELINE_VERSION, "kind": kind, "inputs": inputs}, sort_keys=True,
                      separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


def _atomic_json(path: Path, data: Any) -> None:
    atomic.write_json(path, data, indent=2, default=str)


@dataclass
class Step:
    """One cached pipeline step: its kind, the key of its inputs and its directory."""

    kind: str
    inputs: dict[str, Any]
    root: Path
    label: str = ""

    @property
    def key(self) -> str:
        return cache_key(self.kind, self.inputs)

    @property
    def dir(self) -> Path:
        return self.root / "pipeline" / self.kind / self.key

    @property
    def marker(self) -> Path:
        return self.dir / MARKER

    def done(self) -> bool:
        """Whether the step finished (its marker exists and is readable)."""
        try:
            json.loads(self.marker.read_text())
            return True
        except (OSError, ValueError):
            return False

    def info(self) -> dict[str, Any]:
        """The marker's content (the builder's summary)."""
        return json.loads(self.marker.read_text())


def run_step(step: Step, build: Callable[[Path], Mapping[str, Any] | None], progress: Progress) -> dict[str, Any]:
    """Run ``build(step.dir)`` unless the step is done; the marker is written last."""
    name = step.label or step.kind
    if step.done():
        progress(f"[pipeline] {name}: cached ({step.dir})")
        return step.info()
    resumed = step.dir.exists()
    progress(f"[pipeline] {name}: {'resuming' if resumed else 'building'} -> {step.dir}")
    step.dir.mkdir(parents=True, exist_ok=True)
    _atomic_json(step.dir / "inputs.json", step.inputs)
    t0 = time.perf_counter()
    summary = dict(build(step.dir) or {})
    seconds = round(time.perf_counter() - t0, 1)
    info = {"kind": step.kind, "key": step.key, "seconds": seconds, "finished": time.strftime("%Y-%m-%dT%H:%M:%S"),
            **summary}
    _atomic_json(step.marker, info)
    progress(f"[pipeline] {name}: done in {seconds:.0f} s")
    return info


def _demo_count(task_json: Path) -> int:
    try:
        return len(json.loads(task_json.read_text()).get("episodes", []))
    except (OSError, ValueError):
        return 0


def _task_ident(t: Any) -> dict[str, Any]:
    return {"name": t.name, "sim_task": t.sim_task, "instruction": t.instruction, "variations": list(t.variations),
            "split": t.split, "max_keyframes": t.max_keyframes}


def _file_ident(p: Path) -> list[Any]:
    st = p.stat()
    return [p.name, st.st_size, int(st.st_mtime)]


@dataclass
class ArmNeeds:
    """What one arm needs built: a policy kind (base / codes / subtask) and a codebook variant."""

    policy: str
    variant: str | None = None


def arm_needs(arm: Any) -> ArmNeeds:
    """The policy kind and VQAA variant of an arm (its options read, nothing changed)."""
    if not arm.wrapped:
        return ArmNeeds("base")
    wo = arm.wrapper_options or {}
    if wo.get("no_codebooks"):
        return ArmNeeds("subtask")
    return ArmNeeds("codes", str(wo.get(CODEBOOK_VARIANT_OPTION, "default")))


@dataclass
class Pipeline:
    """The steps of one (suite, backbone, profile); every method builds what is missing and returns its dir."""

    suite: Any
    backbone: str
    profile: Profile
    progress: Progress = field(default=lambda s: None)
    root: Path | None = None
    demos_source: str | None = None

    def __post_init__(self) -> None:
        self.root = Path(self.root) if self.root is not None else artifacts_root()
        if self.demos_source is None:
            self.demos_source = os.environ.get("LEXIBENCH_DEMOS")
        self._finished: set[Path] = set()

    def _run(self, step: Step, build: Callable[[Path], Mapping[str, Any] | None]) -> None:
        # a step is looked at once per process: later calls (every arm asks for the demos) stay quiet
        if step.dir in self._finished:
            return
        run_step(step, build, self.progress)
        self._finished.add(step.dir)

    # ------------------------------------------------------------------ demos
    def demo_suite(self) -> Any:
        """The suite whose tasks (and simulator options) the demos are collected with."""
        if self.profile.demo_tasks == "suite":
            return self.suite
        from lexibench.suite import resolve_suite

        return resolve_suite(LIBRARY_SUITE)

    def demos_step(self) -> Step:
        s = self.demo_suite()
        return Step("demos", {"suite": s.name, "tasks": [_task_ident(t) for t in s.tasks],
                              "simulator": s.simulator, "simulator_options": s.simulator_options,
                              "per_task": self.profile.demos_per_task}, self.root, "demos")

    def demos(self) -> Path:
        """The demo directory (``<task>.h5`` + ``.json`` per task)."""
        step = self.demos_step()
        self._run(step, self._build_demos)
        return step.dir / "files"

    def _build_demos(self, out: Path) -> dict[str, Any]:
        from lexibench_plugins.maniskill.demos import collect, format_table

        s = self.demo_suite()
        want = self.profile.demos_per_task
        files = out / "files"
        files.mkdir(parents=True, exist_ok=True)
        linked, todo = [], []
        for t in s.tasks:
            have = files / f"{t.name}.json"
            if (files / f"{t.name}.h5").exists() and _demo_count(have) >= want:
                continue  # collected before an interruption
            src = Path(self.demos_source) if self.demos_source else None
            if src is not None and (src / f"{t.name}.h5").is_file() and _demo_count(src / f"{t.name}.json") >= want:
                for ext in (".h5", ".json"):
                    link = files / f"{t.name}{ext}"
                    if link.is_symlink() or link.exists():
                        link.unlink()
                    link.symlink_to((src / f"{t.name}{ext}").resolve())
                linked.append(t.name)
            else:
                todo.append(t.name)
        if linked:
            self.progress(f"[pipeline] demos: {len(linked)} task(s) linked from {self.demos_source}")
        short: list[str] = []
        if todo:
            self.progress(f"[pipeline] demos: collecting {want} per task for {len(todo)} task(s): {', '.join(todo)}")
            results = collect(str(s.path or s.name), want, files, workers=self.profile.workers, tasks=todo)
            for line in format_table(results).splitlines():
                self.progress(f"[pipeline]   {line}")
            short = [r.task for r in results if r.kept == 0]
        counts = {t.name: _demo_count(files / f"{t.name}.json") for t in s.tasks}
        if all(c == 0 for c in counts.values()):
            raise LexibenchError(f"no expert demo succeeded for any task of {s.name}: nothing to train on")
        return {"counts": counts, "linked": linked, "collected": todo, "failed": short}

    # ---------------------------------------------------------------- dataset
    def dataset_step(self) -> Step:
        return Step("dataset", {"demos": self.demos_step().key, "suite": self.demo_suite().name,
                                "per_task": self.profile.train_demos_per_task, "describer": "templates"},
                    self.root, "dataset")

    def dataset(self) -> Path:
        """The AtomAction dataset directory."""
        demos = self.demos()
        step = self.dataset_step()

        def build(out: Path) -> dict[str, Any]:
            from .dataset.build import build_dataset

            manifest = build_dataset(out / "data", suite=str(self.demo_suite().path or self.demo_suite().name),
                                     demos_dir=demos, per_task=self.profile.train_demos_per_task,
                                     workers=self.profile.workers, describer="templates",
                                     log=lambda m: self.progress(f"[pipeline]   {m}"))
            return {"samples": manifest.get("counts", {}).get("samples", manifest.get("samples"))}

        self._run(step, build)
        return step.dir / "data"

    # --------------------------------------------------------------- codebook
    def vqaa_config(self, variant: str):
        from .vqaa.config import make_variant

        return make_variant(variant, **{**self.profile.vqaa_overrides, "steps": self.profile.vqaa_steps})

    def codebook_step(self, variant: str) -> Step:
        return Step("codebook", {"dataset": self.dataset_step().key, "config": self.vqaa_config(variant).to_dict()},
                    self.root, f"codebook {variant}")

    def codebook(self, variant: str = "default") -> Path:
        """The frozen VQAA checkpoint directory of ``variant``."""
        data = self.dataset()
        step = self.codebook_step(variant)

        def build(out: Path) -> dict[str, Any]:
            import torch

            from .vqaa.data import dataset_normalization, load_segments
            from .vqaa.train import train_codebook

            torch.set_num_threads(1)
            cfg = self.vqaa_config(variant)
            ckpt = out / "model"
            ds = load_segments(data, split="train", image_size=cfg.image_size, images=cfg.use_v3a, seed=cfg.seed)
            resume = (ckpt / "checkpoint.json").exists()
            summary = train_codebook(None if resume else cfg, ds, ckpt, steps=cfg.steps, resume=resume,
                                     show_progress=False, dataset_ref={"kind": "atomaction", "path": str(data)},
                                     normalization=dataset_normalization(ds))
            return {"steps": summary.get("steps"), "wall_s": summary.get("wall_s"),
                    "usage": summary.get("usage"), "segments": len(ds)}

        self._run(step, build)
        return step.dir / "model"

    # ---------------------------------------------------------------- adapter
    def adapter_config(self, variant: str):
        from .adapter import AdapterConfig

        v = self.vqaa_config(variant)
        sizes = dict(global_codebook_size=v.global_codebook_size, detail_codebook_size=v.detail_codebook_size,
                     num_detail_codes=v.num_detail_codes, use_global=v.use_global_codebook,
                     use_detail=v.use_detail_codebook, epochs=self.profile.adapter_epochs)
        return AdapterConfig.paper(**sizes) if self.profile.adapter_paper_size else AdapterConfig(**sizes)

    def adapter_step(self, variant: str) -> Step:
        return Step("adapter", {"codebook": self.codebook_step(variant).key,
                                "config": self.adapter_config(variant).to_dict()}, self.root, f"adapter {variant}")

    def adapter(self, variant: str = "default") -> Path:
        """The scene-aware adapter directory trained on the codes of ``variant``."""
        lexicon_dir = self.codebook(variant)
        data = self.dataset()
        step = self.adapter_step(variant)

        def build(out: Path) -> dict[str, Any]:
            import torch

            from .adapter import encode_samples, samples_from_dataset, train_adapter
            from .vqaa.api import FrozenLexicon

            torch.set_num_threads(1)
            cfg = self.adapter_config(variant)
            lexicon = FrozenLexicon.load(lexicon_dir)
            samples = samples_from_dataset(data, lexicon, cfg)
            self.progress(f"[pipeline]   adapter {variant}: {len(samples)} segments, encoding them once ...")
            enc = encode_samples(samples, cfg)
            _, report = train_adapter(enc, cfg, out / "model",
                                      meta={"lexicon": str(lexicon_dir), "dataset": str(data), "filters": {}})
            _atomic_json(out / "model" / "report.json", report)
            val = report.get("val", {})
            return {"steps": report.get("steps"), "val": {k: v for k, v in val.items() if isinstance(v, (int, float))}}

        self._run(step, build)
        return step.dir / "model"

    # --------------------------------------------------------------- policies
    def seen_tasks(self) -> list[str]:
        """The policies' whole training set: the suite's seen tasks, or, for a suite without any
        (``unseen``), those of the protocol's ``seen`` suite (as ``train policy`` defaults to)."""
        names = [t.name for t in self.suite.tasks if t.split == "seen"]
        if not names and self.suite.name != SEEN_SUITE:
            from lexibench.suite import resolve_suite

            names = [t.name for t in resolve_suite(SEEN_SUITE).tasks if t.split == "seen"]
        if not names:
            raise LexibenchError(f"suite {self.suite.name!r} has no seen task to train a policy on")
        return names

    def backbone_config(self):
        from dataclasses import fields, replace

        from lexibench_plugins.backbones import registry

        cls = registry.model_class(self.backbone)
        cfg = cls.config_cls()
        known = {f.name for f in fields(cfg)}
        over = {k: tuple(v) if isinstance(v, list) else v for k, v in self.profile.backbone_overrides.items()
                if k in known}
        return replace(cfg, **over)

    def policy_step(self, kind: str, variant: str | None = None) -> Step:
        if kind not in ("base", "codes", "subtask"):
            raise LexibenchError(f"unknown policy kind {kind!r} (base, codes or subtask)")
        p = self.profile
        inputs = {"demos": self.demos_step().key, "tasks": self.seen_tasks(), "per_task": p.train_demos_per_task,
                  "backbone": self.backbone, "config": self.backbone_config().to_dict(), "steps": p.policy_steps,
                  "batch_size": p.policy_batch_size, "seed": p.policy_seed, "kind": kind,
                  "codebook": self.codebook_step(variant).key if kind == "codes" else None,
                  # codes retrieved by the adapter, subtasks in the planner's wording (the paper's protocol)
                  "adapter": self.adapter_step(variant).key if kind == "codes" else None,
                  "wording": "planner" if kind != "base" else None,
                  "segments": SEGMENTS if kind != "base" else None}
        label = f"policy {self.backbone} {kind}" + (f" {variant}" if kind == "codes" else "")
        return Step("policy", inputs, self.root, label)

    def policy(self, kind: str, variant: str | None = None) -> Path:
        """A trained policy checkpoint directory: ``base``, ``codes`` (of ``variant``) or ``subtask``."""
        demos = self.demos()
        lexicon_dir = self.codebook(variant or "default") if kind == "codes" else None
        adapter_dir = self.adapter(variant or "default") if kind == "codes" else None
        step = self.policy_step(kind, variant or "default")

        def build(out: Path) -> dict[str, Any]:
            import torch

            from lexibench_plugins.lexicon.codes import training_conditioning
            from lexibench_plugins.backbones.language import encode
            from lexibench_plugins.backbones.samples import build_samples, demo_files
            from lexibench_plugins.backbones.training import TrainOptions, train

            torch.set_num_threads(1)
            p = self.profile
            cfg = self.backbone_config()
            files, missing = demo_files(demos, self.seen_tasks())
            if not files:
                raise LexibenchError(f"no demos of the seen tasks of {self.suite.name} in {demos}")
            if missing:
                self.progress(f"[pipeline]   warning: no demos for seen task(s) {', '.join(map(str, missing))}")
            cache = self.root / "cache" / "backbone-samples"
            samples = build_samples(files, cfg.cameras, cfg.num_points, p.train_demos_per_task, cache,
                                    lambda m: self.progress(f"[pipeline]   {m}"))
            lang = encode(samples.instructions, cache / "text-embeddings.npz")
            injector, conditioning = None, None
            if kind != "base":
                # subtasks in the planner's wording over the scheduler's segments; for ``codes`` the
                # adapter retrieves their codes at each segment's first keyframe (the paper's protocol)
                conditioning, injector = training_conditioning(
                    samples, adapter_dir=adapter_dir if kind == "codes" else None, lexicon_dir=lexicon_dir,
                    subtask_only=kind == "subtask", wording="planner", segments=SEGMENTS,
                    cache_dir=self.root / "cache" / "retrieved-codes")
                if kind == "codes":
                    write_sample_codes(samples, conditioning, out / "codes.npz")
            # the same schedule for every arm: warm-up a tenth of the budget (the default 100 steps
            # would swallow a smoke budget whole)
            opts = TrainOptions(steps=p.policy_steps, batch_size=p.policy_batch_size, seed=p.policy_seed,
                                warmup_steps=max(1, min(100, p.policy_steps // 10)),
                                save_every=max(10, p.policy_steps // 4), threads=1)
            ckpt = out / "model"
            extra = {"train": {"suite": self.suite.name, "demos": str(demos), "per_task": p.train_demos_per_task,
                               "demos_per_task": samples.meta.get("demos_per_task"), "key": samples.meta.get("key"),
                               "subtask_codes": kind != "base", "subtask_only": kind == "subtask",
                               "lexicon": str(lexicon_dir) if lexicon_dir else None,
                               "adapter": str(adapter_dir) if adapter_dir else None, "wording": "planner",
                               "segments": SEGMENTS if kind != "base" else None,
                               "profile": p.name,
                               "missing_tasks": [str(m) for m in missing]}}
            self.progress(f"[pipeline]   training {self.backbone} ({kind}) on {len(samples)} samples of "
                          f"{len(files)} seen task(s), {p.policy_steps} steps")
            meta = train(self.backbone, samples, cfg, ckpt, opts, injector=injector, conditioning=conditioning,
                         lang=lang, resume=(ckpt / "checkpoint.json").exists(), extra_meta=extra, progress=False,
                         log=lambda m: self.progress(f"[pipeline]   {m}"))
            t = meta["train"]
            return {"step": t["step"], "elapsed_s": t["elapsed_s"], "samples": t["samples"],
                    "last_metrics": t.get("last_metrics")}

        self._run(step, build)
        return step.dir / "model"


def write_sample_codes(samples: Any, conditioning: Any, path: Path) -> None:
    """Write the frozen codes of every policy training sample to ``path`` (``.npz`` with the
    sample set's key, for provenance): ``global_codes`` (S, d_c) and ``detail_codes``
    (S, N_d, d_c) as ``lexicon.codes.retrieved_conditioning`` retrieved them for the
    reference planner's default wording (the codes of the other styles are drawn in training).
    """
    import numpy as np

    arrays: dict[str, Any] = {"key": np.asarray(str(samples.meta.get("key")))}
    # a codebook ablated away (no-global / no-detail) is left out of the file: the policy gets no such input
    if conditioning.global_codes is not None:
        arrays["global_codes"] = conditioning.global_codes
    if conditioning.detail_codes is not None:
        arrays["detail_codes"] = conditioning.detail_codes
    atomic.save_npz(path, **arrays)


def trainable_backbones() -> set[str]:
    """Backbones the pipeline can train (``plugins/backbones`` registry); empty without that plugin."""
    try:
        from lexibench_plugins.backbones import registry
    except ImportError:
        return set()
    return set(registry.names())


def prepare_arms(arms: Sequence[Any], suite: Any, profile: str | None, progress: Progress,
                 root: Path | None = None) -> dict[str, Any] | None:
    """Fill in the checkpoints every arm needs (building them first), in place.

    Arms whose backbone is not trainable here (an expert, a test double) are left alone (a
    code arm of one without an ``adapter`` is a one-line error: nothing could give it codes), and
    so is an arm that already names its ``checkpoint`` (and, for a lexicon arm, its
    ``adapter``). Without ``profile`` a run with a lexicon arm is prepared at
    :data:`~.profiles.DEFAULT_PROFILE` scale, its base arms included (``run --lexicon`` on a
    fresh clone: the base must be trained on the same demos, order and budget as the lexicon
    arm it is paired with, not looked up among the user's own checkpoints); a run without
    one keeps its default checkpoint lookup. Returns the profile's evaluation plan
    (``profile``, ``seeds``, ``episodes``) when a profile was given or an arm was prepared,
    else None.
    """
    if profile is None and not any(a.wrapped for a in arms):
        for a in arms:
            (a.wrapper_options or {}).pop(CODEBOOK_VARIANT_OPTION, None)
        return None
    prof = resolve_profile(profile)
    trainable = trainable_backbones()
    pipes: dict[str, Pipeline] = {}
    prepared = False
    for arm in arms:
        needs = arm_needs(arm)
        wo = arm.wrapper_options
        wo.pop(CODEBOOK_VARIANT_OPTION, None)
        if arm.backbone not in trainable:
            if needs.policy == "codes" and not wo.get("adapter"):
                raise LexibenchError(
                    f"{arm.name}: backbone {arm.backbone!r} is not a trainable keyframe model, so the pipeline "
                    "cannot train it to take codes; register it with register_keyframe_models (CONTRIBUTING), "
                    "or give --wrapper-option adapter=DIR to run it on retrieved codes it does not take")
            continue
        pipe = pipes.setdefault(arm.backbone, Pipeline(suite, arm.backbone, prof, progress, root))
        if needs.policy == "codes" and not wo.get("adapter"):
            wo["adapter"] = str(pipe.adapter(needs.variant))
            wo.setdefault("lexicon", str(pipe.codebook(needs.variant)))
            prepared = True
        if not arm.backbone_options.get("checkpoint"):
            arm.backbone_options["checkpoint"] = str(pipe.policy(needs.policy, needs.variant))
            prepared = True
    if profile is None and not prepared:
        return None  # nothing built: the suite's own plan stands
    return {"profile": prof.name, "seeds": list(prof.seeds), "episodes": prof.episodes}

"""Task suites: YAML files validated into dataclasses with errors that name file and key.

A suite file::

    name: smoke
    description: a few quick tasks
    simulator: maniskill          # the simulator plugin that builds the tasks
    simulator_options: {}         # passed to the simulator factory
    seeds: [0, 1, 2]              # default 0, 1, 2 (the paper's three seeds)
    episodes: 25                  # per task and seed (default 25, as in the paper)
    max_keyframes: 25             # default for tasks that do not set their own
    tasks:
      - name: pick_cube
        sim_task: PickCube-v1
        split: seen               # seen | unseen
        category: transport
        instruction: pick up the cube   # optional: without it the simulator's task library
        variations: [lift the cube]     #   supplies the instruction and its paraphrases
        max_keyframes: 10
        options: {}               # passed to the simulator for this task
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import SuiteError
from .interfaces import TaskSpec
from .textfile import read_yaml

#: seen: policies train on it; unseen: policy-unseen (evaluation only); extra: a task that
#: only feeds the AtomAction dataset (the lexicon's extra coverage), never a policy's table.
SPLITS = ("seen", "unseen", "extra")
DEFAULT_SEEDS = (0, 1, 2)
DEFAULT_EPISODES = 25
DEFAULT_MAX_KEYFRAMES = 25

_SUITE_KEYS = {
    "name": str, "description": str, "simulator": str, "simulator_options": dict,
    "seeds": list, "episodes": int, "max_keyframes": int, "tasks": list,
}
_REQUIRED_SUITE_KEYS = ("name", "tasks")
_TASK_KEYS = {
    "name": str, "sim_task": str, "split": str, "category": str, "instruction": str,
    "variations": list, "max_keyframes": int, "options": dict,
}
_REQUIRED_TASK_KEYS = ("name", "sim_task", "split")


@dataclass(frozen=True)
class Suite:
    """A validated suite."""

    name: str
    description: str
    simulator: str
    simulator_options: dict[str, Any]
    seeds: tuple[int, ...]
    episodes: int
    tasks: tuple[TaskSpec, ...]
    path: str | None = field(default=None, compare=False)

    def task(self, name: str) -> TaskSpec:
        """The task called ``name``."""
        for t in self.tasks:
            if t.name == name:
                return t
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        """The resolved suite as plain data (what the manifest stores and the hash covers)."""
        return {
            "name": self.name,
            "description": self.description,
            "simulator": self.simulator,
            "simulator_options": self.simulator_options,
            "seeds": list(self.seeds),
            "episodes": self.episodes,
            "tasks": [
                {
                    "name": t.name, "sim_task": t.sim_task, "split": t.split, "category": t.category,
                    "instruction": t.instruction, "variations": list(t.variations),
                    "max_keyframes": t.max_keyframes, "options": dict(t.options),
                }
                for t in self.tasks
            ],
        }

    def digest(self) -> str:
        """SHA-256 of the resolved suite: two files that resolve the same hash the same."""
        blob = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()


def _type_name(t: type) -> str:
    return {str: "a string", int: "an integer", list: "a list", dict: "a mapping"}[t]


def _check_keys(where: str, data: Any, schema: dict[str, type], required: tuple[str, ...], fail) -> None:
    if not isinstance(data, dict):
        fail(where.rstrip(".") or "(top level)", f"must be a mapping, got {type(data).__name__}")
    for key in data:
        if key not in schema:
            fail(f"{where}{key}", f"unknown key (allowed: {', '.join(schema)})")
    for key in required:
        if key not in data:
            fail(f"{where}{key}", "missing required key")
    for key, value in data.items():
        want = schema[key]
        # bool is an int subclass in Python; a YAML 'yes' must not pass as a count
        if not isinstance(value, want) or (want is int and isinstance(value, bool)):
            fail(f"{where}{key}", f"must be {_type_name(want)}, got {type(value).__name__} {value!r}")


def parse_suite(data: Any, source: str = "<suite>") -> Suite:
    """Validate loaded YAML data into a :class:`Suite`; raises :class:`SuiteError`."""

    def fail(key: str, what: str):
        raise SuiteError(f"{source}: {key}: {what}")

    if data is None:
        fail("(top level)", "the file is empty")
    _check_keys("", data, _SUITE_KEYS, _REQUIRED_SUITE_KEYS, fail)
    if not data["name"].strip():
        fail("name", "must not be empty")
    seeds = data.get("seeds", list(DEFAULT_SEEDS))
    if not seeds:
        fail("seeds", "must list at least one seed")
    for i, s in enumerate(seeds):
        if not isinstance(s, int) or isinstance(s, bool) or s < 0:
            fail(f"seeds[{i}]", f"must be a non-negative integer, got {s!r}")
    if len(set(seeds)) != len(seeds):
        fail("seeds", f"has duplicates: {seeds}")
    episodes = data.get("episodes", DEFAULT_EPISODES)
    if episodes < 1:
        fail("episodes", f"must be at least 1, got {episodes}")
    default_kf = data.get("max_keyframes", DEFAULT_MAX_KEYFRAMES)
    if default_kf < 1:
        fail("max_keyframes", f"must be at least 1, got {default_kf}")
    if not data["tasks"]:
        fail("tasks", "must list at least one task")
    tasks = []
    names: set[str] = set()
    for i, t in enumerate(data["tasks"]):
        where = f"tasks[{i}]."
        _check_keys(where, t, _TASK_KEYS, _REQUIRED_TASK_KEYS, fail)
        name = t["name"]
        if not name.strip() or "/" in name or any(c.isspace() for c in name):
            fail(f"{where}name", f"must be a non-empty name without spaces or '/', got {name!r}")
        if name in names:
            fail(f"{where}name", f"duplicate task {name!r}")
        names.add(name)
        if t["split"] not in SPLITS:
            fail(f"{where}split", f"must be one of {', '.join(SPLITS)}, got {t['split']!r}")
        if "instruction" in t and not t["instruction"].strip():
            fail(f"{where}instruction", "must not be empty (leave it out to use the simulator's own)")
        if "variations" in t and "instruction" not in t:
            fail(f"{where}variations", "needs an instruction beside it")
        variations = t.get("variations", [])
        for j, v in enumerate(variations):
            if not isinstance(v, str) or not v.strip():
                fail(f"{where}variations[{j}]", f"must be a non-empty string, got {v!r}")
        kf = t.get("max_keyframes", default_kf)
        if kf < 1:
            fail(f"{where}max_keyframes", f"must be at least 1, got {kf}")
        tasks.append(TaskSpec(
            name=name, sim_task=t["sim_task"], split=t["split"], category=t.get("category", ""),
            instruction=t.get("instruction", ""), variations=tuple(variations), max_keyframes=kf,
            options=dict(t.get("options", {})),
        ))
    return Suite(
        name=data["name"], description=data.get("description", ""),
        simulator=data.get("simulator", "maniskill"),
        simulator_options=dict(data.get("simulator_options", {})),
        seeds=tuple(seeds), episodes=episodes, tasks=tuple(tasks), path=source,
    )


def load_suite_file(path: str | os.PathLike) -> Suite:
    """Load and validate one suite file."""
    p = Path(path)
    return parse_suite(read_yaml(p, "suite", SuiteError), str(p))


def shipped_suites() -> Path:
    """The folder of the suites (with ``references/`` and ``ablations/``) shipped as package data."""
    from importlib.resources import files

    return Path(str(files("lexibench") / "suites"))


def suite_dirs() -> list[Path]:
    """Where suites are looked up by name: ``$LEXIBENCH_SUITE_PATH``, ./suites, then the suites
    shipped with the package (``lexibench/suites``, read through importlib.resources)."""
    dirs = [Path(d) for d in os.environ.get("LEXIBENCH_SUITE_PATH", "").split(os.pathsep) if d]
    dirs.append(Path.cwd() / "suites")
    dirs.append(shipped_suites())
    out: list[Path] = []
    for d in dirs:
        if d.is_dir() and d.resolve() not in [o.resolve() for o in out]:
            out.append(d)
    return out


def find_suites() -> dict[str, Path]:
    """Suite name (file stem) -> path, first match along :func:`suite_dirs` wins."""
    found: dict[str, Path] = {}
    for d in suite_dirs():
        for f in sorted(d.glob("*.yaml")):
            found.setdefault(f.stem, f)
    return found


def resolve_suite(name_or_path: str) -> Suite:
    """Load a suite given by name (``smoke``) or by path (``my/suite.yaml``)."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return load_suite_file(p)
    suites = find_suites()
    if name_or_path not in suites:
        known = ", ".join(sorted(suites)) or "none"
        raise SuiteError(f"unknown suite {name_or_path!r} (available: {known})")
    return load_suite_file(suites[name_or_path])

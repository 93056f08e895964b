"""The model zoo: trained artifacts kept in the repository, one folder per entry.

``zoo/<name>/`` holds an artifact in its own checkpoint format (a backbone policy: the
``model.safetensors`` / ``optimizer.safetensors`` / ``checkpoint.json`` of ``train policy``)
and a ``card.yaml`` that says what it is, how it was trained (command, commit, data,
schedule, one line per training stint) and how well it does (the measured evaluation,
with one history line per measurement). The zoo knows artifacts by ``kind`` (``policy``,
``lexicon``, ``adapter``, ...), ``backbone`` and training ``suite``; plugins look their
defaults up here (:func:`find`) after the user's own checkpoints.

The zoo root is ``$LEXIBENCH_ZOO`` or the ``zoo/`` folder of the checkout.
"""

from __future__ import annotations

import os
import platform
import re
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping

import yaml

from . import atomic
from .errors import LexibenchError
from .textfile import read_yaml

CARD = "card.yaml"
CARD_FORMAT = "lexibench-zoo-card/1"
_NAME = re.compile(r"^[a-z0-9][a-z0-9_.-]{0,63}$")

_MEAN_STD = {"type": "object", "required": ["mean", "std"],
             "properties": {"mean": {"type": "number"}, "std": {"type": ["number", "null"]}}}
_EVALUATION = {
    "type": "object",
    "required": ["step", "command", "plan", "groups", "tasks", "date"],
    "properties": {
        "step": {"type": "integer", "minimum": 0},
        "command": {"type": "string"},
        "plan": {"type": "object", "required": ["suite", "seeds", "episodes", "tasks"],
                 "properties": {"suite": {"type": "string"},
                                "seeds": {"type": "array", "items": {"type": "integer"}},
                                "episodes": {"type": "integer", "minimum": 1},
                                "tasks": {"type": "integer", "minimum": 1}}},
        "groups": {"type": "object", "additionalProperties": _MEAN_STD},
        "tasks": {"type": "object", "additionalProperties": _MEAN_STD},
        "date": {"type": "string"},
        "commit": {"type": ["string", "null"]},
        "runs": {"type": "array", "items": {"type": "string"}},
    },
}
#: The JSON schema every ``card.yaml`` is validated against.
CARD_SCHEMA: dict[str, Any] = {
    "type": "object",
    "required": ["format", "name", "kind", "description", "status", "training"],
    "properties": {
        "format": {"const": CARD_FORMAT},
        "name": {"type": "string", "pattern": _NAME.pattern},
        "kind": {"type": "string", "minLength": 1},
        "backbone": {"type": ["string", "null"]},
        "suite": {"type": ["string", "null"]},
        "description": {"type": "string", "minLength": 1},
        "status": {"enum": ["training", "plateau", "final"]},
        "status_note": {"type": "string"},
        "module": {"type": "string"},
        "subtask_codes": {"type": "boolean"},
        "config": {"type": ["object", "null"]},
        "training": {
            "type": "object",
            "required": ["command", "data", "schedule", "stints"],
            "properties": {
                "command": {"type": "string"},
                "data": {"type": "object", "required": ["suite", "tasks", "demos_per_task", "regenerate"],
                         "properties": {"suite": {"type": "string"},
                                        "tasks": {"type": "array", "items": {"type": "string"}},
                                        "demos_per_task": {"type": ["integer", "null"]},
                                        "regenerate": {"type": "string"},
                                        "digest": {"type": "string"},
                                        "collection_wall_s": {"type": ["number", "null"]}}},
                "schedule": {"type": "object", "required": ["steps_planned", "steps_done"],
                             "properties": {"steps_planned": {"type": ["integer", "null"], "minimum": 1},
                                            "steps_done": {"type": "integer", "minimum": 0}}},
                "stints": {"type": "array", "items": {
                    "type": "object",
                    "required": ["start_step", "end_step", "wall_s", "machine", "device", "commit", "date"],
                    "properties": {"start_step": {"type": "integer", "minimum": 0},
                                   "end_step": {"type": "integer", "minimum": 0},
                                   "wall_s": {"type": "number", "minimum": 0},
                                   "machine": {"type": "string"}, "device": {"type": "string"},
                                   "threads": {"type": "integer"}, "commit": {"type": ["string", "null"]},
                                   "date": {"type": "string"}, "command": {"type": ["string", "null"]},
                                   "demos_digest": {"type": ["string", "null"]}}}},
            },
        },
        "evaluation": {"anyOf": [_EVALUATION, {"type": "null"}]},
        "history": {"type": "array", "items": {
            "type": "object", "required": ["step", "date"],
            "properties": {"step": {"type": "integer"}, "date": {"type": "string"},
                           "evaluation": {"type": ["string", "null"]}, "note": {"type": "string"}}}},
    },
}


# -- where -----------------------------------------------------------------------------
def zoo_root() -> Path:
    """``$LEXIBENCH_ZOO`` or ``<checkout>/zoo``."""
    env = os.environ.get("LEXIBENCH_ZOO")
    if env:
        if Path(env).exists() and not Path(env).is_dir():
            raise LexibenchError(f"LEXIBENCH_ZOO={env} is not a directory")
        return Path(env)
    from .paths import checkout_root

    root = checkout_root()
    return (root if root is not None else Path(__file__).resolve().parent.parent) / "zoo"


def check_name(name: str) -> str:
    """``name`` when it is a valid entry name (lower case, digits, ``_.-``), else LexibenchError."""
    if not isinstance(name, str) or not _NAME.match(name):
        raise LexibenchError(f"bad zoo entry name {name!r}: lower-case letters, digits and _ . - only")
    return name


def entry_dir(name: str) -> Path:
    """The folder of entry ``name`` (it need not exist yet)."""
    return zoo_root() / check_name(name)


# -- cards -----------------------------------------------------------------------------
def validate_card(card: Any, where: str = "card") -> dict[str, Any]:
    """``card`` when it satisfies :data:`CARD_SCHEMA`; else one-line LexibenchError."""
    import jsonschema

    try:
        jsonschema.validate(card, CARD_SCHEMA)
    except jsonschema.ValidationError as exc:
        path = "/".join(str(p) for p in exc.absolute_path) or "(top level)"
        raise LexibenchError(f"invalid zoo card {where}: {path}: {exc.message}") from None
    return card


def load_card(name_or_dir: str | Path) -> dict[str, Any]:
    """The validated card of an entry (by name or folder)."""
    d = Path(name_or_dir) if (isinstance(name_or_dir, Path) or os.sep in str(name_or_dir)) else entry_dir(name_or_dir)
    p = d / CARD
    if not p.is_file():
        raise LexibenchError(f"no zoo entry {d.name!r} (no {CARD} in {d}); see `lexibench zoo list`")
    card = read_yaml(p, "zoo card")
    validate_card(card, str(p))
    if card["name"] != d.name:
        raise LexibenchError(f"invalid zoo card {p}: name {card['name']!r} is not its folder's {d.name!r}")
    return card


def write_card(card: Mapping[str, Any]) -> Path:
    """Validate and write an entry's card atomically."""
    card = validate_card(dict(card), card.get("name", "?"))
    d = entry_dir(card["name"])
    d.mkdir(parents=True, exist_ok=True)
    return atomic.write_text(d / CARD, yaml.safe_dump(card, sort_keys=False, width=110, allow_unicode=True))


def entries(root: Path | None = None) -> list[dict[str, Any]]:
    """Every entry's validated card, by name (a damaged card raises)."""
    root = root or zoo_root()
    if not root.is_dir():
        return []
    return [load_card(d) for d in sorted(root.iterdir()) if (d / CARD).is_file()]


#: File endings of pickles (which can run code when loaded): never part of an entry.
PICKLE_SUFFIXES = (".pt", ".pth", ".bin", ".pkl", ".pickle", ".ckpt")


def check_weights(entry: Path) -> int:
    """Every weights file of ``entry`` is safetensors with a readable header, and none is a
    pickle; returns how many files were checked (a bad one raises one line)."""
    from safetensors import safe_open

    n = 0
    for f in sorted(entry.rglob("*")):
        if f.suffix in PICKLE_SUFFIXES:
            raise LexibenchError(f"zoo entry {entry.name}: {f.relative_to(entry)} is a pickle; entries hold "
                                 "safetensors weights only")
        if f.suffix == ".safetensors":
            try:
                with safe_open(str(f), framework="numpy") as st:
                    list(st.keys())
            except Exception as exc:  # noqa: BLE001 - any unreadable header is a damaged entry
                raise LexibenchError(f"zoo entry {entry.name}: {f.relative_to(entry)} is not a readable "
                                     f"safetensors file ({type(exc).__name__})") from None
            n += 1
    return n


def measured_score(card: Mapping[str, Any]) -> float:
    """An entry's measured mean success on its own training suite's group (e.g. ``seen``);
    -1 when it has not been evaluated."""
    groups = (card.get("evaluation") or {}).get("groups") or {}
    value = groups.get(card.get("suite")) or {}
    return float(value["mean"]) if isinstance(value.get("mean"), (int, float)) else -1.0


def find(kind: str, backbone: str | None = None, suite: str | None = None, **match: Any) -> tuple[Path, dict] | None:
    """The entry of ``kind`` for (``backbone``, ``suite``) and any further card fields in
    ``match`` (``None`` when there is none): of several, the best measured on its suite
    (:func:`measured_score`; a tie goes to the first name). Cards that fail validation are
    skipped."""
    found = list(_matches(kind, backbone, suite, **match))
    if not found:
        return None
    return max(found, key=lambda entry: measured_score(entry[1]))  # max keeps the first of equals


def _matches(kind: str, backbone: str | None, suite: str | None, **match: Any) -> Iterator[tuple[Path, dict]]:
    root = zoo_root()
    if not root.is_dir():
        return
    for d in sorted(root.iterdir()):
        if not (d / CARD).is_file():
            continue
        try:
            card = load_card(d)
        except LexibenchError:
            continue
        if card["kind"] != kind:
            continue
        if backbone is not None and card.get("backbone") != backbone:
            continue
        if suite is not None and card.get("suite") != suite:
            continue
        if any((bool(card.get(k)) if isinstance(v, bool) else card.get(k)) != v for k, v in match.items()):
            continue
        yield d, card


def format_groups(groups: Iterable[tuple[str, Mapping[str, Any]]]) -> str:
    """``"seen 37.4 ± 1.7, unseen 27.5 ± 4.3"`` from (group, {mean, std}) pairs (no std: mean alone)."""
    return ", ".join(f"{g} {v['mean']:.1f}" + (f" ± {v['std']:.1f}" if v.get("std") is not None else "")
                     for g, v in groups)


def summary(card: Mapping[str, Any]) -> str:
    """One line: name, steps, measured groups."""
    sched = card["training"]["schedule"]
    planned = sched.get("steps_planned")
    steps = f"{sched['steps_done']:,}" + (f"/{planned:,}" if planned else "") + " steps"
    ev = card.get("evaluation")
    if ev:
        groups = format_groups((g, v) for g, v in ev["groups"].items() if g != "overall" or len(ev["groups"]) == 1)
        plan = ev["plan"]
        measured = f"{groups} ({len(plan['seeds'])} seeds x {plan['episodes']} episodes, step {ev['step']:,})"
    else:
        measured = "not evaluated yet"
    return f"zoo/{card['name']}: {steps}, {measured} [{card['status']}]"


# -- updates ---------------------------------------------------------------------------
def commit_id() -> str | None:
    """The checkout's commit, ``-dirty`` when tracked files outside ``zoo/`` changed."""
    from .store import git_commit

    return git_commit(12, ignore=("zoo",))


def machine(device: str = "cpu") -> str:
    """A description of this machine (no host name): cores, memory, the vector instructions
    torch's CPU kernels use (AVX2, AVX512: stints on the same core count differ by up to 4x
    between them), accelerator."""
    cores = os.cpu_count() or 0
    try:
        mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
        mem_s = f", {mem:.0f} GiB"
    except (ValueError, OSError, AttributeError):
        mem_s = ""
    desc = f"{cores} CPU cores{mem_s}, {platform.machine()}"
    try:
        import torch

        desc += f" {torch.backends.cpu.get_cpu_capability()}"
    except Exception:  # noqa: BLE001 - a description only
        pass
    if device == "cuda":
        try:
            import torch

            desc += f", {torch.cuda.get_device_name(0)}"
        except Exception:  # noqa: BLE001 - a description only
            desc += ", CUDA GPU"
    return desc


def _today() -> str:
    from .store import now

    return now()


def record_training_stint(name: str, *, kind: str, backbone: str | None, suite: str | None, data: Mapping[str, Any],
                          schedule: Mapping[str, Any], stint: Mapping[str, Any], finished: bool,
                          config: Mapping[str, Any] | None = None, description: str | None = None,
                          module: str | None = None) -> dict[str, Any]:
    """Create or update entry ``name``'s card with a finished training stint."""
    d = entry_dir(name)
    card: dict[str, Any]
    if (d / CARD).is_file():
        card = load_card(d)
    else:
        card = {"format": CARD_FORMAT, "name": name, "kind": kind, "backbone": backbone, "suite": suite,
                "description": description or f"{backbone or kind} trained on the {suite} suite's expert demos",
                "status": "training", "training": {"command": "", "data": {}, "schedule": {}, "stints": []},
                "evaluation": None, "history": []}
    if module:
        card["module"] = module
    if config is not None:
        card["config"] = dict(config)
    t = card["training"]
    if (stint.get("command") and stint["start_step"] == 0) or not t.get("command"):
        t["command"] = stint.get("command") or ""
    t["data"] = {**t.get("data", {}), **dict(data)}
    t["schedule"] = {**t.get("schedule", {}), **dict(schedule)}
    line = {"start_step": int(stint["start_step"]), "end_step": int(stint["end_step"]),
            "wall_s": float(stint["wall_s"]), "machine": machine(str(stint.get("device", "cpu"))),
            "device": str(stint.get("device", "cpu")), "threads": int(stint.get("threads", 1)),
            "commit": stint.get("commit") or commit_id(), "date": _today(), "command": stint.get("command")}
    if stint.get("demos_digest"):
        line["demos_digest"] = str(stint["demos_digest"])
    if line["end_step"] > line["start_step"]:
        t["stints"].append(line)
    if finished and card["status"] == "training":
        card["status"] = "final"
    write_card(card)
    return card


def evaluation_from_runs(run_dirs: Iterable[str], command: str, step: int) -> dict[str, Any]:
    """The card's ``evaluation`` block from finished run directories of one arm."""
    from .report import group_summary, load_results, per_task

    results = load_results(list(run_dirs))
    if results.records.empty:
        raise LexibenchError("these runs hold no episode records")
    arms = sorted({m.arm for m in results.methods})
    if len(arms) != 1:
        raise LexibenchError(f"the runs hold {len(arms)} arms ({', '.join(arms)}); give runs of one arm")
    records = results.records.assign(method=arms[0])  # e.g. a seen and an unseen run of the same arm
    gs = group_summary(records)
    pt = per_task(records)

    def ms(mean: float, std: float) -> dict[str, Any]:
        return {"mean": round(float(mean), 2), "std": None if std != std else round(float(std), 2)}

    suites = sorted({m["config"]["suite"]["name"] for m in results.manifests.values()})
    seeds = sorted({int(s) for s in records["seed"]})
    episodes = int(records.groupby(["task", "seed"]).size().max())
    return {
        "step": int(step), "command": command,
        "plan": {"suite": "+".join(suites), "seeds": seeds, "episodes": episodes,
                 "tasks": int(records["task"].nunique())},
        "groups": {r["group"]: ms(r["mean"], r["std"]) for _, r in gs.iterrows()},
        "tasks": {r["task"]: ms(r["mean"], r["std"]) for _, r in pt.iterrows()},
        "date": _today(), "commit": commit_id(), "runs": sorted(results.manifests),
    }


def record_evaluation(name: str, evaluation: Mapping[str, Any], note: str | None = None) -> dict[str, Any]:
    """Make ``evaluation`` the entry's current one and add a history line."""
    card = load_card(name)
    card["evaluation"] = dict(evaluation)
    groups = format_groups(evaluation["groups"].items())
    plan = evaluation["plan"]
    line: dict[str, Any] = {"step": int(evaluation["step"]), "date": evaluation["date"],
                            "evaluation": f"{groups} ({plan['suite']}, {len(plan['seeds'])} seeds x "
                                          f"{plan['episodes']} episodes)"}
    if note:
        line["note"] = note
    card.setdefault("history", []).append(line)
    write_card(card)
    return card

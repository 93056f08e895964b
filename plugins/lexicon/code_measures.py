"""What the retrieved codes carry: ``lexibench analyze codes RUN... [--training-codes NPZ]``.

From the episode records of LexiconVLA arms (each keyframe's ``info["codes"]``: the global
and detail code indices the scene-aware adapter retrieved, flagged ``retrieved`` where a new
retrieval happened, and ``info["subtask"]``: the subtask instruction and its atomic-action
label), per split (seen / unseen tasks) and arm:

- ``H(G)`` and ``H(G | text)``: the entropy (bits) of the global code over the retrievals, and
  its conditional entropy given the subtask instruction. ``H(G | text) = 0`` means the code is
  a function of the text alone: it carries nothing the instruction does not (the adapter
  ignored the scene); the upper bound ``H(G)`` means the text says nothing about it.
- ``H(D)`` and ``H(D | text)``: the same for the detail codes, averaged over the detail slots.
- distinct global codes per atomic-action label (and the labels' mean), and distinct detail
  codes per label.
- coverage: the share of retrievals whose global code, and whose every detail code, lies in a
  reference set: the codes retrieved for the policy's training samples (``--training-codes``,
  the ``retrieved-*.npz`` of the artifacts' ``cache/retrieved-codes``) or, without it, the
  codes retrieved on the runs' seen tasks. Low unseen coverage means unseen subtasks are
  conditioned on codes the policy never trained with.

Only retrievals count (a code held over several keyframes counts once).
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from lexibench.errors import LexibenchError
from lexibench.interfaces import SUBTASK_INFO


@dataclass
class Retrieval:
    """One retrieval of an episode: its arm, split, subtask text and label, and the indices."""

    arm: str
    split: str
    text: str
    label: str
    global_index: int | None
    detail_indices: tuple[int, ...]


def retrievals(records: Iterable[dict[str, Any]]) -> list[Retrieval]:
    """The retrievals logged in episode records (keyframes whose codes were retrieved anew)."""
    out = []
    for rec in records:
        for step in rec.get("steps") or []:
            info = step.get("info") or {}
            codes, sub = info.get("codes"), info.get(SUBTASK_INFO)
            if not isinstance(codes, dict) or not codes.get("retrieved") or not isinstance(sub, dict):
                continue
            g = codes.get("global_index")
            d = codes.get("detail_indices")
            d = tuple(int(x) for x in (d if isinstance(d, list) else [] if d is None else [d]))
            out.append(Retrieval(str(rec.get("arm", "")), str(rec.get("split", "")), str(sub.get("instruction", "")),
                                 str(sub.get("action", "")), None if g is None else int(g), d))
    return out


def entropy(values: Sequence[Any]) -> float:
    """Shannon entropy (bits) of the empirical distribution of ``values``."""
    n = len(values)
    if not n:
        return float("nan")
    return -sum((c / n) * math.log2(c / n) for c in Counter(values).values())


def conditional_entropy(values: Sequence[Any], given: Sequence[Any]) -> float:
    """``H(values | given)`` in bits: the entropy of ``values`` within each ``given`` value,
    weighted by how often that value occurs."""
    if len(values) != len(given):
        raise ValueError("values and given differ in length")
    groups: dict[Any, list[Any]] = defaultdict(list)
    for v, g in zip(values, given):
        groups[g].append(v)
    n = len(values)
    return float("nan") if not n else sum(len(vs) / n * entropy(vs) for vs in groups.values())


@dataclass
class CodeMeasures:
    """The measures of one (arm, split)."""

    arm: str
    split: str
    retrievals: int
    texts: int
    h_global: float
    h_global_given_text: float
    h_detail: float
    h_detail_given_text: float
    global_per_label: dict[str, int] = field(default_factory=dict)
    detail_per_label: dict[str, int] = field(default_factory=dict)
    global_coverage: float | None = None
    detail_coverage: float | None = None
    reference: str = ""


def _slots(rs: Sequence[Retrieval]) -> int:
    return max((len(r.detail_indices) for r in rs), default=0)


def measure(rs: Sequence[Retrieval], reference: tuple[set[int], set[int]] | None = None,
            reference_name: str = "") -> CodeMeasures:
    """The measures of retrievals ``rs`` (one arm and split), with coverage of ``reference``
    ``(global codes, detail codes)`` when given."""
    texts = [r.text for r in rs]
    g = [r.global_index for r in rs]
    slots = _slots(rs)
    h_d = [entropy([r.detail_indices[j] for r in rs if len(r.detail_indices) > j]) for j in range(slots)]
    h_dt = [conditional_entropy([r.detail_indices[j] for r in rs if len(r.detail_indices) > j],
                                [r.text for r in rs if len(r.detail_indices) > j]) for j in range(slots)]
    by_label_g: dict[str, set] = defaultdict(set)
    by_label_d: dict[str, set] = defaultdict(set)
    for r in rs:
        by_label_g[r.label].add(r.global_index)
        by_label_d[r.label].update(r.detail_indices)
    m = CodeMeasures(
        arm=rs[0].arm if rs else "", split=rs[0].split if rs else "", retrievals=len(rs), texts=len(set(texts)),
        h_global=entropy(g) if any(x is not None for x in g) else float("nan"),
        h_global_given_text=conditional_entropy(g, texts) if any(x is not None for x in g) else float("nan"),
        h_detail=float(np.mean(h_d)) if h_d else float("nan"),
        h_detail_given_text=float(np.mean(h_dt)) if h_dt else float("nan"),
        global_per_label={k: len(v - {None}) for k, v in sorted(by_label_g.items())},
        detail_per_label={k: len(v) for k, v in sorted(by_label_d.items())},
        reference=reference_name)
    if reference is not None and rs:
        ref_g, ref_d = reference
        with_g = [r for r in rs if r.global_index is not None]
        m.global_coverage = (sum(r.global_index in ref_g for r in with_g) / len(with_g)) if with_g else None
        with_d = [r for r in rs if r.detail_indices]
        m.detail_coverage = (sum(set(r.detail_indices) <= ref_d for r in with_d) / len(with_d)) if with_d else None
    return m


def training_reference(path: str | Path) -> tuple[set[int], set[int]]:
    """The global and detail codes of a training retrieval cache (``global_index``, ``detail_index``)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            g = set(int(x) for x in np.asarray(z["global_index"]).reshape(-1)) if "global_index" in z else set()
            d = set(int(x) for x in np.asarray(z["detail_index"]).reshape(-1)) if "detail_index" in z else set()
    except (OSError, ValueError, KeyError, EOFError) as exc:
        raise LexibenchError(f"--training-codes {path}: not a retrieval cache ({type(exc).__name__})") from None
    if not g and not d:
        raise LexibenchError(f"--training-codes {path}: holds neither global_index nor detail_index")
    return g, d


def measure_runs(records: Iterable[dict[str, Any]], training_codes: str | Path | None = None) -> list[CodeMeasures]:
    """Measures per (arm, split) of the records' retrievals; coverage against the training
    cache when given, else against each arm's own seen-split retrievals (for its unseen split)."""
    rs = retrievals(records)
    if not rs:
        raise LexibenchError("these runs log no code retrievals (LexiconVLA arms record them in info.codes)")
    groups: dict[tuple[str, str], list[Retrieval]] = defaultdict(list)
    for r in rs:
        groups[(r.arm, r.split)].append(r)
    ref_train = training_reference(training_codes) if training_codes else None
    out = []
    for (arm, split), group in sorted(groups.items()):
        if ref_train is not None:
            ref, name = ref_train, "training codes"
        elif split != "seen" and (arm, "seen") in groups:
            seen = groups[(arm, "seen")]
            ref = ({r.global_index for r in seen if r.global_index is not None},
                   {d for r in seen for d in r.detail_indices})
            name = "seen-task retrievals"
        else:
            ref, name = None, ""
        out.append(measure(group, ref, name))
    return out


def render(measures: Sequence[CodeMeasures]) -> str:
    """A table of the measures, and the distinct codes per atomic-action label."""
    from tabulate import tabulate

    def f(x: float | None, pct: bool = False) -> str:
        if x is None or x != x:
            return "-"
        return f"{100 * x:.1f}%" if pct else f"{x:.2f}"

    rows = [[m.arm, m.split, m.retrievals, m.texts, f(m.h_global), f(m.h_global_given_text), f(m.h_detail),
             f(m.h_detail_given_text),
             f(float(np.mean(list(m.global_per_label.values()))) if m.global_per_label else None),
             f(m.global_coverage, True), f(m.detail_coverage, True), m.reference or "-"] for m in measures]
    head = ["arm", "split", "retrievals", "texts", "H(G)", "H(G|text)", "H(D)", "H(D|text)", "global/label",
            "global in ref", "detail in ref", "reference"]
    out = [tabulate(rows, head, tablefmt="simple")]
    for m in measures:
        per = ", ".join(f"{k} {v}/{m.detail_per_label.get(k, 0)}" for k, v in m.global_per_label.items())
        out.append(f"{m.arm} [{m.split}] distinct global/detail codes per label: {per}")
    return "\n".join(out)


def _command():
    import json
    from dataclasses import asdict

    import click

    @click.command("codes")
    @click.argument("runs", nargs=-1, required=True, type=click.Path(exists=True, file_okay=False))
    @click.option("--training-codes", type=click.Path(exists=True, dir_okay=False),
                  help="The policy's training retrieval cache (retrieved-*.npz) to measure coverage against "
                       "(default: each arm's seen-task retrievals).")
    @click.option("--json", "as_json", is_flag=True, help="Print JSON instead of the table.")
    def analyze_codes_cmd(runs, training_codes, as_json):
        """What the retrieved codes carry: entropy given the subtask text, codes per atomic action, coverage."""
        from lexibench.store import iter_runs

        records = [r for _, _, recs in iter_runs(list(runs)) for r in recs]
        measures = measure_runs(records, training_codes)
        if as_json:
            click.echo(json.dumps([asdict(m) for m in measures], indent=2, default=str))
        else:
            click.echo(render(measures))

    return analyze_codes_cmd


def attach(cli) -> None:
    """Add ``analyze codes`` to the shared ``analyze`` group."""
    from lexibench.cli import ensure_group

    group = ensure_group(cli, "analyze", "Analyze trained lexicon components (codebook, ...).")
    if "codes" not in group.commands:
        group.add_command(_command())

"""Statistics and tables, exactly as the paper's protocol computes them.

- Per task and seed: success rate in percent over that seed's episodes.
- Per task: mean and sample standard deviation (ddof = 1) of the seed rates.
- Groups (Unseen, Seen, Overall): the mean averages the per-task means with equal weight;
  the std is taken across the seed-level group averages (for each seed, the mean over
  the group's tasks of that seed's rates).
- Two arms on the same plan: the gain in percentage points, McNemar's exact test on the
  paired episodes, and a paired bootstrap 95% interval of the gain (episodes resampled
  within each task, tasks weighted equally as in the group mean).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
import pandas as pd
from scipy.stats import binomtest

from . import atomic
from .errors import LexibenchError
from .store import INFRASTRUCTURE_REASONS, check_evaluation_manifest, iter_runs

GROUPS = ("unseen", "seen", "overall")
GROUP_TITLES = {"unseen": "Unseen", "seen": "Seen", "overall": "Overall"}
BOOTSTRAP_SAMPLES = 2000


@dataclass
class Method:
    """One column/row of the tables: an arm of a run."""

    label: str
    arm: str
    run: str
    backbone: str | None
    wrapped: bool  # a wrapper plugin wraps its backbone (a LexiconVLA arm)
    planned: int


@dataclass
class Results:
    """Records of one or more runs, ready for statistics."""

    records: pd.DataFrame  # one row per episode: method, task, split, seed, episode, env_seed, success
    methods: list[Method]
    manifests: dict[str, dict[str, Any]]
    #: per run id, how many records fell outside the run's plan (ignored by every statistic)
    outside_plan: dict[str, int] = field(default_factory=dict)
    #: per run id, episodes lost to the infrastructure (``worker_crashed``): no result, left out
    lost: dict[str, int] = field(default_factory=dict)

    def warnings(self) -> list[str]:
        """One line per run that held records outside its plan or episodes lost to worker crashes."""
        return [f"warning: run {run} holds {n} record(s) outside its plan (arm, task, seed or episode it did "
                f"not plan); they are left out of every table" for run, n in self.outside_plan.items() if n] + [
                f"warning: run {run} has {n} episode(s) lost to worker crashes (worker_crashed), left out of every "
                f"table; rerun it with --resume to run them" for run, n in self.lost.items() if n]

    def method(self, label: str) -> Method:
        for m in self.methods:
            if m.label == label:
                return m
        raise LexibenchError(f"unknown method {label!r} (have: {', '.join(m.label for m in self.methods)})")


_COLUMNS = ["method", "task", "split", "seed", "episode", "env_seed", "success", "reason"]


def _wrapped(arm: dict[str, Any]) -> bool:
    """Whether a manifest's arm is wrapped (manifests written before arms dropped their
    ``lexicon`` flag say so with it, too)."""
    return bool(arm.get("wrapper") or arm.get("lexicon"))


def load_results(run_dirs: Iterable[str]) -> Results:
    """Load run directories; arms with the same name in two runs get the run id appended."""
    rows: list[dict[str, Any]] = []
    methods: list[Method] = []
    manifests: dict[str, dict[str, Any]] = {}
    runs = list(iter_runs(list(run_dirs)))
    arm_counts: dict[str, int] = {}
    for path, manifest, _ in runs:
        for arm in check_evaluation_manifest(path, manifest)["arms"]:
            arm_counts[arm["name"]] = arm_counts.get(arm["name"], 0) + 1
    outside: dict[str, int] = {}
    lost: dict[str, int] = {}
    for path, manifest, records in runs:
        run_id = manifest.get("run_id", path.name)
        manifests[run_id] = manifest
        cfg = check_evaluation_manifest(path, manifest)
        tasks = [t["name"] for t in cfg["suite"]["tasks"] if cfg.get("tasks") is None or t["name"] in cfg["tasks"]]
        task_pos = {t: i for i, t in enumerate(tasks)}
        seed_pos = {int(s): i for i, s in enumerate(cfg["seeds"])}
        n_keys = len(cfg["seeds"]) * cfg["episodes"] * len(tasks)
        labels, arm_pos = {}, {}
        for arm in cfg["arms"]:
            label = arm["name"] if arm_counts[arm["name"]] == 1 else f"{arm['name']} [{run_id}]"
            labels[arm["name"]] = label
            arm_pos[arm["name"]] = len(methods)
            methods.append(Method(label, arm["name"], run_id, arm.get("backbone"), _wrapped(arm), n_keys))
        kept = []
        for r in records:
            seed, episode = int(r["seed"]), int(r["episode"])
            if (r["arm"] not in arm_pos or r["task"] not in task_pos or seed not in seed_pos
                    or not 0 <= episode < int(cfg["episodes"])):
                outside[run_id] = outside.get(run_id, 0) + 1
                continue
            kept.append(((arm_pos[r["arm"]], task_pos[r["task"]], seed_pos[seed], episode), r))
        for _, r in sorted(kept, key=lambda kr: kr[0]):  # plan order, whatever order episodes finished in
            if r.get("reason") in INFRASTRUCTURE_REASONS:  # no result: not a failure of the policy
                lost[run_id] = lost.get(run_id, 0) + 1
                continue
            rows.append({
                "method": labels[r["arm"]], "task": r["task"], "split": r["split"],
                "seed": int(r["seed"]), "episode": int(r["episode"]), "env_seed": r.get("env_seed"),
                "success": bool(r["success"]), "reason": r.get("reason"),
            })
    df = pd.DataFrame(rows, columns=_COLUMNS)
    return Results(df, methods, manifests, outside, lost)


def seed_rates(df: pd.DataFrame) -> pd.DataFrame:
    """Success rate (%) per method, task and seed."""
    g = df.groupby(["method", "task", "split", "seed"], sort=False)["success"]
    out = g.agg(["mean", "size"]).reset_index()
    out["rate"] = out.pop("mean") * 100.0
    return out.rename(columns={"size": "n_episodes"})


def _std(values: np.ndarray) -> float:
    return float(np.std(values, ddof=1)) if len(values) > 1 else float("nan")


def per_task(df: pd.DataFrame) -> pd.DataFrame:
    """Per method and task: mean and sample std (ddof=1) of the seed rates, seeds and episodes."""
    sr = seed_rates(df)
    rows = []
    for (method, task, split), g in sr.groupby(["method", "task", "split"], sort=False):
        rates = g["rate"].to_numpy()
        rows.append({"method": method, "task": task, "split": split, "mean": float(rates.mean()),
                     "std": _std(rates), "n_seeds": len(rates), "n_episodes": int(g["n_episodes"].sum())})
    return pd.DataFrame(rows, columns=["method", "task", "split", "mean", "std", "n_seeds", "n_episodes"])


def group_summary(df: pd.DataFrame) -> pd.DataFrame:
    """Per method and group: equal-weight mean of per-task means; std across seed-level group averages."""
    sr = seed_rates(df)
    pt = per_task(df)
    rows = []
    for method in pt["method"].unique():
        for group in GROUPS:
            sel = pt[(pt.method == method) & ((pt.split == group) | (group == "overall"))]
            if sel.empty:
                continue
            s = sr[(sr.method == method) & ((sr.split == group) | (group == "overall"))]
            seed_avgs = s.groupby("seed")["rate"].mean().to_numpy()
            rows.append({"method": method, "group": group, "mean": float(sel["mean"].mean()),
                         "std": _std(seed_avgs), "n_tasks": len(sel), "n_seeds": len(seed_avgs)})
    return pd.DataFrame(rows, columns=["method", "group", "mean", "std", "n_tasks", "n_seeds"])


def paired_comparison(df: pd.DataFrame, base: str, other: str, rng_seed: int = 0) -> pd.DataFrame:
    """``other`` against ``base`` on the episodes both evaluated with the same env seed.

    Columns: group, gain (pp), n_pairs, b (base failed, other succeeded), c (the reverse),
    mcnemar_p (exact, two-sided), ci_low, ci_high (paired bootstrap 95%, pp).
    """
    keys = ["task", "split", "seed", "episode"]
    a = df[df.method == base][keys + ["env_seed", "success"]]
    b = df[df.method == other][keys + ["env_seed", "success"]]
    m = a.merge(b, on=keys, suffixes=("_a", "_b"))
    m = m[m.env_seed_a == m.env_seed_b]
    rng = np.random.default_rng(rng_seed)
    rows = []
    for group in GROUPS:
        sel = m if group == "overall" else m[m.split == group]
        if sel.empty:
            continue
        n01 = int((~sel.success_a & sel.success_b).sum())
        n10 = int((sel.success_a & ~sel.success_b).sum())
        p = binomtest(min(n01, n10), n01 + n10, 0.5).pvalue if n01 + n10 else 1.0
        diffs = [(g.success_b.astype(float) - g.success_a.astype(float)).to_numpy() for _, g in sel.groupby("task")]
        gain = 100.0 * float(np.mean([d.mean() for d in diffs]))
        boot = np.zeros(BOOTSTRAP_SAMPLES)
        for d in diffs:
            idx = rng.integers(0, len(d), size=(BOOTSTRAP_SAMPLES, len(d)))
            boot += d[idx].mean(axis=1)
        boot *= 100.0 / len(diffs)
        lo, hi = np.percentile(boot, [2.5, 97.5])
        rows.append({"base": base, "method": other, "group": group, "gain": gain, "n_pairs": len(sel),
                     "b": n01, "c": n10, "mcnemar_p": float(p), "ci_low": float(lo), "ci_high": float(hi)})
    return pd.DataFrame(rows, columns=["base", "method", "group", "gain", "n_pairs", "b", "c",
                                       "mcnemar_p", "ci_low", "ci_high"])


def default_pairs(results: Results, baseline: str | None = None) -> list[tuple[str, str]]:
    """Which methods to compare: everything against ``baseline`` if given, else each
    wrapped (LexiconVLA) arm against the arm of the same backbone without it, from the same run when that
    run has one (runs over other tasks share no episodes with it)."""
    labels = [m.label for m in results.methods]
    if baseline is not None:
        results.method(baseline)
        return [(baseline, m) for m in labels if m != baseline]
    pairs = []
    for m in results.methods:
        if not m.wrapped:
            continue
        bases = [o for o in results.methods if not o.wrapped and o.backbone == m.backbone]
        bases.sort(key=lambda o: o.run != m.run)  # stable: the same run's base first
        if bases:
            pairs.append((bases[0].label, m.label))
    return pairs


def comparisons(results: Results, pairs: list[tuple[str, str]]) -> pd.DataFrame:
    """Paired comparisons of every pair, concatenated."""
    frames = [paired_comparison(results.records, a, b) for a, b in pairs]
    frames = [f for f in frames if not f.empty]
    if not frames:
        return pd.DataFrame(columns=["base", "method", "group", "gain", "n_pairs", "b", "c",
                                     "mcnemar_p", "ci_low", "ci_high"])
    return pd.concat(frames, ignore_index=True)


# ----------------------------------------------------------------------------- formatting

def fmt_ms(mean: float, std: float, digits: int = 2) -> str:
    """"34.17 ± 2.02" (the std left out when undefined, e.g. a single seed)."""
    if mean is None or (isinstance(mean, float) and math.isnan(mean)):
        return "-"
    if std is None or (isinstance(std, float) and math.isnan(std)):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} ± {std:.{digits}f}"


def _fmt_gain(row: dict[str, Any]) -> str:
    return (f"{row['gain']:+.2f} [{row['ci_low']:+.2f}, {row['ci_high']:+.2f}] "
            f"p={row['mcnemar_p']:.3g}")


@dataclass
class Tables:
    """Every table of a set of runs, as data."""

    results: Results
    groups: pd.DataFrame
    per_task: pd.DataFrame
    comparisons: pd.DataFrame

    def group_order(self) -> list[str]:
        return [g for g in GROUPS if g in set(self.groups["group"])]

    def group_titles(self) -> dict[str, str]:
        """Column title per group: "Seen (18)" when every method covers the same number of tasks
        there, else the bare title (the cells then carry their own task counts)."""
        counts = self.groups.groupby("group")["n_tasks"].agg(lambda n: sorted(set(n))).to_dict()
        return {g: f"{GROUP_TITLES[g]} ({counts[g][0]})" if len(counts[g]) == 1 else GROUP_TITLES[g]
                for g in self.group_order()}

    def main_rows(self) -> tuple[list[str], list[list[str]]]:
        """Header and rows of the main table (method x Unseen/Seen/Overall) with gain rows."""
        order = self.group_order()
        titles = self.group_titles()
        header = ["Method"] + [titles[g] for g in order] + ["episodes"]
        rows = []
        done = self.results.records.groupby("method").size().to_dict()
        for m in self.results.methods:
            g = self.groups[self.groups.method == m.label].set_index("group")
            if g.empty:
                continue

            def cell(k: str) -> str:
                if k not in g.index:
                    return "-"
                text = fmt_ms(g.loc[k, "mean"], g.loc[k, "std"])
                n = int(g.loc[k, "n_tasks"])
                return text if titles[k] != GROUP_TITLES[k] else f"{text} ({n} task{'s' * (n != 1)})"

            rows.append([m.label] + [cell(k) for k in order] + [f"{done.get(m.label, 0)}/{m.planned}"])
            for _, c in self.comparisons[self.comparisons.method == m.label].groupby("base", sort=False):
                c = c.set_index("group")
                rows.append([f"  gain vs {c['base'].iloc[0]}"] +
                            [_fmt_gain(c.loc[k].to_dict()) if k in c.index else "-" for k in order] + [""])
        return header, rows

    def per_task_rows(self, split: str) -> tuple[list[str], list[list[str]]]:
        """Header and rows (one per task, one column per method, then Avg.) for one split."""
        pt = self.per_task[self.per_task.split == split]
        methods = [m.label for m in self.results.methods if m.label in set(pt.method)]
        tasks = list(dict.fromkeys(pt.task))
        header = ["Task"] + methods
        rows = []
        for t in tasks:
            row = [t]
            for m in methods:
                r = pt[(pt.task == t) & (pt.method == m)]
                row.append(fmt_ms(r["mean"].iloc[0], r["std"].iloc[0], 1) if not r.empty else "-")
            rows.append(row)
        avg = ["Avg."]
        for m in methods:
            g = self.groups[(self.groups.method == m) & (self.groups.group == split)]
            avg.append(fmt_ms(g["mean"].iloc[0], g["std"].iloc[0], 1) if not g.empty else "-")
        rows.append(avg)
        return header, rows

    def splits(self) -> list[str]:
        return [s for s in ("unseen", "seen") if s in set(self.per_task["split"])]


def build_tables(run_dirs: Iterable[str], baseline: str | None = None) -> Tables:
    """Load runs and compute every statistic."""
    results = load_results(run_dirs)
    if results.records.empty:
        raise LexibenchError("the given runs hold no finished episodes yet")
    return Tables(results, group_summary(results.records), per_task(results.records),
                  comparisons(results, default_pairs(results, baseline)))


def render_text(tables: Tables, fmt: str = "simple") -> str:
    """The main table, the paired comparisons and the per-task tables as text (tabulate)."""
    from tabulate import tabulate

    out = []
    header, rows = tables.main_rows()
    out.append("Success rate (%), mean ± std over seeds; gains in points with paired-bootstrap 95% CI "
               "and McNemar p")
    out.append(tabulate(rows, header, tablefmt=fmt, disable_numparse=True))
    for split in tables.splits():
        h, r = tables.per_task_rows(split)
        out.append(f"\nPer-task success rate (%), {split} tasks")
        out.append(tabulate(r, h, tablefmt=fmt, disable_numparse=True))
    return "\n".join(out) + "\n"


def _tex_escape(s: str) -> str:
    for a, b in (("\\", r"\textbackslash{}"), ("&", r"\&"), ("%", r"\%"), ("_", r"\_"), ("#", r"\#"),
                 ("$", r"\$"), ("{", r"\{"), ("}", r"\}")):
        s = s.replace(a, b)
    return s


def _tex_cell(mean: float, std: float, bold: bool, digits: int) -> str:
    if mean is None or math.isnan(mean):
        return "--"
    m = f"{mean:.{digits}f}"
    m = rf"\mathbf{{{m}}}" if bold else m
    if std is None or math.isnan(std):
        return f"${m}$"
    return f"${m}_{{\\pm{std:.{digits}f}}}$"


def _best(values: list[float]) -> float:
    finite = [v for v in values if v is not None and not math.isnan(v)]
    return max(finite) if finite else float("nan")


def render_latex(tables: Tables) -> str:
    """Booktabs tables as in the paper: mean with std as subscript, best per column in bold."""
    out = []
    order = tables.group_order()
    methods = [m.label for m in tables.results.methods]
    cells = {(r.method, r.group): (r.mean, r.std) for r in tables.groups.itertuples()}
    best = {g: _best([cells.get((m, g), (float("nan"),))[0] for m in methods]) for g in order}
    out.append(r"\begin{tabular}{l" + "c" * len(order) + "}")
    out.append(r"\toprule")
    titles = tables.group_titles()
    out.append(r"\textbf{Method} & " + " & ".join(rf"\textbf{{{titles[g]}}}" for g in order) + r" \\")
    out.append(r"\midrule")
    for m in methods:
        row = [_tex_escape(m)]
        for g in order:
            mean, std = cells.get((m, g), (float("nan"), float("nan")))
            row.append(_tex_cell(mean, std, not math.isnan(mean) and mean == best[g], 2))
        out.append(" & ".join(row) + r" \\")
        for _, c in tables.comparisons[tables.comparisons.method == m].groupby("base", sort=False):
            c = c.set_index("group")
            out.append(rf"\quad gain vs {_tex_escape(c['base'].iloc[0])} & " + " & ".join(
                f"${c.loc[g, 'gain']:+.2f}$" if g in c.index else "--" for g in order) + r" \\")
    out.append(r"\bottomrule")
    out.append(r"\end{tabular}")
    for split in tables.splits():
        pt = tables.per_task[tables.per_task.split == split]
        tasks = list(dict.fromkeys(pt.task))
        pcell = {(r.method, r.task): (r.mean, r.std) for r in pt.itertuples()}
        ms = [m for m in methods if m in set(pt.method)]
        out.append("")
        out.append(r"\begin{tabular}{lc|" + "c" * len(tasks) + "}")
        out.append(r"\toprule")
        out.append(r"\textbf{Method} & \textbf{Avg.} & " + " & ".join(
            rf"\textbf{{{_tex_escape(t)}}}" for t in tasks) + r" \\")
        out.append(r"\midrule")
        best_avg = _best([cells.get((m, split), (float("nan"),))[0] for m in ms])
        best_t = {t: _best([pcell.get((m, t), (float("nan"),))[0] for m in ms]) for t in tasks}
        for m in ms:
            am, asd = cells.get((m, split), (float("nan"), float("nan")))
            row = [_tex_escape(m), _tex_cell(am, asd, am == best_avg, 1)]
            for t in tasks:
                mean, std = pcell.get((m, t), (float("nan"), float("nan")))
                row.append(_tex_cell(mean, std, not math.isnan(mean) and mean == best_t[t], 1))
            out.append(" & ".join(row) + r" \\")
        out.append(r"\bottomrule")
        out.append(r"\end{tabular}")
    return "\n".join(out) + "\n"


def _clean(value: Any) -> Any:
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def to_json(tables: Tables) -> dict[str, Any]:
    """Every table as JSON-ready data, with each run's provenance."""
    def frame(df: pd.DataFrame) -> list[dict[str, Any]]:
        return [{k: _clean(v) for k, v in row.items()} for row in df.to_dict(orient="records")]

    runs = {
        rid: {k: man.get(k) for k in ("run_id", "config_digest", "started_at", "finished_at", "status",
                                       "planned", "completed", "environment", "plugins")}
        for rid, man in tables.results.manifests.items()
    }
    return {"runs": runs, "methods": [m.__dict__ for m in tables.results.methods],
            "groups": frame(tables.groups), "per_task": frame(tables.per_task),
            "comparisons": frame(tables.comparisons)}


def export(tables: Tables, fmt: str) -> str:
    """The tables in ``markdown``, ``latex``, ``csv`` (per-task results) or ``json``."""
    if fmt == "markdown":
        return render_text(tables, "github")
    if fmt == "latex":
        return render_latex(tables)
    if fmt == "csv":
        cols = ["method", "task", "split", "mean", "std", "n_seeds", "n_episodes"]
        return tables.per_task[cols].to_csv(index=False, float_format="%.4f")
    if fmt == "json":
        return json.dumps(to_json(tables), indent=2, default=str) + "\n"
    raise LexibenchError(f"unknown export format {fmt!r}")


def write_output(text: str, path: str | None) -> None:
    """Write to ``path`` atomically (or to stdout): a failed export never leaves half a file."""
    import sys

    if path is None:
        sys.stdout.write(text)
        return
    p = Path(path)
    tmp = p.with_name(f".{p.name}.tmp")
    try:
        tmp.write_text(text)
        tmp.replace(p)
    except OSError as exc:
        raise LexibenchError(f"cannot write {p}: {exc.strerror or exc}") from None


def success_curve(tables: Tables, points: Sequence[tuple[float, str]], path: Path, xlabel: str, title: str,
                  log_x: bool = False) -> Path | None:
    """A PNG of success (Unseen / Seen / Overall means) against a parameter: ``points`` are
    ``(x, method)`` pairs; methods the tables lack are left out. Written only when at least
    two points remain; returns ``path`` then, else None."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = tables.groups
    have = set(groups["method"])
    points = sorted((x, m) for x, m in points if m in have)
    if len(points) < 2:
        return None
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for group in ("unseen", "seen", "overall"):
        xs, ys = [], []
        for x, m in points:
            row = groups[(groups.method == m) & (groups.group == group)]
            if not row.empty:
                xs.append(x)
                ys.append(float(row["mean"].iloc[0]))
        if xs:
            ax.plot(xs, ys, marker="o", label=group.capitalize())
    if log_x:
        ax.set_xscale("log", base=2)
    ax.set_xticks([x for x, _ in points], [f"x{x:g}" if log_x else f"{x:g}" for x, _ in points])
    ax.set_xlabel(xlabel)
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(-2, 102)
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    with atomic.atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=120)
    plt.close(fig)
    return path

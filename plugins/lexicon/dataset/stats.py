"""``lexibench dataset stats``: segments per action and per task, as tables and as a picture
in the spirit of the paper's Figure 2 (left: atomic-action categories on the inner ring and
contributing tasks on the outer ring; right: segment counts per category as bars whose
coloured blocks are the individual tasks' contributions). The paper's bottom-right example
segment is what ``lexibench dataset show ID`` writes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from lexibench import atomic

from . import store


def counts(root: str | Path) -> dict[str, Any]:
    """Per-action, per-task and per-(action, task) segment counts of a built dataset."""
    from lexibench_plugins.maniskill.atomic_actions import ATOMIC_ACTIONS

    root = store.check_dataset_dir(root)
    manifest = store.read_manifest(root)
    df = store.read_index(root)
    per_action = {a: int((df["action"] == a).sum()) for a in ATOMIC_ACTIONS}
    per_task = {t: int(n) for t, n in df.groupby("task").size().sort_values(ascending=False).items()}
    pairs = {(a, t): int(n) for (a, t), n in df.groupby(["action", "task"]).size().items()}
    splits = {s: int(n) for s, n in df.groupby("split").size().items()}
    task_actions = {t: sorted(set(g["action"])) for t, g in df.groupby("task")}
    return {"samples": int(len(df)), "per_action": per_action, "per_task": per_task, "pairs": pairs,
            "splits": splits, "task_actions": task_actions, "missing": [a for a, n in per_action.items() if n == 0],
            "manifest": manifest}


def render_tables(c: dict[str, Any]) -> str:
    """The two count tables (plain text via tabulate) and the summary lines."""
    from tabulate import tabulate

    n = c["samples"] or 1
    act_rows = [[a, v, f"{100 * v / n:.1f}%", len({t for (aa, t) in c["pairs"] if aa == a})]
                for a, v in sorted(c["per_action"].items(), key=lambda kv: -kv[1])]
    m = c["manifest"]
    seg = m.get("segmentation", {}).get("overall", {})
    per_seg = m.get("segmentation", {}).get("per_task", {})

    def cell(t: str, key: str, pct: bool) -> str:
        v = per_seg.get(t, {}).get(key)
        return "-" if v is None else (f"{100 * v:.0f}%" if pct else f"{v:.3f}")

    task_rows = [[t, v, per_seg.get(t, {}).get("demos", "-"), cell(t, "count_rules", True),
                  cell(t, "count_prior", True), cell(t, "f1", False), ", ".join(c["task_actions"][t])]
                 for t, v in c["per_task"].items()]
    lines = [
        tabulate(act_rows, headers=["action", "segments", "share", "tasks"]),
        "",
        tabulate(task_rows, headers=["task", "segments", "demos", "count (rules)", "count (prior)", "F1 +-3",
                                     "actions"], disable_numparse=True),
        "",
        f"{c['samples']} segments from {len(c['per_task'])} tasks, "
        f"{sum(1 for v in c['per_action'].values() if v)} of {len(c['per_action'])} action types "
        f"(splits: {', '.join(f'{k} {v}' for k, v in sorted(c['splits'].items()))})",
        "missing action types: " + (", ".join(c["missing"]) if c["missing"] else "none"),
    ]
    if seg:
        def pct(v):
            return "-" if v is None else f"{100 * v:.1f}%"

        f1 = "-" if seg.get("f1") is None else f"{seg['f1']:.3f}"

        lines.append(f"segmentation vs expert ground truth over {seg.get('demos')} demos: phase-count agreement "
                     f"{pct(seg.get('count_rules'))} (rules), {pct(seg.get('count_prior'))} (after the prior's "
                     f"retries); boundary F1 (+-3 frames) {f1}; "
                     f"{m.get('counts', {}).get('mismatched_demos', 0)} demos left out (mismatches.yaml)")
    return "\n".join(lines)


def plot(c: dict[str, Any], path: str | Path) -> Path:
    """The Figure-2-like picture as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    path = Path(path)
    actions = [a for a, v in sorted(c["per_action"].items(), key=lambda kv: -kv[1]) if v > 0]
    tasks = sorted(c["per_task"])
    cmap = plt.get_cmap("tab20")
    act_color = {a: cmap(i % 20) for i, a in enumerate(actions)}
    task_cmap = plt.get_cmap("nipy_spectral")
    task_color = {t: task_cmap(0.05 + 0.9 * i / max(1, len(tasks) - 1)) for i, t in enumerate(tasks)}

    fig = plt.figure(figsize=(16, 8))
    ax0 = fig.add_axes([0.0, 0.05, 0.46, 0.9])
    inner = [c["per_action"][a] for a in actions]
    outer_vals, outer_cols, outer_labels = [], [], []
    for a in actions:
        for t in tasks:
            v = c["pairs"].get((a, t), 0)
            if v:
                outer_vals.append(v)
                outer_cols.append(task_color[t])
                outer_labels.append(t)
    total = max(1, sum(inner))
    ax0.pie(outer_vals, radius=1.0, colors=outer_cols, startangle=90, counterclock=False,
            wedgeprops=dict(width=0.3, edgecolor="white", linewidth=0.3))
    ax0.pie(inner, radius=0.7, colors=[act_color[a] for a in actions], startangle=90, counterclock=False,
            labels=[a if v / total > 0.015 else "" for a, v in zip(actions, inner)], labeldistance=0.6,
            textprops=dict(fontsize=7), wedgeprops=dict(width=0.35, edgecolor="white", linewidth=0.8))
    ax0.set_title(f"AtomAction: {c['samples']} segments, {len(tasks)} tasks, {len(actions)} action types\n"
                  "inner ring: atomic actions; outer ring: contributing tasks", fontsize=10)
    ax0.set_aspect("equal")

    ax1 = fig.add_axes([0.55, 0.08, 0.43, 0.84])
    y = np.arange(len(actions))[::-1]
    for yi, a in zip(y, actions):
        left = 0
        for t in tasks:
            v = c["pairs"].get((a, t), 0)
            if v:
                ax1.barh(yi, v, left=left, color=task_color[t], edgecolor="white", linewidth=0.3)
                left += v
        ax1.text(left + total * 0.005, yi, str(left), va="center", fontsize=7)
    ax1.set_yticks(y)
    ax1.set_yticklabels(actions, fontsize=8)
    ax1.set_xlabel("segments (coloured blocks: individual tasks, same colours as the outer ring)")
    ax1.set_title("segment counts per atomic-action category", fontsize=10)
    for side in ("top", "right"):
        ax1.spines[side].set_visible(False)
    from matplotlib.patches import Patch

    ax1.legend(handles=[Patch(color=task_color[t], label=f"{t} ({c['per_task'][t]})") for t in tasks],
               loc="lower right", fontsize=6, ncol=2 if len(tasks) > 12 else 1, frameon=False, title="tasks",
               title_fontsize=7)
    with atomic.atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return path


# -- one sample ----------------------------------------------------------------------
def show_sample(root: str | Path, sample_id: str, img_dir: str | Path | None = None) -> tuple[str, list[str]]:
    """A sample as text (metadata, descriptions, trajectory summary) and its start/end images
    written as PNGs (``<camera>_<start|end>_rgb.png``, plus depth and segmentation renderings)."""
    import numpy as np
    from PIL import Image

    from lexibench.errors import LexibenchError

    root = store.check_dataset_dir(root)
    df = store.read_index(root)
    hit = df[df["id"] == sample_id]
    if len(hit) == 0:
        raise LexibenchError(f"unknown sample id {sample_id!r} in {root} (ids look like "
                             f"{df['id'].iloc[0] if len(df) else 'task/v0/e0/p0'})")
    row = hit.iloc[0].to_dict()
    reader = store.ShardReader(root)
    try:
        g = reader.group(row["shard"], row["group"])
        state = store.read_state(g)
        views = {cam: {k: g["obs"][cam][k][()] for k in ("rgb", "depth", "segmentation") if k in g["obs"][cam]}
                 for cam in g["obs"]}
    finally:
        reader.close()
    pos = state["tcp_position"]
    grip = state["gripper_closed"].reshape(-1)
    force = np.linalg.norm(state["gripper_contact_forces"].reshape(len(pos), 2, 3), axis=-1).max(axis=1)
    speed = np.linalg.norm(state["joint_velocities"], axis=1)
    meta = [("id", row["id"]), ("action", f"{row['action']} (label {row['label_index']})"),
            ("task", f"{row['task']} ({row['sim_task']}, split {row['split']})"),
            ("variation", row["variation"]), ("instruction", row["instruction"]),
            ("phase", f"{row['phase'] + 1} of {row['num_phases']} (previous: {row['prev_label'] or '-'}, "
                      f"next: {row['next_label'] or '-'})"),
            ("object", row["object"] or "-"), ("env seed / episode", f"{row['env_seed']} / {row['episode']}"),
            ("frames", f"{row['start_frame']}..{row['end_frame']} ({row['length']} steps)"),
            ("start / end view", f"observation {row['start_obs']} (offset {row['start_offset']:+d} frames) / "
                                 f"observation {row['end_obs']} (offset {row['end_offset']:+d} frames)"),
            ("segment source", row["segment_source"]), ("descriptions from", row["description_source"])]
    lines = [f"{k:>20}: {v}" for k, v in meta]
    lines.append("")
    lines.append("descriptions:")
    for c in store.description_columns(df):
        lines.append(f"  {c[len('desc_'):]:>15}: {row[c]}")
    lines.append("")
    lines.append("trajectory:")
    lines.append(f"  tcp position start {np.round(pos[0], 3).tolist()} -> end {np.round(pos[-1], 3).tolist()} "
                 f"(displacement {np.linalg.norm(pos[-1] - pos[0]):.3f} m, path "
                 f"{np.linalg.norm(np.diff(pos, axis=0), axis=1).sum():.3f} m)")
    lines.append(f"  gripper closed: start {int(grip[0])}, end {int(grip[-1])}, changes "
                 f"{int(np.abs(np.diff(grip)).sum())}; max finger contact force {force.max():.2f} N; "
                 f"max joint speed {speed.max():.3f} rad/s")
    lines.append("  fields: " + ", ".join(f"{k} {tuple(v.shape)}" for k, v in state.items()))
    out = Path(img_dir) if img_dir else root / "show" / sample_id.replace("/", "_")
    out.mkdir(parents=True, exist_ok=True)
    written: list[str] = []
    for cam, kinds in sorted(views.items()):
        for which, tag in ((0, "start"), (1, "end")):
            if "rgb" in kinds:
                p = out / f"{cam}_{tag}_rgb.png"
                Image.fromarray(np.asarray(kinds["rgb"][which], dtype=np.uint8)).save(p)
                written.append(str(p))
            if "depth" in kinds:
                d = np.asarray(kinds["depth"][which], dtype=np.float64)
                valid = np.isfinite(d) & (d > 0)
                lo, hi = (d[valid].min(), d[valid].max()) if valid.any() else (0.0, 1.0)
                img = np.where(valid, (d - lo) / max(hi - lo, 1e-9), 1.0)
                p = out / f"{cam}_{tag}_depth.png"
                Image.fromarray((255 * (1 - img)).astype(np.uint8)).save(p)
                written.append(str(p))
            if "segmentation" in kinds:
                s = np.asarray(kinds["segmentation"][which]).astype(np.int64)
                palette = (np.random.default_rng(0).integers(40, 255, size=(int(s.max()) + 1, 3))).astype(np.uint8)
                palette[0] = 0
                p = out / f"{cam}_{tag}_segmentation.png"
                Image.fromarray(palette[np.clip(s, 0, None)]).save(p)
                written.append(str(p))
    return "\n".join(lines), written

"""``lexibench dataset granularity``: fine AtomAction labels vs coarse AtomicVLA-style families
(paper, Appendix "Comparison with AtomicVLA Data").

The paper compares its 18 labels with AtomicVLA's five abstractions (Pick, Place, Open, Close,
Turn) on "32-step, seven-channel relative end-effector sequences" turned into "52-dimensional
motion descriptors", with Calinski-Harabasz, silhouette, Davies-Bouldin, the inter-/intra-class
distance ratio and the intra-class distance. AtomicVLA's data (LIBERO) is not available here,
so both labelings are put on the same AtomAction segments: the fine label of each segment vs
its coarse family (:data:`FAMILY_OF`), which measures how much of the motion structure the
finer labels explain. Restoring the original means running the same descriptors on
AtomicVLA's own LIBERO segments and labels.

Seven channels (our reading of the paper, which does not list them): the end-effector
position relative to the segment's first frame (3), its rotation relative to the first frame
as a rotation vector (3), and the binary gripper state (1), each segment resampled to 32 steps
(linear interpolation over normalized time). The 52-D descriptor (the paper does not define
it; this is ours): per channel mean, standard deviation, minimum, maximum, final value, value at
mid-segment and mean absolute step change (7 x 7 = 49), plus path length, net displacement and
net rotation angle (3). Descriptors are z-scored per dimension over the selected segments
before the metrics; the flattened 32 x 7 sequence (224-D) is reported as a second view.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from lexibench.errors import LexibenchError

#: Coarse family of each fine label. Pick = approaching, grasping, lifting and Open =
#: pulling, outward hinge rotation, lid opening, as the paper lists them; Place takes the
#: carry-and-set-down stages (transfer, place, hang, insert); Close the inverse mechanisms of
#: Open (push, revolve-in, flip-close); Turn the in-hand rotation. press, slide, pose-adjust
#: and wipe have no AtomicVLA counterpart and are left out of the comparison.
FAMILY_OF: dict[str, str] = {
    "approach": "pick", "grasp": "pick", "lift": "pick",
    "transfer": "place", "place": "place", "hang": "place", "insert": "place",
    "pull": "open", "revolve-out": "open", "flip-open": "open",
    "push": "close", "revolve-in": "close", "flip-close": "close",
    "rotate": "turn",
}
FAMILIES = ("pick", "place", "open", "close", "turn")
STEPS = 32


def _resample(a: np.ndarray, steps: int = STEPS) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if len(a) == 1:
        return np.repeat(a, steps, axis=0)
    src = np.linspace(0.0, 1.0, len(a))
    dst = np.linspace(0.0, 1.0, steps)
    return np.stack([np.interp(dst, src, a[:, j]) for j in range(a.shape[1])], axis=1)


def relative_sequence(state: Mapping[str, np.ndarray], steps: int = STEPS) -> np.ndarray:
    """(steps, 7): relative position (3), relative rotation vector (3), gripper state (1)."""
    from scipy.spatial.transform import Rotation

    pos = np.asarray(state["tcp_position"], dtype=np.float64)
    q = np.asarray(state["tcp_quaternion"], dtype=np.float64)  # wxyz
    rot = Rotation.from_quat(q[:, [1, 2, 3, 0]])  # scipy is xyzw
    rel_rot = (rot[0].inv() * rot).as_rotvec()
    grip = np.asarray(state["gripper_closed"], dtype=np.float64).reshape(len(pos), 1)
    seq = np.concatenate([pos - pos[0], rel_rot, grip], axis=1)
    return _resample(seq, steps)


def descriptor(seq: np.ndarray) -> np.ndarray:
    """The 52-D motion descriptor of a (32, 7) relative sequence (see the module docstring)."""
    diff = np.abs(np.diff(seq, axis=0)).mean(axis=0)
    per_channel = np.stack([seq.mean(0), seq.std(0), seq.min(0), seq.max(0), seq[-1], seq[len(seq) // 2], diff],
                           axis=1).reshape(-1)
    path = float(np.linalg.norm(np.diff(seq[:, :3], axis=0), axis=1).sum())
    net = float(np.linalg.norm(seq[-1, :3]))
    angle = float(np.linalg.norm(seq[-1, 3:6]))
    return np.concatenate([per_channel, [path, net, angle]])


def cluster_metrics(X: np.ndarray, labels: Sequence[str], seed: int = 0,
                    max_silhouette: int = 5000) -> dict[str, float]:
    """Calinski-Harabasz, silhouette, Davies-Bouldin, inter/intra ratio and intra-class distance.

    Intra-class distance: mean Euclidean distance of a point to its class centroid; inter-class
    distance: mean distance between distinct class centroids; ratio = inter / intra.
    """
    from sklearn.metrics import calinski_harabasz_score, davies_bouldin_score, silhouette_score

    y = np.asarray(labels)
    classes = sorted(set(y.tolist()))
    if len(classes) < 2:
        raise LexibenchError(f"need at least two classes for clustering metrics, got {classes}")
    if len(X) <= len(classes):
        raise LexibenchError(f"need more segments ({len(X)}) than classes ({len(classes)})")
    cent = np.stack([X[y == c].mean(0) for c in classes])
    intra = float(np.mean([np.linalg.norm(X[i] - cent[classes.index(y[i])]) for i in range(len(X))]))
    d = np.linalg.norm(cent[:, None] - cent[None], axis=-1)
    inter = float(d[np.triu_indices(len(classes), 1)].mean())
    sil_n = min(len(X), max_silhouette)
    return {
        "classes": len(classes), "segments": int(len(X)),
        "calinski_harabasz": float(calinski_harabasz_score(X, y)),
        "silhouette": float(silhouette_score(X, y, sample_size=sil_n if sil_n < len(X) else None, random_state=seed)),
        "davies_bouldin": float(davies_bouldin_score(X, y)),
        "inter_intra_ratio": inter / intra if intra > 0 else float("inf"),
        "intra_distance": intra, "inter_distance": inter,
    }


def compare(root: str | Path, families: Sequence[str] = FAMILIES, split: str = "all") -> dict[str, Any]:
    """Both labelings' metrics on the dataset's segments of the chosen families."""
    from . import store

    bad = sorted(set(families) - set(FAMILIES))
    if bad:
        raise LexibenchError(f"unknown family(ies) {', '.join(bad)} (of: {', '.join(FAMILIES)})")
    root = store.check_dataset_dir(root)
    df = store.read_index(root)
    if split != "all":
        from .loader import AtomActionDataset

        df = AtomActionDataset(root, split=split, images=False).index
    df = df[df["action"].map(lambda a: FAMILY_OF.get(a) in set(families))].reset_index(drop=True)
    if len(df) == 0:
        raise LexibenchError(f"no segments of families {', '.join(families)} in {root}")
    reader = store.ShardReader(root)
    seqs = []
    try:
        for r in df.itertuples():
            seqs.append(relative_sequence(store.read_state(reader.group(r.shard, r.group))))
    finally:
        reader.close()
    seqs_a = np.stack(seqs)
    desc = np.stack([descriptor(s) for s in seqs_a])
    fine = df["action"].tolist()
    coarse = [FAMILY_OF[a] for a in fine]
    out: dict[str, Any] = {"families": list(families), "segments": int(len(df)),
                           "fine_labels": sorted(set(fine)), "per_family": {}, "views": {}}
    for f in families:
        out["per_family"][f] = sorted({a for a in fine if FAMILY_OF[a] == f})
    for view, X in (("descriptor-52", desc), ("sequence-224", seqs_a.reshape(len(seqs_a), -1))):
        mu, sd = X.mean(0), X.std(0)
        Z = (X - mu) / np.where(sd > 1e-9, sd, 1.0)
        out["views"][view] = {"fine": cluster_metrics(Z, fine), "coarse": cluster_metrics(Z, coarse)}
    return out


def render(result: Mapping[str, Any]) -> str:
    """The comparison table (one block per view)."""
    from tabulate import tabulate

    keys = [("calinski_harabasz", "Calinski-Harabasz (higher better)"), ("silhouette", "silhouette (higher better)"),
            ("davies_bouldin", "Davies-Bouldin (lower better)"),
            ("inter_intra_ratio", "inter/intra ratio (higher better)"),
            ("intra_distance", "intra-class distance (lower better)"), ("classes", "classes")]
    lines = [f"{result['segments']} segments of families {', '.join(result['families'])}; "
             + "; ".join(f"{f}: {', '.join(v) or '-'}" for f, v in result["per_family"].items())]
    for view, m in result["views"].items():
        rows = [[label, _fmt(m["fine"][k]), _fmt(m["coarse"][k])] for k, label in keys]
        lines += ["", f"[{view}]", tabulate(rows, headers=["metric", "fine (AtomAction labels)",
                                                              "coarse (families)"])]
    return "\n".join(lines)


def _fmt(v: Any) -> str:
    return str(v) if isinstance(v, int) else f"{v:.4g}"

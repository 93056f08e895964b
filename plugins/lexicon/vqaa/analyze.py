"""Codebook analyses (``lexibench analyze codebook CKPT``), after the paper's Appendix "Learned codebook structure".

- codes in use per codebook and the normalized perplexity (perplexity / K) of the assignments;
- t-SNE of encoder features (dots) and codewords (crosses sized by usage), colored by clusters
  of the codeword vectors (k-means);
- a linear probe (logistic regression on the frozen code vectors) predicting the atomic-action
  label, with five-fold cross-validation grouped by task: accuracy on held-out tasks against
  the majority class of the training folds;
- trajectory reconstruction error per action type, decoding the hard codes with a few Euler steps.
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import torch

from lexibench.errors import LexibenchError

from .api import FrozenLexicon
from .losses import POS, ROT
from .nsvq import perplexity_from_counts
from .synthetic import collate_segments


def _collect(lex: FrozenLexicon, dataset, batch_size: int, euler_steps: int | None, seed: int) -> dict[str, Any]:
    cols: dict[str, list] = defaultdict(list)
    gen = torch.Generator().manual_seed(seed)
    for start in range(0, len(dataset), batch_size):
        batch = collate_segments([dataset[i] for i in range(start, min(len(dataset), start + batch_size))])
        x, mask = batch["x"], batch["mask"]
        gi, di, gc, dc = lex.encode(batch)
        feats = lex.features(batch)
        rec = lex.model.decode(gc, dc, mask, steps=euler_steps, generator=gen)
        m = mask.float()
        err = (rec["ee"] - x[..., :9]).pow(2)
        n = m.sum(1)
        cols["pos_mse"].append(((err[..., POS].mean(-1) * m).sum(1) / n).numpy())
        cols["rot_mse"].append(((err[..., ROT].mean(-1) * m).sum(1) / n).numpy())
        grip_ok = ((rec["gripper"] > 0.5) == (x[..., 38] > 0.5)).float()
        cols["grip_acc"].append(((grip_ok * m).sum(1) / n).numpy())
        for key, val in (("global_idx", gi), ("detail_idx", di), ("global_code", gc), ("detail_code", dc),
                         ("global_feat", feats["global"]), ("detail_feat", feats["detail"])):
            if val is not None:
                cols[key].append(val.numpy())
        if "label" in batch:
            cols["label"].append(batch["label"].numpy())
        cols["task"].extend(batch.get("task", ["?"] * x.shape[0]))
    out = {k: (np.concatenate(v) if k != "task" else np.asarray(v)) for k, v in cols.items()}
    return out


def _usage(idx: np.ndarray, K: int) -> dict[str, Any]:
    counts = np.bincount(idx.reshape(-1), minlength=K)
    ppl = float(perplexity_from_counts(torch.from_numpy(counts)))
    return {"size": K, "in_use": int((counts > 0).sum()), "perplexity": round(ppl, 3),
            "normalized_perplexity": round(ppl / K, 3), "counts": counts.tolist()}


def linear_probe(X: np.ndarray, y: np.ndarray, groups: np.ndarray, n_splits: int = 5, seed: int = 0) -> dict[str, Any]:
    """Held-out-task accuracy of a logistic-regression probe vs the majority class (GroupKFold by task)."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.model_selection import GroupKFold
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    n_groups = len(np.unique(groups))
    if n_groups < 2:
        return {"skipped": f"needs at least 2 tasks for grouped cross-validation, found {n_groups}"}
    import warnings

    from sklearn.exceptions import ConvergenceWarning

    k = min(n_splits, n_groups)
    correct = majority = total = unconverged = 0
    for train, test in GroupKFold(n_splits=k).split(X, y, groups):
        labels, counts = np.unique(y[train], return_counts=True)
        majority += int((y[test] == labels[counts.argmax()]).sum())
        total += len(test)
        if len(labels) < 2:  # a single class in training: the probe can only predict it
            correct += int((y[test] == labels[0]).sum())
            continue
        probe = make_pipeline(StandardScaler(), LogisticRegression(max_iter=2000, random_state=seed))
        with warnings.catch_warnings(record=True) as caught:  # counted in the result, not printed per fold
            warnings.simplefilter("always", ConvergenceWarning)
            probe.fit(X[train], y[train])
        unconverged += any(issubclass(w.category, ConvergenceWarning) for w in caught)
        for w in caught:
            if not issubclass(w.category, ConvergenceWarning):
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        correct += int((probe.predict(X[test]) == y[test]).sum())
    out = {"folds": k, "n": total, "accuracy": round(correct / total, 4), "majority": round(majority / total, 4)}
    if unconverged:  # lbfgs stopped at max_iter (separable folds): the probe is still a valid classifier
        out["unconverged_folds"] = unconverged
    return out


def _tsne_plot(features: np.ndarray, codebook: np.ndarray, assigned: np.ndarray, counts: np.ndarray,
               title: str, path: Path, seed: int, max_points: int = 1000) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from sklearn.cluster import KMeans
    from sklearn.manifold import TSNE

    rng = np.random.default_rng(seed)
    if len(features) > max_points:
        keep = rng.choice(len(features), max_points, replace=False)
        features, assigned = features[keep], assigned[keep]
    K = len(codebook)
    n_clusters = max(1, min(8, K))
    clusters = KMeans(n_clusters=n_clusters, n_init=4, random_state=seed).fit_predict(codebook)
    points = np.concatenate([features, codebook]).astype(np.float64)
    perplexity = float(max(2.0, min(30.0, (len(points) - 1) / 3.0)))
    emb = TSNE(n_components=2, perplexity=perplexity, init="pca", random_state=seed).fit_transform(points)
    f_emb, c_emb = emb[: len(features)], emb[len(features):]
    cmap = plt.get_cmap("tab10")
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.scatter(f_emb[:, 0], f_emb[:, 1], s=6, alpha=0.5, c=[cmap(clusters[a] % 10) for a in assigned])
    sizes = 20 + 400 * counts / max(1, counts.max())
    ax.scatter(c_emb[:, 0], c_emb[:, 1], marker="x", s=sizes, c=[cmap(c % 10) for c in clusters], linewidths=1.5)
    ax.set_title(title)
    ax.set_xticks([])
    ax.set_yticks([])
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def analyze_codebook(ckpt: str | Path, dataset, out_dir: str | Path, batch_size: int = 64,
                     euler_steps: int | None = None, tsne: bool = True, seed: int = 0) -> dict[str, Any]:
    """Run every analysis; writes ``analysis.json`` and the t-SNE PNGs to ``out_dir`` and returns the results."""
    lex = FrozenLexicon.load(ckpt)
    if len(dataset) == 0:
        raise LexibenchError("the analysis dataset holds no segments")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(seed)
    data = _collect(lex, dataset, batch_size, euler_steps, seed)
    g_book, d_book = lex.codebooks()
    label_names = list(getattr(dataset, "label_names", None) or [])
    result: dict[str, Any] = {"checkpoint": str(ckpt), "segments": int(len(data["task"])),
                              "tasks": int(len(np.unique(data["task"]))), "codebooks": {}, "probe": {},
                              "reconstruction": {}, "figures": []}
    for name, book in (("global", g_book), ("detail", d_book)):
        if book is None:
            continue
        idx = data[f"{name}_idx"]
        usage = _usage(idx, len(book))
        result["codebooks"][name] = usage
        if tsne:
            feats = data[f"{name}_feat"].reshape(-1, book.shape[1])
            path = out / f"tsne_{name}.png"
            _tsne_plot(feats, book.numpy(), idx.reshape(-1), np.asarray(usage["counts"]),
                       f"{name} codebook: features (dots) and codewords (crosses)", path, seed)
            result["figures"].append(str(path))
        if "label" in data:
            X = data[f"{name}_code"].reshape(len(data["label"]), -1)
            result["probe"][name] = linear_probe(X, data["label"], data["task"], seed=seed)
    if "label" in data:
        per_type: dict[str, Any] = {}
        for lab in np.unique(data["label"]):
            sel = data["label"] == lab
            key = label_names[lab] if lab < len(label_names) else str(int(lab))
            per_type[key] = {"n": int(sel.sum()), "pos_mse": round(float(data["pos_mse"][sel].mean()), 5),
                             "rot_mse": round(float(data["rot_mse"][sel].mean()), 5),
                             "gripper_acc": round(float(data["grip_acc"][sel].mean()), 4)}
        result["reconstruction"]["per_type"] = per_type
    result["reconstruction"]["overall"] = {"pos_mse": round(float(data["pos_mse"].mean()), 5),
                                           "rot_mse": round(float(data["rot_mse"].mean()), 5),
                                           "gripper_acc": round(float(data["grip_acc"].mean()), 4),
                                           "euler_steps": euler_steps or lex.config.euler_steps}
    (out / "analysis.json").write_text(json.dumps(result, indent=2))
    return result


def render_tables(result: dict[str, Any]) -> str:
    """The analysis as plain-text tables (tabulate)."""
    from tabulate import tabulate

    rows = []
    for name, u in result["codebooks"].items():
        p = result["probe"].get(name, {})
        rows.append([name, f"{u['in_use']}/{u['size']}", u["normalized_perplexity"],
                     p.get("accuracy", p.get("skipped", "-")), p.get("majority", "-")])
    parts = [tabulate(rows, headers=["codebook", "in use", "norm. perplexity", "probe acc. (held-out tasks)",
                                     "majority class"])]
    rec = result["reconstruction"]
    rrows = [[k, v["n"], v["pos_mse"], v["rot_mse"], v["gripper_acc"]] for k, v in rec.get("per_type", {}).items()]
    o = rec["overall"]
    rrows.append(["all", result["segments"], o["pos_mse"], o["rot_mse"], o["gripper_acc"]])
    parts.append(tabulate(rrows, headers=["action type", "n", "pos MSE", "rot MSE", "gripper acc."]))
    return "\n\n".join(parts)

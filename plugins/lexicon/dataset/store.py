"""On-disk layout of a built AtomAction dataset, and reading it back.

::

    <out>/
      manifest.json          suite, counts, segmentation agreement, versions, the build settings
      index.parquet          one row per sample (see INDEX_COLUMNS), for fast selection
      normalization.json     the 39-D preprocessing statistics (see .normalize)
      mismatches.yaml        demos whose segment count still differs from the prior (override-file format)
      shards/<action>.h5     action-first hierarchy: /<task>/v<variation>/e<episode>_p<phase>
      work/<task>.json       per-task build record (rows, agreement, mismatches): what resume reads
      work/<task>.h5         a task's samples while they wait to be merged into the shards
      demos/                 demos collected by the build when no --demos DIR was given

A sample group holds ``state/<field>`` (T, dim) float32 (the raw dense state of the phase,
every ``STATE_FIELDS`` field), ``obs/<camera>/{rgb, depth, segmentation}`` with a leading
axis of 2 (0 = start view, 1 = end view) plus ``intrinsic``/``extrinsic``, and its metadata
and eight descriptions as attributes. Sample ids are ``<task>/v<variation>/e<episode>/p<phase>``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from lexibench import atomic
from lexibench.errors import LexibenchError

FORMAT_VERSION = 1
#: Columns of index.parquet other than the ``desc_<style>`` description columns.
INDEX_COLUMNS = (
    "id", "action", "label_index", "task", "sim_task", "variation", "split", "env_seed", "episode", "phase",
    "num_phases", "prev_label", "next_label", "object", "instruction", "length", "start_frame", "end_frame",
    "start_obs", "end_obs", "start_offset", "end_offset", "segment_source", "description_source", "shard", "group",
)
OBS_STORED = ("rgb", "depth", "segmentation", "intrinsic", "extrinsic")


def sample_id(task: str, variation: int, episode: int, phase: int) -> str:
    """``open_drawer/v0/e3/p2``."""
    return f"{task}/v{int(variation)}/e{int(episode)}/p{int(phase)}"


def group_path(task: str, variation: int, episode: int, phase: int) -> str:
    """The sample's group inside its action shard: ``open_drawer/v0/e3_p2``."""
    return f"{task}/v{int(variation)}/e{int(episode)}_p{int(phase)}"


def shard_name(action: str) -> str:
    """Shard file of an action, relative to the dataset root."""
    return f"shards/{action}.h5"


def holdout_fraction(task: str, env_seed: int, seed: int = 0) -> float:
    """A deterministic number in [0, 1) per episode (task, env seed): the loader's train/val
    hold-out puts an episode in "val" when it is below ``val_fraction``. Hash-based, so adding
    demos or tasks never moves an existing episode to the other side."""
    import hashlib

    digest = hashlib.sha256(f"atomaction-split|{seed}|{task}|{int(env_seed)}".encode()).digest()
    return int.from_bytes(digest[:8], "big") / 2.0 ** 64


def write_sample(parent: Any, path: str, state: Mapping[str, np.ndarray],
                 views: Mapping[str, Mapping[str, np.ndarray]], attrs: Mapping[str, Any]) -> None:
    """Write one sample group at ``path`` under the open h5py group ``parent``."""
    g = parent.create_group(path)
    sg = g.create_group("state")
    for name, arr in state.items():
        sg.create_dataset(name, data=np.asarray(arr, dtype=np.float32))
    og = g.create_group("obs")
    for cam, kinds in views.items():
        cg = og.create_group(cam)
        for kind, arr in kinds.items():
            arr = np.asarray(arr)
            if kind in ("rgb", "depth", "segmentation"):
                # one chunk per view: the loader reads the start or the end image alone
                cg.create_dataset(kind, data=arr, compression="gzip", compression_opts=4,
                                  chunks=(1,) + arr.shape[1:])
            else:
                cg.create_dataset(kind, data=arr)
    for k, v in attrs.items():
        g.attrs[k] = v


# -- reading -------------------------------------------------------------------------
def check_dataset_dir(path: str | Path) -> Path:
    """``path`` as a dataset root, or a one-line LexibenchError saying what is missing."""
    root = Path(path)
    if not root.exists():
        raise LexibenchError(f"dataset directory {root} does not exist")
    if not root.is_dir():
        raise LexibenchError(f"{root} is not a directory")
    for name in ("manifest.json", "index.parquet", "normalization.json"):
        if not (root / name).is_file():
            raise LexibenchError(f"{root} is not a built AtomAction dataset (no {name}; run `lexibench dataset build`)")
    return root


def read_manifest(root: str | Path) -> dict[str, Any]:
    """The dataset's manifest.json."""
    p = Path(root) / "manifest.json"
    try:
        m = json.loads(p.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise LexibenchError(f"corrupt dataset manifest {p}: {exc}") from None
    if not isinstance(m, dict) or m.get("format") != "atomaction":
        raise LexibenchError(f"{p} is not an AtomAction manifest")
    return m


def read_index(root: str | Path):
    """index.parquet as a pandas DataFrame (LexibenchError when corrupt)."""
    import pandas as pd

    p = Path(root) / "index.parquet"
    try:
        df = pd.read_parquet(p)
    except Exception as exc:  # pyarrow raises several types for a damaged file
        raise LexibenchError(f"corrupt dataset index {p}: {type(exc).__name__}: {str(exc).splitlines()[0]}") from None
    missing = [c for c in INDEX_COLUMNS if c not in df.columns]
    if missing:
        raise LexibenchError(f"dataset index {p} lacks columns {missing}")
    return df


def write_index(root: str | Path, rows: Sequence[Mapping[str, Any]], styles: Sequence[str]) -> Path:
    """Write index.parquet atomically (one row per sample)."""
    import pandas as pd

    columns = list(INDEX_COLUMNS) + [f"desc_{s}" for s in styles]
    df = pd.DataFrame([{c: r.get(c) for c in columns} for r in rows], columns=columns)
    for c in ("label_index", "variation", "env_seed", "episode", "phase", "num_phases", "length", "start_frame",
              "end_frame", "start_obs", "end_obs", "start_offset", "end_offset"):
        df[c] = df[c].astype("int64")
    path = Path(root) / "index.parquet"
    with atomic.atomic_path(path) as tmp:
        df.to_parquet(tmp, index=False)
    return path


def description_columns(df) -> list[str]:
    """The ``desc_<style>`` columns of an index, in order."""
    return [c for c in df.columns if c.startswith("desc_")]


class ShardReader:
    """Open shard files lazily and keep them open (one handle per file and process)."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self._files: dict[str, Any] = {}
        self._pid = os.getpid()

    def group(self, shard: str, group: str):
        """The h5py group of a sample (LexibenchError when the shard or the group is missing/corrupt)."""
        import h5py

        if os.getpid() != self._pid:  # a forked DataLoader worker must not share HDF5 handles
            self._files, self._pid = {}, os.getpid()
        f = self._files.get(shard)
        if f is None:
            p = self.root / shard
            try:
                f = h5py.File(p, "r")
            except (OSError, FileNotFoundError) as exc:
                raise LexibenchError(f"cannot open dataset shard {p}: {str(exc).splitlines()[0]}") from None
            self._files[shard] = f
        try:
            return f[group]
        except KeyError:
            raise LexibenchError(f"sample group {group!r} missing from {self.root / shard}") from None

    def close(self) -> None:
        for f in self._files.values():
            try:
                f.close()
            except Exception:
                pass
        self._files = {}

    def __getstate__(self):  # picklable for DataLoader workers: handles reopen there
        return {"root": self.root}

    def __setstate__(self, state):
        self.__init__(state["root"])


def read_state(g) -> dict[str, np.ndarray]:
    """The raw state arrays of a sample group."""
    return {k: g["state"][k][()] for k in g["state"]}


def read_view(g, camera: str, which: int, kind: str = "rgb") -> np.ndarray:
    """One stored image of a sample: ``which`` 0 = start, 1 = end."""
    try:
        return g["obs"][camera][kind][which]
    except KeyError:
        cams = sorted(g["obs"].keys()) if "obs" in g else []
        raise LexibenchError(f"sample has no {kind} for camera {camera!r} (cameras: {', '.join(cams) or 'none'})") \
            from None

"""``BackbonePolicy``: a trained backbone as a lexibench :class:`~lexibench.interfaces.Policy`.

The policy reads the observation's fused point cloud (robot removed and cropped by the
simulator, as the training samples were), its proprioception and instruction, and returns
the model's keyframe. Rotation bins become a quaternion through the bins' Euler angles.

LexiconVLA conditioning: a wrapper puts ``observation.extras["lexicon"]`` =
``{"subtask_instruction": str, "global_code": (d_c,), "detail_codes": (N_d, d_c)}`` and,
optionally, ``"code_history": (H, d_c)`` (the global codes of the episode's earlier
subtasks). Without an explicit history the policy keeps it itself: whenever the global
code changes, the previous one joins the history (codes are fixed within a subtask). A
checkpoint trained without ``--subtask-codes`` has no injector and ignores all of it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from lexibench.errors import LexibenchError
from lexibench.interfaces import EpisodeContext, KeyframeAction, Observation, Policy

from .geometry import bins_to_quat


class BackbonePolicy(Policy):
    """A trained :class:`~.base.KeyframeBackbone` turned into keyframe actions."""

    supports_batch = True

    def __init__(self, model: Any, meta: Mapping[str, Any], checkpoint: str | Path | None = None,
                 threads: int = 1, check_cameras: bool = True):
        import torch

        torch.set_num_threads(max(1, int(threads)))
        self.model = model.eval()
        self.meta = dict(meta)
        self.checkpoint = str(checkpoint) if checkpoint is not None else None
        self.check_cameras = bool(check_cameras)
        self._history: list[list[np.ndarray]] = [[]]
        self._last_code: list[np.ndarray | None] = [None]

    # -- episodes --------------------------------------------------------------------
    def reset(self, context: EpisodeContext) -> None:
        """New episode: forget the code history."""
        self._history, self._last_code = [[]], [None]

    def reset_batch(self, contexts: Sequence[EpisodeContext]) -> None:
        """New side-by-side episodes."""
        self._history = [[] for _ in contexts]
        self._last_code = [None for _ in contexts]

    def act(self, observation: Observation) -> KeyframeAction:
        """The model's keyframe for one observation."""
        return self._predict([observation], [0])[0]

    def act_batch(self, observations: Sequence[Observation | None]) -> list[KeyframeAction | None]:
        """One forward pass for every running episode."""
        live = [i for i, o in enumerate(observations) if o is not None]
        out: list[KeyframeAction | None] = [None] * len(observations)
        if live:
            while len(self._history) < len(observations):
                self._history.append([])
                self._last_code.append(None)
            for i, a in zip(live, self._predict([observations[i] for i in live], live)):
                out[i] = a
        return out

    # -- prediction ------------------------------------------------------------------
    def _check(self, obs: Observation) -> None:
        want = list(self.model.config.cameras)
        have = sorted(obs.cameras)
        if self.check_cameras and have and sorted(want) != have:
            raise LexibenchError(
                f"this checkpoint was trained on the point cloud of cameras {want} but the simulator renders "
                f"{have}; run with --sim-option 'cameras=[{','.join(want)}]'")

    def _injection(self, observations: Sequence[Observation], slots: Sequence[int]) -> dict[str, Any]:
        import torch

        from .language import encode

        if self.model.injector is None:
            return {}
        lex = [o.extras.get("lexicon") for o in observations]
        if all(x is None for x in lex):
            return {}
        if any(x is None for x in lex):
            raise LexibenchError("lexicon conditioning given for some episodes of a batch but not others")
        cfg = self.model.injector.config
        batch: dict[str, Any] = {}
        if cfg.use_subtask:
            batch["subtask_lang"] = torch.from_numpy(encode([str(x.get("subtask_instruction", "")) for x in lex]))
        if cfg.use_detail and all(x.get("detail_codes") is not None for x in lex):
            batch["detail_codes"] = torch.as_tensor(np.stack([np.asarray(x["detail_codes"], np.float32) for x in lex]))
        if (cfg.use_global or cfg.use_history) and all(x.get("global_code") is not None for x in lex):
            g = [np.asarray(x["global_code"], np.float32).reshape(-1) for x in lex]
            batch["global_code"] = torch.as_tensor(np.stack(g))
            hists = []
            for x, slot, code in zip(lex, slots, g):
                if x.get("code_history") is not None:
                    hists.append([np.asarray(h, np.float32).reshape(-1) for h in x["code_history"]])
                    continue
                last = self._last_code[slot]
                if last is not None and not np.array_equal(last, code):
                    self._history[slot].append(last)
                self._last_code[slot] = code
                hists.append(list(self._history[slot]))
            h_max = min(cfg.max_history, max((len(h) for h in hists), default=0))
            if h_max:
                arr = np.zeros((len(hists), h_max, g[0].shape[0]), np.float32)
                mask = np.zeros((len(hists), h_max), bool)
                for i, h in enumerate(hists):
                    h = h[-h_max:]
                    if h:
                        arr[i, :len(h)] = np.stack(h)
                        mask[i, :len(h)] = True
                batch["code_history"] = torch.from_numpy(arr)
                batch["code_history_mask"] = torch.from_numpy(mask)
        return batch

    def _predict(self, observations: Sequence[Observation], slots: Sequence[int]) -> list[KeyframeAction]:
        from .language import encode
        from .samples import observation_batch

        for o in observations:
            self._check(o)
        lang = encode([o.instruction for o in observations])
        batch = observation_batch(observations, self.model.config, lang)
        batch.update(self._injection(observations, slots))
        import torch

        with torch.no_grad():  # a model's predict need not say so itself
            pred = self.model.predict(batch)
        quats = bins_to_quat(pred["rot_bins"].numpy())
        acts = []
        for i in range(len(observations)):
            acts.append(KeyframeAction(
                position=pred["position"][i].numpy().astype(np.float64), quaternion=quats[i],
                gripper_open=bool(pred["gripper_open"][i]), ignore_collisions=bool(pred["ignore_collisions"][i]),
                info={"policy": self.model.name, "position": [round(float(x), 4) for x in pred["position"][i]],
                      "rot_bins": pred["rot_bins"][i].tolist()}))
        return acts

    def describe(self) -> dict[str, Any]:
        """Backbone, checkpoint, model config and training summary for the manifest."""
        train = self.meta.get("train", {})
        return {"backbone": self.model.name, "checkpoint": self.checkpoint, "config": self.meta.get("config"),
                "injector": self.meta.get("injector"),
                "train": {k: train.get(k) for k in ("suite", "step", "elapsed_s", "samples", "demos_per_task",
                                                    "seed", "batch_size", "lr", "subtask_codes", "key",
                                                    "parameters", "finished")}}


# -- factories ---------------------------------------------------------------------------
def policies_dir(name: str) -> Path:
    """Where ``train policy`` writes checkpoints of backbone ``name`` by default."""
    from .samples import artifacts_root

    return artifacts_root() / "policies" / name


def trained_checkpoint(name: str, suite: str, subtask_codes: bool = False) -> Path | None:
    """The newest finished checkpoint of ``name`` that ``train policy`` wrote for ``suite``
    (base arm unless ``subtask_codes``; an unfinished one only when none finished), or None."""
    from .training import read_meta

    root = policies_dir(name)
    found = []
    for d in sorted(root.glob(f"{suite}-*")) if root.is_dir() else []:
        try:
            meta = read_meta(d)
        except LexibenchError:
            continue
        if bool(meta.get("train", {}).get("subtask_codes")) != bool(subtask_codes):
            continue
        finished = bool(meta.get("train", {}).get("finished"))
        found.append((finished, (d / "checkpoint.json").stat().st_mtime, d))
    return max(found)[2] if found else None  # finished runs first, then the newest


def zoo_checkpoint(name: str, suite: str, subtask_codes: bool = False) -> tuple[Path, dict] | None:
    """The model-zoo entry (folder, card) of backbone ``name`` trained on ``suite``, or None."""
    from lexibench import zoo

    return zoo.find("policy", backbone=name, suite=suite, subtask_codes=bool(subtask_codes))


def resolve_checkpoint(name: str, checkpoint: str | Path | None, suite: str, subtask_codes: bool = False
                       ) -> tuple[Path, str]:
    """(folder, source) of the checkpoint a backbone loads: an explicit ``checkpoint`` (a
    folder, or ``zoo:NAME``) wins; else the user's own newest training for the suite; else the
    zoo entry for (backbone, suite); else LexibenchError naming the train command."""
    from lexibench import zoo

    if checkpoint:
        text = str(checkpoint)
        if text.startswith("zoo:"):
            d = zoo.entry_dir(text[4:])
            zoo.load_card(d)  # a missing or damaged entry is one line
            return d, "zoo"
        return Path(text), "explicit"
    own = trained_checkpoint(name, suite, subtask_codes)
    if own is not None:
        return own, "trained"
    entry = zoo_checkpoint(name, suite, subtask_codes)
    if entry is not None:
        return entry[0], "zoo"
    flag = " --subtask-codes" if subtask_codes else ""
    raise LexibenchError(
        f"no trained {name} checkpoint for suite {suite!r} under {policies_dir(name)} and no zoo entry; train one "
        f"with `lexibench train policy --backbone {name} --suite {suite} --demos DIR --minutes 15{flag}` "
        f"or pass --backbone-option checkpoint=PATH (or suite=NAME for one trained with --suite NAME)")


def default_checkpoint(name: str, suite: str, subtask_codes: bool = False) -> Path:
    """The checkpoint ``lexibench run --backbone NAME`` loads without a ``checkpoint`` option."""
    return resolve_checkpoint(name, None, suite, subtask_codes)[0]


def make_factory(name: str):
    """The lexibench backbone factory of trainable backbone ``name``."""

    def factory(checkpoint: str | None = None, suite: str = "seen", subtask_codes: bool = False,
                threads: int = 1, check_cameras: bool = True) -> BackbonePolicy:
        from .training import load_checkpoint

        path, _ = resolve_checkpoint(name, checkpoint, str(suite), bool(subtask_codes))
        model, meta = load_checkpoint(path)
        if meta["backbone"] != name:
            raise LexibenchError(f"checkpoint {path} holds a {meta['backbone']!r} backbone, not {name!r}")
        return BackbonePolicy(model, meta, path, threads=threads, check_cameras=check_cameras)

    factory.__doc__ = f"Trained {name} keyframe policy (options: checkpoint, suite, subtask_codes, threads)"
    return factory

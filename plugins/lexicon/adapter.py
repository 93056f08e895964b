"""The scene-aware adapter: initial front/wrist images + a subtask instruction -> lexicon code indices.

Paper, Appendix "Adapter Architecture and Training". Frozen encoders tokenize the initial
front and wrist images (64 tokens per camera, with learned spatial and camera embeddings)
and the subtask instruction (77 text positions); one global query and N_d detail queries
complete a 2*64 + 77 + 1 + 9 = 215-token sequence processed by a Transformer with the
paper's attention rules:

- observation tokens (visual and text) attend only to observation tokens;
- the global query attends to the observations and to itself;
- detail queries attend to all valid tokens (observations, the global query, every detail query).

Heads: ``o_g = f_g(h_g)`` (K_g logits) and ``o_{d,n} = f_d([h_{d,n}; h_g])`` (K_d logits, f_d
shared across slots), both two-layer GELU MLPs. Training targets are the code indices the
frozen Atomic Action-NSVQ assigns to the demonstration segments; the loss is
``CE_eta(o_g, k_g) + lambda_d / N_d * sum_n CE_eta(o_{d,n}, k_{d,n})`` with label smoothing
eta = 0.05, lambda_d = 1; AdamW 3e-4, batch 64, three warmup epochs then cosine decay.

CPU deviation: the paper's Transformer is 4 layers x 512-d x 8 heads trained 100 epochs;
:meth:`AdapterConfig.paper` gives exactly that, while the default is 2 x 128-d x 4 heads
and fewer epochs so that training takes minutes on two cores (frozen encoder outputs are
cached once per sample, so only the Transformer trains). The paper's DINOv2/CLIP encoders
are replaced by the offline ones of :mod:`.encoders`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from lexibench import atomic
from lexibench.errors import LexibenchError

CONFIG_FILE = "adapter_config.json"
WEIGHTS_FILE = "adapter.safetensors"
META_FILE = "adapter_meta.json"


@dataclass
class AdapterConfig:
    """Everything that defines an adapter; stored with its checkpoint."""

    cameras: tuple[str, ...] = ("front", "wrist")
    tokens_per_camera: int = 64  # an 8 x 8 grid
    text_positions: int = 77
    visual_dim: int = 112  # EfficientNet-Lite0 stride-16 channels (see encoders.py)
    text_dim: int = 384  # all-MiniLM-L6-v2
    global_codebook_size: int = 36  # K_g (taken from the lexicon when trained)
    detail_codebook_size: int = 192  # K_d
    num_detail_codes: int = 9  # N_d
    use_global: bool = True
    use_detail: bool = True
    # Transformer (CPU-sized; AdapterConfig.paper() = 4 x 512 x 8)
    dim: int = 128
    layers: int = 2
    heads: int = 4
    ffn_mult: int = 4
    dropout: float = 0.1
    # training (paper: AdamW 3e-4, batch 64, 100 epochs, 3 warmup epochs, cosine; eta 0.05, lambda_d 1)
    lr: float = 3e-4
    weight_decay: float = 0.01
    batch_size: int = 64
    epochs: int = 30
    warmup_epochs: int = 3
    label_smoothing: float = 0.05
    lambda_detail: float = 1.0
    val_fraction: float = 0.15
    seed: int = 0

    @classmethod
    def paper(cls, **overrides: Any) -> "AdapterConfig":
        """The paper's sizes: 4 layers, 512-d, 8 heads, 100 epochs."""
        return cls(**{"dim": 512, "layers": 4, "heads": 8, "epochs": 100, **overrides})

    @property
    def sequence_length(self) -> int:
        """Visual tokens of every camera + text positions + 1 global + N_d detail queries (215)."""
        return len(self.cameras) * self.tokens_per_camera + self.text_positions + 1 + self.num_detail_codes

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["cameras"] = list(self.cameras)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "AdapterConfig":
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise LexibenchError(f"adapter config has unknown keys: {', '.join(sorted(unknown))}")
        d = dict(d)
        if "cameras" in d:
            d["cameras"] = tuple(d["cameras"])
        return cls(**d)


def attention_mask(cfg: AdapterConfig, text_valid: torch.Tensor) -> torch.Tensor:
    """(B, L, L) boolean mask, True where query row i may attend to key column j.

    ``text_valid`` (B, text_positions) marks real text tokens; padded positions are never
    attended to (but their own rows attend to the observations so no row is empty).
    """
    b = text_valid.shape[0]
    n_vis = len(cfg.cameras) * cfg.tokens_per_camera
    n_obs = n_vis + cfg.text_positions
    g = n_obs
    L = cfg.sequence_length
    valid = torch.ones(b, L, dtype=torch.bool, device=text_valid.device)
    valid[:, n_vis:n_obs] = text_valid
    obs = torch.zeros(L, dtype=torch.bool, device=text_valid.device)
    obs[:n_obs] = True
    allowed = torch.zeros(L, L, dtype=torch.bool, device=text_valid.device)
    allowed[:n_obs, :n_obs] = True  # observations -> observations
    allowed[g, :n_obs] = True  # the global query -> observations
    allowed[g, g] = True  # ... and itself
    allowed[g + 1:, :] = True  # detail queries -> every token
    return allowed[None] & valid[:, None, :]


class _Block(nn.Module):
    def __init__(self, dim: int, heads: int, ffn_mult: int, dropout: float):
        super().__init__()
        self.norm1 = nn.LayerNorm(dim)
        self.attn = nn.MultiheadAttention(dim, heads, dropout=dropout, batch_first=True)
        self.norm2 = nn.LayerNorm(dim)
        self.ffn = nn.Sequential(nn.Linear(dim, ffn_mult * dim), nn.GELU(), nn.Dropout(dropout),
                                 nn.Linear(ffn_mult * dim, dim))

    def forward(self, x: torch.Tensor, blocked: torch.Tensor) -> torch.Tensor:
        h = self.norm1(x)
        x = x + self.attn(h, h, h, attn_mask=blocked, need_weights=False)[0]
        return x + self.ffn(self.norm2(x))


def _mlp(inp: int, hidden: int, out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(inp, hidden), nn.GELU(), nn.Linear(hidden, out))


class SceneAwareAdapter(nn.Module):
    """Cached frozen tokens -> global and detail code logits."""

    def __init__(self, cfg: AdapterConfig):
        super().__init__()
        self.config = cfg
        d = cfg.dim
        self.visual_proj = nn.Linear(cfg.visual_dim, d)
        self.text_proj = nn.Linear(cfg.text_dim, d)
        self.spatial_embed = nn.Parameter(torch.randn(cfg.tokens_per_camera, d) * 0.02)
        self.camera_embed = nn.Parameter(torch.randn(len(cfg.cameras), d) * 0.02)
        self.text_pos_embed = nn.Parameter(torch.randn(cfg.text_positions, d) * 0.02)
        self.global_query = nn.Parameter(torch.randn(1, d) * 0.02)
        self.detail_queries = nn.Parameter(torch.randn(cfg.num_detail_codes, d) * 0.02)
        self.blocks = nn.ModuleList(_Block(d, cfg.heads, cfg.ffn_mult, cfg.dropout) for _ in range(cfg.layers))
        self.norm = nn.LayerNorm(d)
        self.f_g = _mlp(d, d, cfg.global_codebook_size) if cfg.use_global else None
        self.f_d = _mlp(2 * d, d, cfg.detail_codebook_size) if cfg.use_detail else None

    def forward(self, visual: torch.Tensor, text: torch.Tensor, text_valid: torch.Tensor):
        """``visual`` (B, cameras, 64, C_v), ``text`` (B, 77, C_t), ``text_valid`` (B, 77) ->
        (global logits (B, K_g) or None, detail logits (B, N_d, K_d) or None)."""
        cfg = self.config
        b = visual.shape[0]
        vis = self.visual_proj(visual) + self.spatial_embed[None, None] + self.camera_embed[None, :, None]
        txt = self.text_proj(text) + self.text_pos_embed[None]
        queries = torch.cat([self.global_query, self.detail_queries], 0)[None].expand(b, -1, -1)
        x = torch.cat([vis.flatten(1, 2), txt, queries], 1)
        allowed = attention_mask(cfg, text_valid.bool())
        # nn.MultiheadAttention takes a (B*heads, L, L) mask, True = blocked
        blocked = (~allowed).repeat_interleave(cfg.heads, dim=0)
        for block in self.blocks:
            x = block(x, blocked)
        x = self.norm(x)
        g = x[:, -(cfg.num_detail_codes + 1)]
        det = x[:, -cfg.num_detail_codes:]
        global_logits = self.f_g(g) if self.f_g is not None else None
        detail_logits = None
        if self.f_d is not None:
            detail_logits = self.f_d(torch.cat([det, g[:, None].expand_as(det)], -1))
        return global_logits, detail_logits


def adapter_loss(cfg: AdapterConfig, global_logits, detail_logits, k_g, k_d) -> torch.Tensor:
    """``CE_eta(o_g, k_g) + lambda_d / N_d * sum_n CE_eta(o_{d,n}, k_{d,n})``."""
    loss = torch.zeros(())
    if global_logits is not None:
        loss = loss + F.cross_entropy(global_logits, k_g, label_smoothing=cfg.label_smoothing)
    if detail_logits is not None:
        # mean over slots = (1 / N_d) sum_n
        ce = F.cross_entropy(detail_logits.flatten(0, 1), k_d.flatten(), label_smoothing=cfg.label_smoothing)
        loss = loss + cfg.lambda_detail * ce
    return loss


# -- data ------------------------------------------------------------------------------
@dataclass
class AdapterSample:
    """One demonstration segment as the adapter sees it (before encoding)."""

    images: dict[str, np.ndarray]  # camera -> (3, H, W) float in [0, 1] at the segment's start
    instructions: list[str]  # subtask phrasings (e.g. the segment's eight descriptions)
    global_index: int | None  # the frozen lexicon's labels
    detail_indices: list[int] | None
    group: str = ""  # held-out splits keep whole episodes together
    task: str = ""
    label: str = ""


@dataclass
class EncodedSet:
    """Cached frozen-encoder outputs of a list of samples."""

    visual: torch.Tensor  # (N, cameras, 64, C_v) float16
    text: torch.Tensor  # (U, 77, C_t) float16, one row per unique instruction
    text_valid: torch.Tensor  # (U, 77) bool
    text_choices: list[list[int]]  # per sample: rows of `text` it may use
    k_g: torch.Tensor  # (N,)
    k_d: torch.Tensor  # (N, N_d)
    groups: list[str]
    tasks: list[str] = field(default_factory=list)
    labels: list[str] = field(default_factory=list)


def encode_samples(samples: Sequence[AdapterSample], cfg: AdapterConfig, image_tokenizer=None, text_tokenizer=None,
                   batch: int = 32, progress: Callable[[int, int], None] | None = None) -> EncodedSet:
    """Run the frozen encoders once over ``samples`` (the adapter then trains on the cache)."""
    from .encoders import FrozenImageTokenizer, FrozenTextTokenizer

    image_tokenizer = image_tokenizer or FrozenImageTokenizer(grid=int(math.isqrt(cfg.tokens_per_camera)))
    text_tokenizer = text_tokenizer or FrozenTextTokenizer(cfg.text_positions)
    vis = []
    for start in range(0, len(samples), batch):
        chunk = samples[start:start + batch]
        per_cam = []
        for cam in cfg.cameras:
            try:
                imgs = torch.stack([torch.as_tensor(s.images[cam], dtype=torch.float32) for s in chunk])
            except KeyError:
                raise LexibenchError(f"a segment has no {cam!r} image (the adapter needs {list(cfg.cameras)})") from None
            per_cam.append(image_tokenizer(imgs))
        vis.append(torch.stack(per_cam, 1).half())
        if progress:
            progress(min(start + batch, len(samples)), len(samples))
    strings: dict[str, int] = {}
    choices = []
    for s in samples:
        rows = []
        for text in s.instructions or [""]:
            rows.append(strings.setdefault(text, len(strings)))
        choices.append(rows)
    texts = list(strings)
    tok, valid = [], []
    for start in range(0, len(texts), 64):
        t, v = text_tokenizer(texts[start:start + 64])
        tok.append(t.half())
        valid.append(v)
    n_d = cfg.num_detail_codes
    return EncodedSet(
        visual=torch.cat(vis) if vis else torch.zeros(0, len(cfg.cameras), cfg.tokens_per_camera, cfg.visual_dim),
        text=torch.cat(tok) if tok else torch.zeros(0, cfg.text_positions, cfg.text_dim),
        text_valid=torch.cat(valid) if valid else torch.zeros(0, cfg.text_positions, dtype=torch.bool),
        text_choices=choices,
        k_g=torch.as_tensor([s.global_index if s.global_index is not None else -1 for s in samples], dtype=torch.long),
        k_d=torch.as_tensor([s.detail_indices if s.detail_indices is not None else [-1] * n_d for s in samples],
                            dtype=torch.long).reshape(len(samples), n_d),
        groups=[s.group for s in samples], tasks=[s.task for s in samples], labels=[s.label for s in samples])


def split_by_group(groups: Sequence[str], val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic held-out split keeping each group (episode) on one side."""
    names = sorted(set(groups))
    rng = np.random.RandomState(seed)
    rng.shuffle(names)
    n_val = int(round(len(names) * val_fraction)) if len(names) > 1 else 0
    val = set(names[:n_val])
    idx = np.arange(len(groups))
    is_val = np.array([g in val for g in groups], dtype=bool)
    return idx[~is_val], idx[is_val]


def _batch(enc: EncodedSet, rows: np.ndarray, rng: np.random.RandomState | None):
    text_rows = [enc.text_choices[i][rng.randint(len(enc.text_choices[i]))] if rng is not None
                 else enc.text_choices[i][0] for i in rows]
    return (enc.visual[rows].float(), enc.text[text_rows].float(), enc.text_valid[text_rows],
            enc.k_g[rows], enc.k_d[rows])


@torch.no_grad()
def evaluate(model: SceneAwareAdapter, enc: EncodedSet, rows: np.ndarray) -> dict[str, float]:
    """Top-1 accuracy of the global and detail indices on ``rows`` (first phrasing of each)."""
    model.eval()
    out = {"segments": int(len(rows))}
    if not len(rows):
        return out
    hits_g = hits_d = total_d = 0
    for start in range(0, len(rows), 256):
        v, t, tv, kg, kd = _batch(enc, rows[start:start + 256], None)
        gl, dl = model(v, t, tv)
        if gl is not None:
            hits_g += int((gl.argmax(-1) == kg).sum())
        if dl is not None:
            hits_d += int((dl.argmax(-1) == kd).sum())
            total_d += kd.numel()
    if model.f_g is not None:
        out["global_top1"] = hits_g / len(rows)
    if model.f_d is not None:
        out["detail_top1"] = hits_d / max(1, total_d)
    return out


def majority_baseline(enc: EncodedSet, train_rows: np.ndarray, val_rows: np.ndarray) -> dict[str, float]:
    """Accuracy of always predicting the most frequent training index (what top-1 must beat)."""
    out = {}
    if len(val_rows) and (enc.k_g[train_rows] >= 0).all():
        mode = torch.mode(enc.k_g[train_rows]).values
        out["global_top1_majority"] = float((enc.k_g[val_rows] == mode).float().mean())
    if len(val_rows) and (enc.k_d[train_rows] >= 0).all():
        modes = torch.mode(enc.k_d[train_rows], dim=0).values
        out["detail_top1_majority"] = float((enc.k_d[val_rows] == modes[None]).float().mean())
    return out


def train_adapter(enc: EncodedSet, cfg: AdapterConfig, out_dir: str | Path | None = None,
                  progress: Callable[[int, int, float], None] | None = None,
                  meta: dict[str, Any] | None = None) -> tuple[SceneAwareAdapter, dict[str, Any]]:
    """Train on cached encodings; returns the model and a report (held-out top-1 accuracies)."""
    torch.manual_seed(cfg.seed)
    rng = np.random.RandomState(cfg.seed)
    train_rows, val_rows = split_by_group(enc.groups, cfg.val_fraction, cfg.seed)
    if not len(train_rows):
        raise LexibenchError("no segments to train the adapter on")
    model = SceneAwareAdapter(cfg)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    steps_per_epoch = max(1, math.ceil(len(train_rows) / cfg.batch_size))
    total = steps_per_epoch * cfg.epochs
    warmup = steps_per_epoch * cfg.warmup_epochs

    def lr_at(step: int) -> float:
        if step < warmup:
            return (step + 1) / warmup
        t = (step - warmup) / max(1, total - warmup)
        return 0.5 * (1 + math.cos(math.pi * min(1.0, t)))

    sched = torch.optim.lr_scheduler.LambdaLR(opt, lr_at)
    t0 = time.perf_counter()
    step = 0
    loss_value = float("nan")
    for _epoch in range(cfg.epochs):
        model.train()
        perm = rng.permutation(train_rows)
        for start in range(0, len(perm), cfg.batch_size):
            v, t, tv, kg, kd = _batch(enc, perm[start:start + cfg.batch_size], rng)
            gl, dl = model(v, t, tv)
            loss = adapter_loss(cfg, gl, dl, kg, kd)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            step += 1
            loss_value = float(loss.detach())
            if progress:
                progress(step, total, loss_value)
    report = {"steps": step, "epochs": cfg.epochs, "seconds": time.perf_counter() - t0, "final_loss": loss_value,
              "train_segments": int(len(train_rows)), "val": evaluate(model, enc, val_rows),
              "train": evaluate(model, enc, train_rows), **majority_baseline(enc, train_rows, val_rows)}
    if out_dir is not None:
        save_adapter(out_dir, model, {**(meta or {}), "report": report})
    return model, report


# -- checkpoints -----------------------------------------------------------------------
def save_adapter(out_dir: str | Path, model: SceneAwareAdapter, meta: dict[str, Any]) -> Path:
    """Write config, weights (safetensors) and metadata; each file atomically."""
    from safetensors.torch import save_file

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    atomic.write_json(out / CONFIG_FILE, model.config.to_dict(), indent=2)
    atomic.write_json(out / META_FILE, meta, indent=2, default=str)
    with atomic.atomic_path(out / WEIGHTS_FILE) as tmp:
        save_file({k: v.contiguous() for k, v in model.state_dict().items()}, str(tmp))
    return out


def load_adapter(path: str | Path) -> tuple[SceneAwareAdapter, dict[str, Any]]:
    """Load what :func:`save_adapter` wrote (LexibenchError on a missing or corrupt checkpoint)."""
    from safetensors.torch import load_file

    p = Path(path)
    for name in (CONFIG_FILE, WEIGHTS_FILE):
        if not (p / name).is_file():
            raise LexibenchError(f"no adapter checkpoint at {p} (missing {name}); train one with "
                                 "`lexibench train adapter`")
    try:
        cfg = AdapterConfig.from_dict(json.loads((p / CONFIG_FILE).read_text()))
        model = SceneAwareAdapter(cfg)
        model.load_state_dict(load_file(str(p / WEIGHTS_FILE)))
        meta = json.loads((p / META_FILE).read_text()) if (p / META_FILE).is_file() else {}
    except LexibenchError:
        raise
    except Exception as exc:  # safetensors/json/shape errors all mean the same to a user
        raise LexibenchError(f"corrupt adapter checkpoint at {p}: {type(exc).__name__}: {exc}") from None
    return model.eval(), meta


# -- deployment ------------------------------------------------------------------------
class CodeRetriever:
    """The frozen adapter + the frozen codebooks: (images, subtask instruction) -> codes.

    Returns ``(global_index, detail_indices, global_code, detail_codes)`` (ints / lists and
    tensors of the codebook vectors; None for a codebook the variant lacks). This is what
    the LexiconVLA wrapper calls when the active subtask changes (CONTINUE reuses its codes).
    """

    def __init__(self, adapter: SceneAwareAdapter, lexicon: Any, image_tokenizer=None, text_tokenizer=None):
        from .encoders import FrozenImageTokenizer, FrozenTextTokenizer

        self.adapter = adapter.eval()
        self.lexicon = lexicon
        cfg = adapter.config
        self.image_tokenizer = image_tokenizer or FrozenImageTokenizer(grid=int(math.isqrt(cfg.tokens_per_camera)))
        self.text_tokenizer = text_tokenizer or FrozenTextTokenizer(cfg.text_positions)
        self._text_cache: dict[str, tuple[torch.Tensor, torch.Tensor]] = {}

    @torch.no_grad()
    def visual_tokens(self, images: Sequence[dict[str, np.ndarray]]) -> torch.Tensor:
        """(B, cameras, tokens, C) frozen tokens of B observations' camera images (HxWx3 uint8)."""
        cfg = self.adapter.config
        per_cam = []
        for cam in cfg.cameras:
            batch = []
            for imgs in images:
                if cam not in imgs:
                    raise LexibenchError(f"the adapter needs the {cam!r} camera; the observation has {sorted(imgs)}")
                t = torch.as_tensor(np.asarray(imgs[cam]), dtype=torch.float32)
                if t.ndim == 3 and t.shape[-1] == 3:  # HxWx3 uint8 -> 3xHxW in [0, 1]
                    t = t.permute(2, 0, 1) / 255.0
                batch.append(t)
            per_cam.append(self.image_tokenizer(torch.stack(batch)))
        return torch.stack(per_cam, 1)

    @torch.no_grad()
    def indices(self, visual: torch.Tensor, instructions: Sequence[str]):
        """Arg-max code indices (global (B,) or None, detail (B, N_d) or None) of B
        observations' ``visual`` tokens with one subtask instruction each."""
        for text in set(instructions) - set(self._text_cache):
            self._text_cache[text] = self.text_tokenizer([text])
        text = torch.cat([self._text_cache[t][0] for t in instructions])
        valid = torch.cat([self._text_cache[t][1] for t in instructions])
        gl, dl = self.adapter(visual, text, valid)
        return (gl.argmax(-1) if gl is not None else None), (dl.argmax(-1) if dl is not None else None)

    def __call__(self, images: dict[str, np.ndarray], instruction: str):
        g_idx, d_idx = self.indices(self.visual_tokens([images]), [instruction])
        g_code, d_code = self.lexicon.lookup(g_idx, d_idx)
        return (None if g_idx is None else int(g_idx[0]), None if d_idx is None else d_idx[0].tolist(),
                None if g_code is None else g_code[0], None if d_code is None else d_code[0])


# -- AtomAction -> adapter samples -------------------------------------------------------
def samples_from_dataset(dataset_dir: str | Path, lexicon: Any, cfg: AdapterConfig, split: str = "all",
                         batch: int = 64, **filters: Any) -> list[AdapterSample]:
    """Adapter samples from a built AtomAction dataset, labelled by the frozen lexicon.

    Each segment gives the start views of ``cfg.cameras``, its eight descriptions as the
    subtask phrasings (one drawn per step in training, as a planner's wording varies), and
    the global / detail indices the frozen VQAA encoder assigns to its trajectory.
    Episodes (task + env seed) group the held-out split.
    """
    from .dataset.loader import AtomActionDataset, collate

    views = {cam: AtomActionDataset(dataset_dir, split=split, camera=cam, **filters) for cam in cfg.cameras}
    first = views[cfg.cameras[0]]
    if not len(first):
        raise LexibenchError(f"no AtomAction segments in {dataset_dir} for this selection")
    out: list[AdapterSample] = []
    for start in range(0, len(first), batch):
        rows = range(start, min(start + batch, len(first)))
        items = {cam: [views[cam][i] for i in rows] for cam in cfg.cameras}
        base = items[cfg.cameras[0]]
        g_idx, d_idx, _, _ = lexicon.encode(collate(base))
        for j, it in enumerate(base):
            episode = it["id"].rsplit("/", 1)[0]  # "<task>/v<variation>/e<episode>"
            out.append(AdapterSample(
                images={cam: items[cam][j]["start_image"].numpy() for cam in cfg.cameras},
                instructions=[t for t in it["descriptions"].values() if t],
                global_index=None if g_idx is None else int(g_idx[j]),
                detail_indices=None if d_idx is None else [int(v) for v in d_idx[j]],
                group=episode, task=it["task"], label=it["action"]))
    return out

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
are replaced by the offline ones of :mod:`..encoders`.

Modules: :mod:`.config` (``AdapterConfig``), :mod:`.model` (``SceneAwareAdapter``, the
attention rules, the loss), :mod:`.data` (samples and their encoding), :mod:`.training`
(training, evaluation, checkpoints), :mod:`.retrieval` (``CodeRetriever``, deployment).
"""

from .config import CONFIG_FILE, META_FILE, WEIGHTS_FILE, AdapterConfig
from .data import AdapterSample, EncodedSet, encode_samples, samples_from_dataset, split_by_group
from .model import SceneAwareAdapter, adapter_loss, attention_mask
from .retrieval import CodeRetriever
from .training import evaluate, load_adapter, majority_baseline, save_adapter, train_adapter

__all__ = ["AdapterConfig", "AdapterSample", "CONFIG_FILE", "CodeRetriever", "EncodedSet", "META_FILE",
           "SceneAwareAdapter", "WEIGHTS_FILE", "adapter_loss", "attention_mask", "encode_samples", "evaluate",
           "load_adapter", "majority_baseline", "samples_from_dataset", "save_adapter", "split_by_group",
           "train_adapter"]

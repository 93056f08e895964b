"""VQAA building blocks: NSVQ, dead-code replacement, RoPE, flow matching, masking and the loss terms."""

from __future__ import annotations

import math

import pytest
import torch

from lexibench_plugins.lexicon.vqaa.flow import euler_sample, flow_matching_pair
from lexibench_plugins.lexicon.vqaa.layers import apply_rope
from lexibench_plugins.lexicon.vqaa.losses import (flow_matching_losses, future_cosine_loss, masked_bce,
                                                   masked_sq_norm, separation_loss)
from lexibench_plugins.lexicon.vqaa.model import VQAA
from lexibench_plugins.lexicon.vqaa.nsvq import NSVQ, perplexity_from_counts
from lexibench_plugins.lexicon.vqaa.train import lambda_ag_at, lambda_future_at, replace_due, visual_trainable_at

from .vqaa_helpers import tiny_batch, tiny_config

torch.set_num_threads(1)


# ----------------------------------------------------------------------------- NSVQ
def test_nsvq_noise_norm_equals_the_quantization_error():
    torch.manual_seed(0)
    vq = NSVQ(8, 5, data_init=False).train()
    u = torch.randn(10, 5)
    out = vq(u)
    e = vq.codebook[vq.nearest(u)]
    assert torch.allclose((out.z - u).norm(dim=-1), (u - e).norm(dim=-1), atol=1e-5)
    # the substitution is a random direction, not the codeword itself
    assert not torch.allclose(out.z, e)


def test_nsvq_returns_the_hard_nearest_codeword_at_inference():
    vq = NSVQ(8, 5, data_init=False).eval()
    u = torch.randn(3, 4, 5)
    out = vq(u)
    d = ((u[..., None, :] - vq.codebook) ** 2).sum(-1)
    assert torch.equal(out.indices, d.argmin(-1))
    assert torch.equal(out.z, vq.codebook[d.argmin(-1)])


def test_nsvq_gradients_reach_the_encoder_and_only_the_chosen_codeword():
    torch.manual_seed(1)
    vq = NSVQ(8, 5, data_init=False).train()
    u = torch.randn(1, 5, requires_grad=True)
    out = vq(u)
    (out.z ** 2).sum().backward()
    k = int(out.indices[0])
    assert u.grad is not None and u.grad.abs().sum() > 0
    assert vq.codebook.grad[k].abs().sum() > 0
    others = torch.cat([vq.codebook.grad[:k], vq.codebook.grad[k + 1:]])
    assert torch.count_nonzero(others) == 0


def test_nsvq_data_init_puts_codewords_on_the_data():
    torch.manual_seed(0)
    vq = NSVQ(4, 3).train()
    u = torch.randn(64, 3) * 0.1 + 10.0
    vq(u)
    assert bool(vq.initialized)
    assert (vq.codebook - 10.0).abs().max() < 2.0


def test_perplexity_of_uniform_and_collapsed_assignments():
    assert math.isclose(float(perplexity_from_counts(torch.tensor([5, 5, 5, 5]))), 4.0, rel_tol=1e-5)
    assert math.isclose(float(perplexity_from_counts(torch.tensor([9, 0, 0]))), 1.0, rel_tol=1e-5)


# ----------------------------------------------------------------------------- dead codes
def test_dead_codes_are_replaced_by_used_codes_plus_tiny_noise():
    torch.manual_seed(0)
    vq = NSVQ(6, 4, data_init=False).train()
    with torch.no_grad():
        vq.codebook.data = torch.arange(6, dtype=torch.float32)[:, None].repeat(1, 4) * 10
    u = torch.zeros(20, 4)  # every vector picks code 0 ...
    u[10:] = 10.0  # ... or code 1
    for _ in range(5):
        vq(u)
    replaced = vq.replace_dead_codes(threshold=0.01, noise=1e-3)
    assert replaced == 4
    book = vq.codebook.detach()
    assert torch.allclose(book[:2], torch.tensor([[0.0] * 4, [10.0] * 4]))  # used codes kept
    for row in book[2:]:  # each dead code now sits next to a used one
        assert min((row - book[0]).abs().max(), (row - book[1]).abs().max()) < 0.01
    assert int(vq.batches) == 0 and float(vq.usage.sum()) == 0  # counters reset
    for _ in range(3):
        vq(torch.randn(200, 4) * 20)
    vq.usage.fill_(5.0)
    assert vq.replace_dead_codes() == 0  # nothing dead, nothing replaced


def test_dead_codes_can_be_reseeded_from_the_worst_quantized_inputs():
    """``source="data"``: dead codes take the last batch's inputs farthest from their codeword,
    distinct ones while there are enough; used codes stay; the inputs then claim the new codes."""
    torch.manual_seed(0)
    vq = NSVQ(5, 2, data_init=False).train()
    with torch.no_grad():
        vq.codebook.data = torch.tensor([[0.0, 0.0], [1.0, 0.0], [50.0, 50.0], [60.0, 60.0], [70.0, 70.0]])
    u = torch.tensor([[0.0, 0.1], [1.0, 0.1], [0.0, 9.0], [1.0, 7.0], [0.0, 5.0], [0.5, 0.0]])
    vq(u)
    assert vq.replace_dead_codes(threshold=0.5, noise=0.0, source="data") == 3
    book = vq.codebook.detach()
    assert torch.equal(book[:2], torch.tensor([[0.0, 0.0], [1.0, 0.0]]))
    assert {tuple(r.tolist()) for r in book[2:]} == {(0.0, 9.0), (1.0, 7.0), (0.0, 5.0)}
    assert set(vq.eval()(u).indices.tolist()) == {0, 1, 2, 3, 4}
    with pytest.raises(ValueError, match="replacement source"):
        vq.replace_dead_codes(source="nearby")


def test_settle_reseeds_every_unused_code_and_again_a_code_the_reseeding_emptied():
    vq = NSVQ(4, 2, data_init=False)
    with torch.no_grad():
        vq.codebook.copy_(torch.tensor([[0.0, 0.0], [10.0, 0.0], [100.0, 100.0], [-100.0, -100.0]]))
    # a -> code 0, a2 -> code 0 (error 0.5), b -> code 0 (error 3), c -> code 1 (error 1); codes 2, 3 unused
    feats = torch.tensor([[0.0, 0.0], [0.5, 0.0], [3.0, 0.0], [9.0, 0.0]])
    one = NSVQ(4, 2, data_init=False)
    one.load_state_dict(vq.state_dict())
    # pass 1 seeds codes 2 and 3 on b and c (the worst-quantized), which takes c, code 1's only feature
    assert one.settle(feats, max_passes=1, noise=0.0) == (2, 1)
    assert torch.equal(one.codebook[2:], feats[[2, 3]])
    # pass 2 finds code 1 unused and seeds it on a2, the worst-quantized feature left
    assert vq.settle(feats, max_passes=5, noise=0.0) == (3, 0)
    assert torch.equal(vq.codebook[1], feats[1])
    assert sorted(vq.nearest(feats).tolist()) == [0, 1, 2, 3]
    assert vq.settle(feats, max_passes=5) == (0, 0)  # nothing to do: nothing moves
    assert torch.equal(vq.codebook[1], feats[1])


def test_the_settle_pass_runs_after_the_last_replacement_once_the_codes_are_frozen():
    from lexibench_plugins.lexicon.vqaa.train import settle_step

    cfg = dict(steps=100, replace_every=10, settle_passes=3)
    # frozen from step 50, replacements after steps 9..89: the pass follows the last one
    assert settle_step(tiny_config(replace_stop_fraction=0.9, freeze_codes_fraction=0.5, **cfg)) == 89
    # frozen from step 80, after the last replacement (step 49): the pass runs at the freeze
    assert settle_step(tiny_config(replace_stop_fraction=0.5, freeze_codes_fraction=0.8, **cfg)) == 80
    assert settle_step(tiny_config(replace_stop_fraction=0.9, freeze_codes_fraction=1.0, **cfg)) is None
    assert settle_step(tiny_config(replace_stop_fraction=0.9, freeze_codes_fraction=0.5,
                                   **{**cfg, "settle_passes": 0})) is None


def test_replacement_and_loss_weight_schedules():
    cfg = tiny_config("default", steps=100, replace_every=10, replace_stop_fraction=0.5, freeze_visual_fraction=0.6,
                      future_ramp_fraction=0.2, lambda_future=0.4, lambda_ag=0.7)
    due = [s for s in range(100) if replace_due(cfg, s)]
    assert due == [9, 19, 29, 39, 49]  # stops before training ends
    assert lambda_future_at(cfg, 0) == 0.0 and math.isclose(lambda_future_at(cfg, 10), 0.2)
    assert lambda_future_at(cfg, 50) == 0.4
    assert visual_trainable_at(cfg, 59) and not visual_trainable_at(cfg, 60)
    assert lambda_ag_at(cfg, 59) == 0.7 and lambda_ag_at(cfg, 60) == 0.0


# ----------------------------------------------------------------------------- RoPE
def test_rope_dot_product_depends_only_on_the_offset():
    torch.manual_seed(0)
    q, k = torch.randn(16), torch.randn(16)

    def score(m, n):
        qm = apply_rope(q[None], torch.tensor([m]))[0]
        kn = apply_rope(k[None], torch.tensor([n]))[0]
        return float(qm @ kn)

    for m, n in [(0, 3), (5, 1), (7, 7)]:
        for shift in (1, 10, 37):
            assert math.isclose(score(m, n), score(m + shift, n + shift), rel_tol=1e-4, abs_tol=1e-4)
    assert not math.isclose(score(0, 3), score(0, 5), abs_tol=1e-3)
    # a rotation: norms are kept
    assert torch.allclose(apply_rope(q[None], torch.tensor([4])).norm(), q.norm(), atol=1e-5)


# ----------------------------------------------------------------------------- flow matching
def test_flow_matching_pair_is_the_linear_path_and_its_velocity():
    x, eps = torch.randn(4, 5, 9), torch.randn(4, 5, 9)
    s = torch.tensor([0.0, 0.25, 0.5, 1.0])
    x_s, v = flow_matching_pair(x, eps, s)
    assert torch.allclose(x_s[0], eps[0]) and torch.allclose(x_s[3], x[3])
    assert torch.allclose(x_s[1], 0.75 * eps[1] + 0.25 * x[1])
    assert torch.allclose(v, x - eps)


def test_euler_sampler_integrates_from_noise_to_data():
    x0 = torch.randn(100, 2)
    # the exact velocity of a pure shift by c is constant: Euler is exact
    c = torch.tensor([3.0, -1.0])
    assert torch.allclose(euler_sample(lambda x, s: c.expand_as(x), x0, steps=10), x0 + c, atol=1e-5)


def test_flow_matching_learns_a_gaussian_shift():
    torch.manual_seed(0)
    mu, sigma = torch.tensor([2.0, -1.0]), 0.3
    net = torch.nn.Sequential(torch.nn.Linear(3, 64), torch.nn.SiLU(), torch.nn.Linear(64, 64), torch.nn.SiLU(),
                              torch.nn.Linear(64, 2))
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    for _ in range(400):
        x = mu + sigma * torch.randn(256, 2)
        eps, s = torch.randn_like(x), torch.rand(256)
        x_s, v = flow_matching_pair(x, eps, s)
        loss = ((net(torch.cat([x_s, s[:, None]], 1)) - v) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        samples = euler_sample(lambda x, s: net(torch.cat([x, s[:, None]], 1)), torch.randn(2000, 2), steps=10)
    assert (samples.mean(0) - mu).abs().max() < 0.15
    assert (samples.std(0) - sigma).abs().max() < 0.2


# ----------------------------------------------------------------------------- loss terms
def test_loss_terms_are_zero_where_they_should_be():
    mask = torch.tensor([[True, True, False], [True, False, False]])
    target = torch.randn(2, 3, 9)
    pos, rot = flow_matching_losses(target.clone(), target, mask)
    assert float(pos) == 0.0 and float(rot) == 0.0
    # errors on padding do not count
    pred = target.clone()
    pred[0, 2] += 100.0
    pred[1, 1:] += 100.0
    assert float(sum(flow_matching_losses(pred, target, mask))) == 0.0
    # ||X||_m^2 = sum_t m_t ||X_t||^2 / sum_t m_t per sequence, averaged over the batch
    err = torch.zeros(2, 3, 3)
    err[0, 0, 0] = 2.0  # sequence 0: (4 + 0) / 2 = 2 ; sequence 1: 0
    assert math.isclose(float(masked_sq_norm(err, mask)), 1.0)
    g = torch.tensor([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
    logits = (g * 2 - 1) * 30.0
    logits[1, 1] = -30.0  # a wrong prediction on a padded step
    assert float(masked_bce(logits, g, mask)) < 1e-6
    assert float(masked_bce(torch.zeros(2, 3), g, mask)) == pytest.approx(math.log(2), rel=1e-5)
    h_g = torch.tensor([[1.0, 0.0], [0.0, 2.0]])
    assert float(separation_loss(h_g, torch.tensor([[[0.0, 1.0]], [[3.0, 0.0]]]))) == pytest.approx(0.0, abs=1e-6)
    assert float(separation_loss(h_g, torch.tensor([[[-2.0, 0.0]], [[0.0, 1.0]]]))) == pytest.approx(1.0, abs=1e-6)
    f = torch.randn(2, 4, 8)
    assert float(future_cosine_loss(f * 3.0, f)) == pytest.approx(0.0, abs=1e-6)
    assert float(future_cosine_loss(-f, f)) == pytest.approx(2.0, abs=1e-5)


def test_future_loss_stops_the_gradient_of_its_target():
    pred = torch.randn(2, 4, 8, requires_grad=True)
    target = torch.randn(2, 4, 8, requires_grad=True)
    future_cosine_loss(pred, target).backward()
    assert pred.grad is not None and target.grad is None


@pytest.mark.parametrize("variant", ["no-v3a", "no-global", "no-detail", "size-x0.25"])
def test_every_loss_term_of_a_forward_is_finite(variant):
    torch.manual_seed(0)
    cfg = tiny_config(variant, use_v3a=False)
    model = VQAA(cfg).train()
    out = model(tiny_batch())
    for k, v in out.items():
        assert torch.isfinite(v), k
    assert out["L_AG"] == 0 and out["L_future"] == 0  # no V3A
    if variant in ("no-global", "no-detail"):
        assert out["L_sep"] == 0  # needs both feature types
    expected = out["L_pos"] + cfg.lambda_rot * out["L_rot"] + cfg.lambda_grip * out["L_grip"] + cfg.lambda_sep * out["L_sep"]
    assert torch.allclose(out["L_AA"], expected)
    out["L_VQAA"].backward()


def test_codebook_size_variants_follow_the_paper():
    from lexibench_plugins.lexicon.vqaa.config import make_variant

    sizes = {m: (make_variant(f"size-{m}").global_codebook_size, make_variant(f"size-{m}").detail_codebook_size)
             for m in ("x0.25", "x0.5", "x1", "x2")}
    assert sizes == {"x0.25": (9, 48), "x0.5": (18, 96), "x1": (36, 192), "x2": (72, 384)}
    d = make_variant()
    assert (d.global_codebook_size, d.detail_codebook_size, d.num_detail_codes, d.code_dim) == (36, 192, 9, 512)
    assert d.gripper_embed_dim == 64 and d.euler_steps == 10 and d.use_v3a


# ----------------------------------------------------------------------------- masking
def _with_garbage_padding(batch, value):
    b = {k: (v.clone() if torch.is_tensor(v) else v) for k, v in batch.items()}
    pad = ~b["mask"]
    b["x"][pad] = value
    return b


@pytest.mark.parametrize("value", [1e4, float("nan")])
def test_padding_never_changes_outputs_or_losses(value):
    torch.manual_seed(0)
    model = VQAA(tiny_config("no-v3a"))
    batch = tiny_batch(n=6, min_len=5, max_len=14)
    assert (~batch["mask"]).any()
    garbage = _with_garbage_padding(batch, value)
    model.eval()
    a, b = model.quantize(batch["x"], batch["mask"]), model.quantize(garbage["x"], garbage["mask"])
    assert torch.equal(a.global_idx, b.global_idx) and torch.equal(a.detail_idx, b.detail_idx)
    assert torch.allclose(a.encoder.u_global, b.encoder.u_global, atol=1e-6)
    assert torch.allclose(a.encoder.u_detail, b.encoder.u_detail, atol=1e-6)
    valid = batch["mask"]
    assert torch.allclose(a.encoder.H[valid], b.encoder.H[valid], atol=1e-6)
    ra = model.decode(a.z_global, a.z_detail, batch["mask"], generator=torch.Generator().manual_seed(0))
    rb = model.decode(b.z_global, b.z_detail, garbage["mask"], generator=torch.Generator().manual_seed(0))
    assert torch.allclose(ra["ee"], rb["ee"], atol=1e-5)
    model.train()
    model(batch)  # the first training forward initializes the codebooks from the data
    torch.manual_seed(3)
    la = model(batch)
    torch.manual_seed(3)
    lb = model(garbage)
    for k in la:
        assert torch.allclose(la[k], lb[k], atol=1e-5), k


def test_each_segment_is_encoded_independently_of_the_batch_padding():
    torch.manual_seed(0)
    model = VQAA(tiny_config("no-v3a")).eval()
    batch = tiny_batch(n=4, min_len=6, max_len=14)
    full = model.quantize(batch["x"], batch["mask"])
    for i in range(4):
        n = int(batch["mask"][i].sum())
        alone = model.quantize(batch["x"][i:i + 1, :n], batch["mask"][i:i + 1, :n])
        assert torch.allclose(alone.encoder.u_global[0], full.encoder.u_global[i], atol=1e-5)
        assert torch.equal(alone.detail_idx[0], full.detail_idx[i])


def test_codebooks_get_no_weight_decay_and_their_own_learning_rate():
    from lexibench_plugins.lexicon.vqaa.train import build_optimizer

    cfg = tiny_config("no-v3a", codebook_lr_mult=5.0, weight_decay=0.1)
    model = VQAA(cfg)
    opt, _ = build_optimizer(model, cfg)
    books = {id(model.global_vq.codebook), id(model.detail_vq.codebook)}
    groups = [g for g in opt.param_groups if any(id(p) in books for p in g["params"])]
    assert len(groups) == 1 and groups[0]["weight_decay"] == 0.0 and groups[0]["initial_lr"] == 5.0 * cfg.lr
    assert sum(len(g["params"]) for g in opt.param_groups) == len([p for p in model.parameters() if p.requires_grad])


def test_code_norm_fixes_the_scale_of_the_code_features():
    model = VQAA(tiny_config("no-v3a", code_norm=True)).eval()
    enc = model.encoder(*(lambda b: (b["x"] * 50, b["mask"]))(tiny_batch()))
    assert torch.allclose(enc.u_global.mean(-1), torch.zeros(6), atol=1e-4)
    assert torch.allclose(enc.u_detail.std(-1, unbiased=False), torch.ones(6, 3), atol=1e-2)

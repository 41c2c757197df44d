"""TG-DT's model pieces against hand computations on tiny tensors (no pretrained encoder needed)."""

import math

import pytest
import torch
import torch.nn.functional as F

from tgdt.model.tgdt import TGDT, TGDTConfig, albef_contrastive, hard_negatives, masked_action_mse

TINY = TGDTConfig(state_dim=3, act_dim=2, text_width=8, context_length=4, width=16, layers=2, heads=2,
                  dropout=0.0, embed_dim=8, queue_size=6)


def _batch(b=4, k=4, seed=0):
    g = torch.Generator().manual_seed(seed)
    return {
        "states": torch.randn(b, k, 3, generator=g),
        "actions": torch.rand(b, k, 2, generator=g) * 2 - 1,
        "returns_to_go": torch.randn(b, k, 1, generator=g),
        "timesteps": torch.arange(k).repeat(b, 1),
        "mask": torch.ones(b, k, dtype=torch.bool),
        "task": torch.tensor([0, 1, 2, 0][:b]),
        "description": [f"text {i}" for i in range(b)],
    }


def test_masked_action_mse_counts_real_steps_only():
    predicted = torch.tensor([[[1.0, 1.0], [9.0, 9.0]], [[0.0, 2.0], [0.0, 0.0]]])
    target = torch.zeros(2, 2, 2)
    mask = torch.tensor([[True, False], [True, True]])
    # real steps: (1,1) -> 1, (0,2) -> 2, (0,0) -> 0; padded (9,9) ignored
    assert masked_action_mse(predicted, target, mask).item() == pytest.approx((1 + 2 + 0) / 3)


def test_albef_contrastive_matches_a_hand_computation():
    g = torch.Generator().manual_seed(1)
    b, q, e, temp, alpha = 2, 1, 3, 0.5, 0.4
    bf, tf, bfm, tfm = (F.normalize(torch.randn(b, e, generator=g), dim=1) for _ in range(4))
    text_queue, behaviour_queue = F.normalize(torch.randn(e, q, generator=g), dim=0), F.normalize(torch.randn(e, q, generator=g), dim=0)
    text_all, behaviour_all = torch.cat([tfm.t(), text_queue], 1), torch.cat([bfm.t(), behaviour_queue], 1)
    positives = torch.tensor([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    loss, _ = albef_contrastive(bf, tf, bfm, tfm, text_all, behaviour_all, positives, temp, alpha)

    def direction(query, query_m, keys):
        total = 0.0
        for i in range(b):
            logits = [float(query[i] @ keys[:, j]) / temp for j in range(b + q)]
            logits_m = [float(query_m[i] @ keys[:, j]) / temp for j in range(b + q)]
            log_p = [x - math.log(sum(math.exp(y) for y in logits)) for x in logits]
            p_m = [math.exp(x) / sum(math.exp(y) for y in logits_m) for x in logits_m]
            targets = [alpha * p_m[j] + (1 - alpha) * float(positives[i, j]) for j in range(b + q)]
            total += -sum(t * lp for t, lp in zip(targets, log_p))
        return total / b

    expected = (direction(bf, bfm, text_all) + direction(tf, tfm, behaviour_all)) / 2
    assert loss.item() == pytest.approx(expected, rel=1e-5)


def test_hard_negatives_come_from_other_tasks():
    tasks = torch.tensor([0, 0, 1, 2, 2])
    sim = torch.randn(5, 5)
    sim[0, 1] = 50.0  # the most similar column is the same task: it must never be drawn
    for _ in range(50):
        picked = hard_negatives(sim, tasks)
        assert torch.all(tasks[picked] != tasks)
    # a batch of one task falls back to any other sample, never the sample itself
    picked = hard_negatives(torch.randn(3, 3), torch.tensor([4, 4, 4]))
    assert torch.all(picked != torch.arange(3))


def test_tbm_loss_is_the_bce_of_one_positive_and_three_negatives_per_sample(monkeypatch):
    torch.manual_seed(0)
    model = TGDT(TINY)
    batch = _batch()
    seen = {}

    def fake_match(behaviour, behaviour_mask, text, text_mask):
        seen["n"] = behaviour.shape[0]
        return torch.arange(behaviour.shape[0], dtype=torch.float32) - 6.0

    monkeypatch.setattr(model, "match", fake_match)
    behaviour, _ = model.encoders.encode_behaviour(batch)
    text, text_mask = torch.randn(4, 5, 16), torch.ones(4, 5, dtype=torch.bool)
    loss, accuracy = model.tbm_loss(batch, behaviour, text, text_mask, torch.randn(4, 3, 16), torch.ones(4, 3, dtype=torch.bool), torch.randn(4, 4))
    logits = torch.arange(16.0) - 6.0
    labels = torch.tensor([1.0] * 4 + [0.0] * 12)
    expected = sum(-(y * math.log(torch.sigmoid(x)) + (1 - y) * math.log(1 - torch.sigmoid(x))) for x, y in zip(logits, labels)) / 16
    assert seen["n"] == 16
    assert loss.item() == pytest.approx(float(expected), rel=1e-5)
    assert accuracy.item() == pytest.approx(((logits > 0).float() == labels).float().mean().item())


def test_momentum_update_is_an_ema_and_momentum_weights_are_not_optimised():
    model = TGDT(TINY)
    online = [p.detach().clone() for p in model.encoders.parameters()]
    with torch.no_grad():
        for p in model.encoders.parameters():
            p.add_(1.0)
    before = [p.clone() for p in model.encoders_m.parameters()]
    model.momentum_update()
    m = TINY.momentum
    for p_m, p0, p_before in zip(model.encoders_m.parameters(), online, before):
        torch.testing.assert_close(p_m, m * p_before + (1 - m) * (p0 + 1.0))
    assert all(not p.requires_grad for p in model.encoders_m.parameters())
    optimised = {id(p) for p in model.optimised_parameters()}
    assert not optimised & {id(p) for p in model.encoders_m.parameters()}


def test_sharing_text_behaviour_ffn_and_decoder_cross_attention():
    model = TGDT(TINY)
    for i in range(TINY.layers):
        ffn = model.encoders.ffn[i]
        assert model.encoders.text_blocks[i].ffn is ffn and model.encoders.behaviour_blocks[i].ffn is ffn
        assert model.match_blocks[i].ffn is ffn and model.decoder_blocks[i].ffn is ffn
        assert model.decoder_blocks[i].cross is model.match_blocks[i].cross
        assert model.decoder_blocks[i].self_attn is not model.match_blocks[i].self_attn
        # the momentum copy shares within itself, not with the online encoders
        assert model.encoders_m.text_blocks[i].ffn is model.encoders_m.behaviour_blocks[i].ffn
        assert model.encoders_m.ffn[i] is not ffn


@pytest.mark.parametrize("with_text", [True, False])
def test_decoder_is_causal(with_text):
    torch.manual_seed(0)
    model = TGDT(TINY).eval()
    for p in model.parameters():  # weights of a trained scale: a leak must not hide under the tolerance
        p.data.normal_(0, 0.5)
    batch = _batch()
    text, text_mask = (torch.randn(4, 5, 16), torch.ones(4, 5, dtype=torch.bool)) if with_text else (None, None)
    base = model.decode(batch, text, text_mask)
    for step in range(1, 4):
        for key in ("states", "actions", "returns_to_go"):
            changed = {**batch, key: batch[key].clone()}
            changed[key][:, step] += 5.0
            out = model.decode(changed, text, text_mask)
            # the action of step t is read at its state token: it sees R_t and s_t, never a_t or later
            last_unchanged = step if key == "actions" else step - 1
            assert torch.equal(out[:, : last_unchanged + 1], base[:, : last_unchanged + 1]), (key, step)
            if last_unchanged + 1 < 4:  # and what comes after does see it
                assert not torch.allclose(out[:, last_unchanged + 1 :], base[:, last_unchanged + 1 :])


def test_forward_gives_every_loss_and_the_text_off_control_ignores_text():
    torch.manual_seed(0)
    model = TGDT(TINY)
    batch = _batch()
    ts, tm = torch.randn(6, 5, 8), torch.ones(6, 5, dtype=torch.bool)  # 4 descriptions + 2 other-return ones
    out = model(batch, ts, tm, torch.arange(4), torch.tensor([4, 5, 4, 5]))
    assert {"loss_tbc", "loss_tbm", "loss_dt", "tbm_accuracy", "recall_t2b"} <= set(out)
    sum(out[k] for k in ("loss_tbc", "loss_tbm", "loss_dt")).backward()
    assert model.encoders.ffn[0].net[0].weight.grad is not None
    model.eval()
    off_a = model(batch, ts, tm, use_tbc=False, use_tbm=False, use_text=False)["loss_dt"]
    off_b = model(batch, torch.randn(4, 5, 8), tm, use_tbc=False, use_tbm=False, use_text=False)["loss_dt"]
    assert off_a.item() == off_b.item()


def test_distinct_texts_with_an_index_give_the_losses_of_one_text_per_sample():
    import copy

    torch.manual_seed(0)
    model = TGDT(TINY).eval()
    batch = _batch()
    pool, pool_mask = torch.randn(3, 5, 8), torch.ones(3, 5, dtype=torch.bool)
    pool_mask[1, 3:] = False
    index, negative = torch.tensor([0, 1, 1, 2]), torch.tensor([2, 0, 0, 1])
    torch.manual_seed(1)
    deduplicated = copy.deepcopy(model)(batch, pool, pool_mask, index, negative)
    per_sample = torch.cat([pool[index], pool[negative]]), torch.cat([pool_mask[index], pool_mask[negative]])
    torch.manual_seed(1)
    repeated = copy.deepcopy(model)(batch, *per_sample, torch.arange(4), torch.arange(4, 8))
    for name in ("loss_tbc", "loss_tbm", "loss_dt"):
        assert deduplicated[name].item() == pytest.approx(repeated[name].item(), rel=1e-5), name


def test_tbm_anchors_build_four_pairs_around_each_chosen_sample(monkeypatch):
    import dataclasses

    torch.manual_seed(0)
    model = TGDT(dataclasses.replace(TINY, tbm_anchors=2))
    batch = _batch()
    seen = {}

    def fake_match(behaviour, behaviour_mask, text, text_mask):
        seen["behaviour"], seen["text"] = behaviour, text
        return torch.zeros(behaviour.shape[0])

    monkeypatch.setattr(model, "match", fake_match)
    behaviour, _ = model.encoders.encode_behaviour(batch)
    text = torch.randn(4, 5, 16)
    negative = torch.randn(4, 5, 16)
    mask = torch.ones(4, 5, dtype=torch.bool)
    loss, _ = model.tbm_loss(batch, behaviour, text, mask, negative, mask, torch.randn(4, 4))
    assert seen["behaviour"].shape[0] == 8  # 2 anchors x (matched, other-task text, same-task text, other behaviour)
    anchors = [int(torch.nonzero((text == seen["text"][i]).all(-1).all(-1))[0]) for i in range(2)]
    for i, a in enumerate(anchors):
        assert torch.equal(seen["behaviour"][i], behaviour[a]) and torch.equal(seen["text"][4 + i], negative[a])
        assert torch.equal(seen["text"][6 + i], text[a]) and not torch.equal(seen["behaviour"][6 + i], behaviour[a])
    assert loss.item() == pytest.approx(math.log(2))  # zero logits: BCE log 2 whatever the labels

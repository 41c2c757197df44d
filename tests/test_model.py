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
        picked, valid = hard_negatives(sim, tasks)
        assert torch.all(tasks[picked] != tasks) and valid.all()
    # a batch of one task has no other-task negative: flagged, never a same-task sample passed off as one
    picked, valid = hard_negatives(torch.randn(3, 3), torch.tensor([4, 4, 4]))
    assert not valid.any() and torch.equal(picked, torch.arange(3))


def _texts(model, text, negative, mask=None, negative_mask=None):
    """A memory of 4 descriptions (rows 0-3) and their same-task negatives (rows 4-7): (memory, negative rows)."""
    mask = torch.ones(text.shape[:2], dtype=torch.bool) if mask is None else mask
    negative_mask = torch.ones(negative.shape[:2], dtype=torch.bool) if negative_mask is None else negative_mask
    length = max(text.shape[1], negative.shape[1])
    pad = lambda x, m: (F.pad(x, (0, 0, 0, length - x.shape[1])), F.pad(m, (0, length - m.shape[1])))  # noqa: E731
    (t, tm), (n, nm) = pad(text, mask), pad(negative, negative_mask)
    memory = model.text_memory(torch.cat([t, n]), torch.cat([tm, nm]), torch.arange(len(text)))
    return memory, torch.arange(len(text), len(text) + len(negative))


def _bce(logits, labels):
    return [-(y * math.log(torch.sigmoid(x)) + (1 - y) * math.log(1 - torch.sigmoid(x))) for x, y in zip(logits, labels)]


def test_tbm_loss_is_the_bce_of_one_positive_and_three_negatives_per_sample(monkeypatch):
    torch.manual_seed(0)
    model = TGDT(TINY)
    batch = _batch()
    seen = {}
    logits = torch.tensor([3.0, -1.0, 0.5, 2.0,  -2.0, 1.0, -4.0, 2.5,  1.0, -0.5, -3.0, 0.0,  -1.0, -2.0, 4.0, -6.0])

    def fake_match(tokens, behaviour_mask, texts):
        seen["n"] = tokens.shape[0]
        return logits.clone()

    monkeypatch.setattr(model, "match", fake_match)
    loss, metrics = model.tbm_loss(batch, *_texts(model, torch.randn(4, 5, 16), torch.randn(4, 3, 16)), torch.randn(4, 4))
    labels = [1.0] * 4 + [0.0] * 12
    assert seen["n"] == 16
    assert loss.item() == pytest.approx(float(sum(_bce(logits, labels)) / 16), rel=1e-5)
    assert metrics["tbm_accuracy"].item() == pytest.approx(((logits > 0).float() == torch.tensor(labels)).float().mean().item())
    matched, rows = logits[:4], logits.view(4, 4)
    # per pair type: accuracy at logit 0, and how often the matched pair outranks that negative (chance 0.5)
    assert metrics["tbm_accuracy_matched"].item() == pytest.approx(0.75)  # 3.0, 0.5 and 2.0 are > 0, -1.0 is not
    for row, name in enumerate(("other_task_text", "same_task_text", "other_task_behaviour"), start=1):
        assert metrics[f"tbm_accuracy_{name}"].item() == pytest.approx((rows[row] <= 0).float().mean().item())
        assert metrics[f"tbm_rank_{name}"].item() == pytest.approx((matched > rows[row]).float().mean().item())
    assert metrics["tbm_loss_prior"].item() == pytest.approx(-(0.25 * math.log(0.25) + 0.75 * math.log(0.75)))


def test_tbm_ranking_accuracy_is_at_chance_for_a_matcher_that_only_learned_the_prior(monkeypatch):
    model = TGDT(TINY)
    monkeypatch.setattr(model, "match", lambda tokens, *a: torch.full((tokens.shape[0],), -1.1))  # logit of 1/4
    text = torch.randn(4, 5, 16)
    loss, metrics = model.tbm_loss(_batch(), *_texts(model, text, text), torch.randn(4, 4))
    assert metrics["tbm_accuracy"].item() == pytest.approx(0.75)  # what the old single accuracy read as "fine"
    assert loss.item() == pytest.approx(metrics["tbm_loss_prior"].item(), abs=1e-3)
    assert all(metrics[f"tbm_rank_{t}"].item() == 0.0 for t in ("other_task_text", "same_task_text", "other_task_behaviour"))


def test_tbm_leaves_out_other_task_pairs_when_the_batch_has_one_task(monkeypatch):
    model = TGDT(TINY)
    batch = {**_batch(), "task": torch.tensor([3, 3, 3, 3])}
    logits = torch.arange(16.0) / 4 - 2
    monkeypatch.setattr(model, "match", lambda *a: logits.clone())
    text = torch.randn(4, 5, 16)
    loss, _ = model.tbm_loss(batch, *_texts(model, text, text), torch.randn(4, 4))
    kept = list(logits[:4]) + list(logits[8:12])  # matched and same-task rows only
    assert loss.item() == pytest.approx(float(sum(_bce(kept, [1.0] * 4 + [0.0] * 4)) / 8), rel=1e-5)


def test_text_behaviour_encoder_reads_the_raw_behaviour_embeddings(monkeypatch):
    """BLIP's sharing: the matcher gets [CLS] + token embeddings, not the behaviour encoder's output."""
    torch.manual_seed(0)
    model = TGDT(TINY).eval()
    batch = _batch()
    seen = {}
    def fake_match(tokens, *rest):
        seen["x"] = tokens
        return torch.zeros(tokens.shape[0])

    monkeypatch.setattr(model, "match", fake_match)
    text = torch.randn(4, 5, 16)
    model.tbm_loss(batch, *_texts(model, text, text), torch.randn(4, 4))
    raw, _ = model.encoders.behaviour_input(batch)
    encoded, _ = model.encoders.encode_behaviour(batch)
    assert torch.equal(seen["x"][:4], raw) and not torch.allclose(seen["x"][:4], encoded)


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
    from tgdt.model.lightning import decay_groups

    optimised = {id(p) for group in decay_groups(model) for p in group}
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
    model.eval()
    off_a = model(batch, ts, tm, use_tbc=False, use_tbm=False, use_text=False)["loss_dt"]
    off_b = model(batch, torch.randn(4, 5, 8), tm, use_tbc=False, use_tbm=False, use_text=False)["loss_dt"]
    assert off_a.item() == off_b.item()


ALIGNMENT_ONLY = ("match_head.weight", "encoders.text_proj.weight", "encoders.behaviour_proj.weight", "log_temperature")


@pytest.mark.parametrize("losses", [("loss_tbc",), ("loss_tbm",), ("loss_dt",)])
def test_alignment_heads_learn_from_tbc_and_tbm_and_not_from_the_dt_loss(losses):
    """The DT loss alone moves the FFN and decoder; only TBC / TBM reach these (a test TBC/TBM can fail)."""
    torch.manual_seed(0)
    model = TGDT(TINY)
    ts, tm = torch.randn(6, 5, 8), torch.ones(6, 5, dtype=torch.bool)
    out = model(_batch(), ts, tm, torch.arange(4), torch.tensor([4, 5, 4, 5]))
    sum(out[k] for k in losses).backward()
    params = dict(model.named_parameters())
    grads = {n: params[n].grad for n in ALIGNMENT_ONLY}
    reached = {n for n, g in grads.items() if g is not None and g.abs().sum() > 0}
    if losses == ("loss_tbc",):
        assert reached == {"encoders.text_proj.weight", "encoders.behaviour_proj.weight", "log_temperature"}
    elif losses == ("loss_tbm",):
        assert reached == {"match_head.weight"}
        assert model.cross[0].q.weight.grad.abs().sum() > 0  # through the cross-attention to the text
    else:
        assert reached == set()


def test_forward_in_eval_mode_changes_no_state():
    """Evaluating the losses (eval mode) must not move the momentum encoders, queues or temperature."""
    torch.manual_seed(0)
    model = TGDT(TINY)
    with torch.no_grad():
        model.log_temperature.fill_(math.log(5.0))  # outside the clamp range: a clamp would change it
        for p in model.encoders.parameters():
            p.add_(0.1)  # online != momentum, so an EMA step would move the momentum copy
    model.eval()
    before = {k: v.clone() for k, v in model.state_dict().items()}
    ts, tm = torch.randn(6, 5, 8), torch.ones(6, 5, dtype=torch.bool)
    with torch.no_grad():
        model(_batch(), ts, tm, torch.arange(4), torch.tensor([4, 5, 4, 5]))
    changed = [k for k, v in model.state_dict().items() if not torch.equal(v, before[k])]
    assert changed == []
    model.train()
    model(_batch(), ts, tm, torch.arange(4), torch.tensor([4, 5, 4, 5]))
    changed = {k for k, v in model.state_dict().items() if not torch.equal(v, before[k])}
    assert {"queue_ptr", "text_queue", "log_temperature"} <= changed and any(k.startswith("encoders_m.") for k in changed)


def test_weight_decay_applies_to_linear_weights_only():
    from tgdt.model.lightning import decay_groups

    model = TGDT(TINY)
    decay, no_decay = decay_groups(model)
    names = {id(p): n for n, p in model.named_parameters()}
    decayed = {names[id(p)] for p in decay}
    kept = {names[id(p)] for p in no_decay}
    assert "encoders.text_in.weight" in decayed and "match_head.weight" in decayed and "cross.0.q.weight" in decayed
    assert {"log_temperature", "encoders.cls", "encoders.tokens.timestep.weight", "encoders.text_norm.weight",
            "encoders.text_in.bias"} <= kept
    assert all(n.endswith("weight") and "norm" not in n and "timestep" not in n for n in decayed)
    # every trainable parameter exactly once; the momentum encoders never
    trainable = {id(p) for p in model.parameters() if p.requires_grad}
    assert len(decay) + len(no_decay) == len(trainable) == len({id(p) for p in decay + no_decay})
    assert not any(names[id(p)].startswith("encoders_m.") for p in decay + no_decay)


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
    logits = torch.tensor([2.0, -1.0, 0.5, 1.5, -3.0, 0.25, -0.5, 1.0])

    def fake_match(tokens, behaviour_mask, texts):
        seen["behaviour"], seen["text"] = tokens, texts.index  # rows 0-3 descriptions, 4-7 negatives
        return logits.clone()

    monkeypatch.setattr(model, "match", fake_match)
    behaviour, _ = model.encoders.behaviour_input(batch)
    loss, _ = model.tbm_loss(batch, *_texts(model, torch.randn(4, 5, 16), torch.randn(4, 5, 16)), torch.randn(4, 4))
    assert seen["behaviour"].shape[0] == 8  # 2 anchors x (matched, other-task text, same-task text, other behaviour)
    anchors = [int(seen["text"][i]) for i in range(2)]  # the matched pairs read the anchors' own descriptions
    for i, a in enumerate(anchors):
        assert torch.equal(seen["behaviour"][i], behaviour[a]) and int(seen["text"][4 + i]) == 4 + a
        assert int(seen["text"][6 + i]) == a and not torch.equal(seen["behaviour"][6 + i], behaviour[a])
        assert batch["task"][int(seen["text"][2 + i])] != batch["task"][a]  # the other-task text
    # the first two pairs are the matched ones (label 1), the other six mismatched (label 0)
    assert loss.item() == pytest.approx(float(sum(_bce(logits, [1.0] * 2 + [0.0] * 6)) / 8), rel=1e-5)


def test_negatives_of_the_anchors_only_give_the_losses_of_every_samples_negatives(monkeypatch):
    """model_step encodes only TBM's anchors' same-task negatives: the same losses as encoding all of them."""
    import copy
    import dataclasses

    torch.manual_seed(0)
    model = TGDT(dataclasses.replace(TINY, tbm_anchors=2)).eval()
    fixed = torch.tensor([3, 1])
    monkeypatch.setattr(TGDT, "tbm_anchor_indices", lambda self, b, device=None: fixed)
    batch = _batch()
    pool, pool_mask = torch.randn(8, 5, 8), torch.ones(8, 5, dtype=torch.bool)
    every = torch.tensor([4, 5, 6, 7])  # each sample's negative
    torch.manual_seed(1)
    full = copy.deepcopy(model)(batch, pool, pool_mask, torch.arange(4), every)
    torch.manual_seed(1)
    only = copy.deepcopy(model)(batch, pool, pool_mask, torch.arange(4), every[fixed], fixed)
    for name in ("loss_tbc", "loss_tbm", "loss_dt", "tbm_rank_same_task_text"):
        assert only[name].item() == pytest.approx(full[name].item(), rel=1e-6), name
    torch.manual_seed(1)
    wrong = copy.deepcopy(model)(batch, pool, pool_mask, torch.arange(4), every[torch.tensor([0, 2])], fixed)
    assert wrong["loss_tbm"].item() != pytest.approx(full["loss_tbm"].item(), rel=1e-6)  # misaligned: it shows


def test_text_summary_feeds_the_texts_cls_token_to_every_decoder_token():
    """cfg.text_summary: the decoder's actions move with the text's [CLS] token alone, and the DT loss trains the path."""
    from dataclasses import replace

    torch.manual_seed(0)
    model = TGDT(replace(TINY, text_summary=True)).eval()
    batch = _batch()
    text, text_mask = torch.randn(4, 5, 16), torch.ones(4, 5, dtype=torch.bool)
    text_mask[:, 0] = False  # [CLS] is no key of the cross-attention: only the summary can carry it
    base = model.decode(batch, text, text_mask)
    changed = text.clone()
    changed[:, 0] += 3.0
    assert not torch.allclose(model.decode(batch, changed, text_mask), base)  # every step sees it
    assert not torch.allclose(model.decode(batch, changed, text_mask)[:, 0], base[:, 0])
    # the rollout path (keys, values and summary gathered once per episode) gives the same actions
    memory = model.text_memory(text[:2], text_mask[:2], torch.tensor([1, 0, 1, 1]))
    assert torch.allclose(model.decode(batch, memory.per_sample()), model.decode(batch, memory))
    off = TGDT(TINY).eval()  # the paper's decoder: no summary layer, [CLS] without a key is not read
    assert off.text_summary is None
    assert torch.equal(off.decode(batch, changed, text_mask), off.decode(batch, text, text_mask))
    model.train()
    ts, tm = torch.randn(6, 5, 8), torch.ones(6, 5, dtype=torch.bool)
    model(batch, ts, tm, torch.arange(4), torch.tensor([4, 5, 4, 5]))["loss_dt"].backward()
    assert model.text_summary.weight.grad.abs().sum() > 0


def test_own_decoder_tokens_are_trained_by_the_dt_loss_alone():
    """cfg.decoder_tokens "own": the decoder reads its own embeddings, which TBC and TBM never touch."""
    from dataclasses import replace

    torch.manual_seed(0)
    model = TGDT(replace(TINY, decoder_tokens="own")).train()
    assert model.decoder_tokens is not None and model.decoder_tokens is not model.encoders.tokens
    batch = _batch()
    ts, tm = torch.randn(6, 5, 8), torch.ones(6, 5, dtype=torch.bool)
    out = model(batch, ts, tm, torch.arange(4), torch.tensor([4, 5, 4, 5]))
    (out["loss_tbc"] + out["loss_tbm"]).backward(retain_graph=True)
    assert all(p.grad is None or not p.grad.any() for p in model.decoder_tokens.parameters())
    assert model.encoders.tokens.state.weight.grad.abs().sum() > 0  # the encoders' own do move
    model.zero_grad()
    out["loss_dt"].backward()
    assert model.decoder_tokens.state.weight.grad.abs().sum() > 0
    assert model.encoders.tokens.state.weight.grad is None or not model.encoders.tokens.state.weight.grad.any()
    # the decoder's actions follow its own embeddings, not the encoders'
    model.eval()
    text, text_mask = torch.randn(4, 5, 16), torch.ones(4, 5, dtype=torch.bool)
    base = model.decode(batch, text, text_mask)
    with torch.no_grad():
        model.encoders.tokens.state.weight.add_(1.0)
    assert torch.equal(model.decode(batch, text, text_mask), base)
    with torch.no_grad():
        model.decoder_tokens.state.weight.add_(1.0)
    assert not torch.allclose(model.decode(batch, text, text_mask), base)
    shared = TGDT(TINY)  # the default: one set of embeddings, as before (checkpoints keep their keys)
    assert shared.decoder_tokens is None
    assert not any(k.startswith("decoder_tokens") for k in shared.state_dict())
    with pytest.raises(ValueError, match="decoder_tokens must be 'shared' or 'own', got 'mine'"):
        TGDT(replace(TINY, decoder_tokens="mine"))


def test_tbc_positives_are_the_trajectory_whatever_sentence_reads_it(monkeypatch):
    """Two phrasings of one trajectory are positives of each other in TBC, not negatives."""
    import tgdt.model.tgdt as tgdt_module

    seen = {}
    real = tgdt_module.albef_contrastive

    def spy(*args):
        seen["positives"] = args[6]
        return real(*args)

    monkeypatch.setattr(tgdt_module, "albef_contrastive", spy)
    torch.manual_seed(0)
    model = TGDT(TINY)
    batch = {**_batch(), "description": ["run at 1", "go 1 m/s", "text 2", "text 3"],
             "trajectory_description": ["trajectory A", "trajectory A", "trajectory B", "trajectory C"]}
    model(batch, torch.randn(6, 5, 8), torch.ones(6, 5, dtype=torch.bool), torch.arange(4), torch.tensor([4, 5, 4, 5]))
    in_batch = seen["positives"][:, :4]
    assert in_batch[0, 1] == in_batch[1, 0] == 0.5 and in_batch[0, 0] == 0.5  # samples 0 and 1 share the mass
    assert in_batch[2].tolist() == [0.0, 0.0, 1.0, 0.0]
    del batch["trajectory_description"]  # without the key: each distinct text is its own trajectory
    model(batch, torch.randn(6, 5, 8), torch.ones(6, 5, dtype=torch.bool), torch.arange(4), torch.tensor([4, 5, 4, 5]))
    assert seen["positives"][0, :4].tolist() == [1.0, 0.0, 0.0, 0.0]


def test_text_dropout_decodes_the_dropped_samples_with_no_text_and_the_others_with_theirs():
    """cfg.text_dropout: a dropped sample's actions are the text-off decoding, a kept one's its own text's."""
    from dataclasses import replace

    torch.manual_seed(0)
    model = TGDT(replace(TINY, dropout=0.0, attention_dropout=0.0, text_dropout=0.5))
    for p in model.parameters():
        p.data.normal_(0, 0.5)
    batch = _batch()
    text, text_mask = torch.randn(2, 5, 16), torch.ones(2, 5, dtype=torch.bool)
    memory = model.text_memory(text, text_mask, torch.tensor([0, 1, 1, 0]))
    with_text, without = model.decode(batch, memory), model.decode(batch, None)
    seen = set()
    for seed in range(8):
        torch.manual_seed(seed)
        drop = torch.rand(4) < 0.5
        torch.manual_seed(seed)
        out = model.decode_dropping_text(batch, memory)
        for i in range(4):
            expected = without[i] if drop[i] else with_text[i]
            assert torch.allclose(out[i], expected, atol=1e-6), (seed, i)
            seen.add(bool(drop[i]))
    assert seen == {True, False}
    # training uses it only when the rate is above 0: at 0 the loss is the plain decoder's
    ts, tm = torch.randn(6, 5, 8), torch.ones(6, 5, dtype=torch.bool)
    plain = TGDT(replace(TINY, dropout=0.0, attention_dropout=0.0))
    plain.load_state_dict(model.state_dict())
    torch.manual_seed(3)
    a = plain(batch, ts, tm, torch.arange(4), torch.tensor([4, 5, 4, 5]), use_tbc=False, use_tbm=False)["loss_dt"]
    torch.manual_seed(3)
    b = model.eval()(batch, ts, tm, torch.arange(4), torch.tensor([4, 5, 4, 5]), use_tbc=False, use_tbm=False)["loss_dt"]
    assert a.item() == pytest.approx(b.item(), rel=1e-6)  # evaluation never drops

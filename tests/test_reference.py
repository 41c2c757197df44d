"""TG-DT's fast paths compute what the plain implementation computed (recorded in tests/data/).

tests/data/record_reference.py ran the implementation before the speed-ups on seeded inputs; these
tests run today's code on the same inputs: the three losses and TBM's metrics, every gradient,
the queues, and the actions of a 200-step episode in 6 environments must agree to 1e-5.
"""

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

sys.path.insert(0, str(Path(__file__).parent / "data"))
import reference as ref

RECORDED = json.loads((Path(__file__).parent / "data" / "reference_tgdt.json").read_text())


@pytest.fixture(scope="module")
def trained_step():
    from tgdt.model.tgdt import TGDT

    model = TGDT(ref.config())
    ref.fill_weights(model)
    model.train()
    batch, text_states, text_mask, text_index, negative_index, anchors = ref.training_inputs()
    torch.manual_seed(123)
    out = model(batch, text_states, text_mask, text_index, negative_index, anchors)
    (out["loss_tbc"] + out["loss_tbm"] + out["loss_dt"]).backward()
    model.eval()
    with torch.no_grad():
        text_off = model(batch, None, None, use_tbc=False, use_tbm=False, use_text=False)["loss_dt"]
    return model, out, text_off


def test_training_losses_and_metrics_equal_the_recorded_ones(trained_step):
    _, out, text_off = trained_step
    recorded = RECORDED["training"]["outputs"]
    assert set(out) == set(recorded)
    for name, value in recorded.items():
        assert float(out[name].detach()) == pytest.approx(value, abs=1e-5), name
    assert float(text_off) == pytest.approx(RECORDED["training"]["text_off_loss_dt"], abs=1e-5)


def test_gradients_equal_the_recorded_ones(trained_step):
    model, _, _ = trained_step
    recorded = RECORDED["training"]["grad_norms"]
    grads = {n: float(p.grad.norm()) for n, p in model.named_parameters() if p.grad is not None}
    assert set(grads) == set(recorded)
    for name, value in recorded.items():
        assert grads[name] == pytest.approx(value, rel=1e-4, abs=1e-6), name


def test_queues_after_the_step_equal_the_recorded_ones(trained_step):
    model, _, _ = trained_step
    assert int(model.queue_ptr) == RECORDED["training"]["queue_ptr"]
    np.testing.assert_allclose(model.text_queue[:, :16].numpy(), RECORDED["training"]["text_queue_head"], atol=1e-5)
    np.testing.assert_allclose(model.behaviour_queue[:, :16].numpy(), RECORDED["training"]["behaviour_queue_head"], atol=1e-5)


def test_episode_actions_equal_the_recorded_ones():
    from tgdt.model.tgdt import TGDT
    from tgdt.policy import TGDTPolicy

    model = TGDT(ref.config())
    ref.fill_weights(model)
    observations, rewards, texts = ref.episode_inputs()
    policy = TGDTPolicy(ref.FakeModule(model), texts, [4.0, 6.0, 8.0, 5.0, 7.0, 9.0])
    recorded = np.asarray(RECORDED["episode_actions"])
    for t in range(len(observations)):
        action = policy.act(observations[t].numpy(), None if t == 0 else rewards[t - 1].numpy())
        np.testing.assert_allclose(action, recorded[t], atol=1e-5, err_msg=f"step {t}")


def test_episode_actions_decoded_in_chunks_equal_the_recorded_ones():
    from tgdt.model.tgdt import TGDT
    from tgdt.policy import TGDTPolicy

    model = TGDT(ref.config())
    ref.fill_weights(model)
    observations, rewards, texts = ref.episode_inputs()
    policy = TGDTPolicy(ref.FakeModule(model), texts, [4.0, 6.0, 8.0, 5.0, 7.0, 9.0])
    policy.chunk_size = 4  # the 6 environments as a chunk of 4 and one of 2
    recorded = np.asarray(RECORDED["episode_actions"])
    for t in range(len(observations)):
        action = policy.act(observations[t].numpy(), None if t == 0 else rewards[t - 1].numpy())
        np.testing.assert_allclose(action, recorded[t], atol=1e-5, err_msg=f"step {t}")

"""Record what TG-DT computes on tests/data/reference.py's inputs: python tests/data/record_reference.py

Run once, on the implementation the fast paths must equal (it was run at commit 821a4a9); writes
reference_tgdt.json beside this file: the training losses and metrics, every parameter's gradient
norm, the queues after the step, and the actions of a 200-step episode in 6 environments.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).parent))
import reference as ref


def record() -> dict:
    from tgdt.model.tgdt import TGDT
    from tgdt.policy import TGDTPolicy

    torch.set_num_threads(1)
    model = TGDT(ref.config())
    ref.fill_weights(model)
    model.train()
    batch, text_states, text_mask, text_index, negative_index, anchors = ref.training_inputs()
    torch.manual_seed(123)  # TBM's hard negatives are drawn
    out = model(batch, text_states, text_mask, text_index, negative_index, anchors)
    loss = out["loss_tbc"] + out["loss_tbm"] + out["loss_dt"]
    loss.backward()
    grads = {n: float(p.grad.norm()) for n, p in model.named_parameters() if p.grad is not None}
    model.eval()
    with torch.no_grad():
        text_off = model(batch, None, None, use_tbc=False, use_tbm=False, use_text=False)["loss_dt"]
    training = {
        "outputs": {k: float(v.detach()) for k, v in out.items()},
        "text_off_loss_dt": float(text_off),
        "grad_norms": grads,
        "queue_ptr": int(model.queue_ptr),
        "text_queue_head": model.text_queue[:, :16].tolist(),
        "behaviour_queue_head": model.behaviour_queue[:, :16].tolist(),
    }

    model = TGDT(ref.config())
    ref.fill_weights(model)
    observations, rewards, texts = ref.episode_inputs()
    policy = TGDTPolicy(ref.FakeModule(model), texts, [4.0, 6.0, 8.0, 5.0, 7.0, 9.0])
    actions = []
    for t in range(len(observations)):
        actions.append(policy.act(observations[t].numpy(), None if t == 0 else rewards[t - 1].numpy()).tolist())
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=False).stdout.strip()
    return {"commit": commit, "torch": torch.__version__, "training": training, "episode_actions": actions}


if __name__ == "__main__":
    path = Path(__file__).with_name("reference_tgdt.json")
    path.write_text(json.dumps(record()) + "\n")
    print("wrote", path)

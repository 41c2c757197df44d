"""Fixed inputs and weights for the equality tests of TG-DT's fast paths (tests/test_reference.py).

Everything is drawn from seeded generators (no stored tensors): the weights of every parameter
by its name, so the reference survives a reordering of modules, the batch, the text token
states and an episode's observations and rewards. ``record_reference.py`` ran this against the
implementation before the speed-ups (commit 821a4a9) and stored what it computed in
``reference_tgdt.json``; the tests compare today's code with it.
"""

from __future__ import annotations

import zlib

import torch

from tgdt.model.lightning import TGDTModule

WIDTH, LAYERS, HEADS, K, B, TEXT_WIDTH = 32, 2, 2, 20, 16, 384
STATE_DIM, ACT_DIM = 5, 3


def config(**changes):
    from tgdt.model.tgdt import TGDTConfig

    base = {"state_dim": STATE_DIM, "act_dim": ACT_DIM, "text_width": TEXT_WIDTH, "context_length": K, "width": WIDTH,
            "layers": LAYERS, "heads": HEADS, "dropout": 0.0, "attention_dropout": 0.0, "embed_dim": 16,
            "queue_size": 64, "tbm_anchors": 8}
    return TGDTConfig(**{**base, **changes})


@torch.no_grad()
def fill_weights(module: torch.nn.Module) -> None:
    """Every parameter and the queues from a generator seeded by its name, at a trained scale."""
    for name, p in list(module.named_parameters()) + [(n, b) for n, b in module.named_buffers() if "queue" in n and b.is_floating_point()]:
        g = torch.Generator().manual_seed(zlib.crc32(name.encode()))
        if name.endswith("log_temperature"):
            p.fill_(torch.tensor(0.1).log())
        elif "queue" in name:
            p.copy_(torch.nn.functional.normalize(torch.randn(p.shape, generator=g), dim=0))
        elif p.dim() >= 2:
            p.copy_(torch.randn(p.shape, generator=g) / p.shape[-1] ** 0.5)
        elif name.endswith("bias"):
            p.copy_(0.1 * torch.randn(p.shape, generator=g))
        else:  # LayerNorm gains, [CLS]
            p.copy_(1.0 + 0.1 * torch.randn(p.shape, generator=g))


def training_inputs():
    """A batch of 16 segments of 8 trajectories (4 tasks), some left-padded, and 12 distinct texts."""
    g = torch.Generator().manual_seed(0)
    mask = torch.ones(B, K, dtype=torch.bool)
    mask[3, :7] = False  # segments that start near an episode's end are left-padded
    mask[10, :15] = False
    traj = torch.arange(B) // 2  # 2 segments per trajectory
    batch = {
        "states": torch.randn(B, K, STATE_DIM, generator=g),
        "actions": torch.rand(B, K, ACT_DIM, generator=g) * 1.8 - 0.9,
        "returns_to_go": torch.randn(B, K, 1, generator=g),
        "timesteps": (torch.arange(K) + 10 * torch.arange(B)[:, None]),
        "mask": mask,
        "task": traj // 2,
        "description": [f"trajectory {int(t)}" for t in traj],
    }
    lengths = torch.randint(20, 31, (12,), generator=g)
    text_states = torch.randn(12, 30, TEXT_WIDTH, generator=g)
    text_mask = torch.arange(30)[None, :] < lengths[:, None]
    text_index = traj.clone()  # texts 0-7 are the descriptions, 8-11 other-return ones
    anchors = torch.tensor([0, 3, 5, 6, 9, 10, 12, 15])
    negative_index = torch.tensor([8, 8, 9, 9, 10, 10, 11, 11])
    return batch, text_states, text_mask, text_index, negative_index, anchors


def episode_inputs(steps: int = 200, envs: int = 6):
    """Observations and rewards of ``envs`` environments over ``steps`` steps (fed, not simulated)."""
    g = torch.Generator().manual_seed(1)
    observations = torch.randn(steps, envs, STATE_DIM, generator=g)
    rewards = torch.randn(steps, envs, generator=g)
    texts = [f"description {i % 3}" for i in range(envs)]  # 3 distinct texts, 2 environments each
    return observations, rewards, texts


class FixedTextEncoder(torch.nn.Module):
    """A stand-in for the frozen pretrained encoder: seeded token states per text (no MiniLM needed)."""

    width = TEXT_WIDTH
    frozen = True

    def __init__(self):
        super().__init__()
        self.dummy = torch.nn.Parameter(torch.zeros(1), requires_grad=False)

    def states(self, text: str):
        g = torch.Generator().manual_seed(zlib.crc32(text.encode()))
        n = 12 + zlib.crc32(text.encode()) % 10
        return torch.randn(n, TEXT_WIDTH, generator=g)

    def unique(self, *groups):
        distinct = sorted({t for group in groups for t in group})
        position = {t: i for i, t in enumerate(distinct)}
        rows = [self.states(t) for t in distinct]
        length = max(len(r) for r in rows)
        states = torch.zeros(len(rows), length, TEXT_WIDTH)
        mask = torch.zeros(len(rows), length, dtype=torch.bool)
        for i, r in enumerate(rows):
            states[i, : len(r)], mask[i, : len(r)] = r, True
        return states, mask, [torch.tensor([position[t] for t in group]) for group in groups]


class FakeModule(torch.nn.Module):
    """What TGDTPolicy reads of a TGDTModule: the model, its text encoder, hparams and evaluation context,
    and the module's own ``text_memory`` over them."""

    text_memory = TGDTModule.text_memory

    def __init__(self, model):
        super().__init__()
        from types import SimpleNamespace

        self.model, self.text_encoder = model, FixedTextEncoder()
        self.hparams = SimpleNamespace(text=True)
        self.evaluation_context = {
            "state_mean": [0.1] * STATE_DIM, "state_std": [0.9] * STATE_DIM, "rtg_scale": 10.0,
            "train_stats": {"0": {"expected_return": 5.0}, "1": {"expected_return": 7.0}},
        }

"""Language-conditioned behaviour cloning, BC-Z / BAKU style: a sentence embedding modulates an MLP policy.

The description's sentence embedding (the same frozen MiniLM as TG-DT, mean-pooled over its tokens
and L2-normalised, as sentence-transformers' all-MiniLM-L6-v2 pipeline does) conditions every hidden layer of an MLP over the current state
through FiLM, ``h = (1 + gamma) h + beta`` with (gamma, beta) a linear function of the embedding
(zero-initialised: training starts from the unconditioned policy). Trained with the action MSE on
every real step of the data module's segments; no return conditioning, no history.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn
from torchmetrics import MeanMetric

from tgdt.model.checks import text_cache_dir
from tgdt.model.layers import init_weights
from tgdt.model.text_encoder import DEFAULT_TEXT_ENCODER
from tgdt.model.tgdt import masked_action_mse
from tgdt.model.zero_shot import ZeroShotModule


@dataclass
class FiLMConfig:
    state_dim: int
    act_dim: int
    text_width: int = 384
    width: int = 256
    layers: int = 3
    dropout: float = 0.1
    context_length: int = 1  # what the policy keeps of the past: the current state only


class FiLMPolicy(nn.Module):
    def __init__(self, cfg: FiLMConfig):
        super().__init__()
        self.cfg = cfg
        w = cfg.width
        self.inp = nn.Linear(cfg.state_dim, w)
        self.hidden = nn.ModuleList(nn.Linear(w, w) for _ in range(cfg.layers))
        self.norms = nn.ModuleList(nn.LayerNorm(w) for _ in range(cfg.layers))
        self.film = nn.Linear(cfg.text_width, 2 * w * cfg.layers)
        self.drop = nn.Dropout(cfg.dropout)
        self.out = nn.Sequential(nn.Linear(w, cfg.act_dim), nn.Tanh())
        self.apply(init_weights)
        nn.init.zeros_(self.film.weight)

    def forward(self, states: torch.Tensor, text: torch.Tensor) -> torch.Tensor:
        """States (B, K, S) and sentence embeddings (B, D) -> actions (B, K, A)."""
        gamma, beta = self.film(text).view(len(text), 2, self.cfg.layers, 1, -1).unbind(1)  # (B, layers, 1, W) each
        h = torch.relu(self.inp(states))
        for i, (layer, norm) in enumerate(zip(self.hidden, self.norms)):
            h = norm(layer(h))
            h = torch.relu((1 + gamma[:, i]) * h + beta[:, i])
            h = self.drop(h)
        return self.out(h)


class LanguageBCModule(ZeroShotModule):
    def __init__(self, state_dim: int, act_dim: int, context_length: int = 20, width: int = 256, layers: int = 3,
                 dropout: float = 0.1, text_encoder: str = DEFAULT_TEXT_ENCODER, lr: float = 1e-4,
                 weight_decay: float = 1e-4, warmup_steps: int = 10_000, lr_schedule: str = "constant",
                 min_lr_ratio: float = 0.1, eval_episodes: int = 50, eval_seed: int = 0,
                 eval_max_envs: int | None = None, eval_precision: str = "32", eval_tasks: list[int] | None = None,
                 zero_shot_target: str = "expert_mean", ema_decay: float = 0.0):
        """
        Args:
            context_length: the data module's segment length (each real step is one training sample).
            width, layers, dropout: the MLP (BC-Z's FiLM ResNet is larger; this is TG-DT's size class).
            text_encoder: the frozen pretrained sentence encoder (TG-DT's default MiniLM).
            zero_shot_target: only what the test descriptions quote (BC has no return-to-go).
            The other options are TG-DT's of the same names (:class:`tgdt.model.lightning.TGDTModule`).
        """
        from tgdt.model.lightning import _build_text_encoder

        super().__init__()
        self.save_hyperparameters()
        self.text_encoder = _build_text_encoder(text_encoder, 0)
        self.model = FiLMPolicy(FiLMConfig(state_dim=state_dim, act_dim=act_dim, text_width=self.text_encoder.width,
                                           width=width, layers=layers, dropout=dropout))
        self.train_metrics = nn.ModuleDict({"loss_dt": MeanMetric()})

    def on_fit_start(self) -> None:
        datamodule = getattr(self.trainer, "datamodule", None)
        if hasattr(datamodule, "descriptions"):
            self.text_encoder.precompute(datamodule.descriptions(negatives=False), cache_dir=text_cache_dir())

    def sentence_embeddings(self, texts: list[str]) -> torch.Tensor:
        """(N, D) mean-pooled, unit-norm token states of the frozen text encoder, one row per text."""
        return self.text_encoder.sentence_embeddings(texts).to(self.device)

    def training_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        text = self.sentence_embeddings(batch["description"])
        loss = masked_action_mse(self.model(batch["states"], text), batch["actions"], batch["mask"])
        self.train_metrics["loss_dt"](loss.detach())
        self.log("train/loss_dt", self.train_metrics["loss_dt"], on_step=True, on_epoch=False, prog_bar=True,
                 batch_size=len(batch["states"]))
        return loss

    def make_policy(self, texts, target_returns):
        from tgdt.baselines.policy import LanguageBCPolicy

        return LanguageBCPolicy(self, texts, target_returns)

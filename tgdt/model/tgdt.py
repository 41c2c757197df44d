"""The Text-Guided Decision Transformer: text-behaviour alignment (TBC, TBM) and a text-conditioned decoder.

Reads top to bottom: config, the unimodal encoders (text layers over a frozen pretrained encoder,
a behaviour encoder over (return-to-go, state, action) tokens; they share their feed-forward
layers) and their momentum copy, then the text-behaviour encoder (behaviour self-attention +
cross-attention to the text) and the causal decoder that reuses its cross-attention and
feed-forward layers, then the three losses.

Shapes: B batch, K context steps, T = 3K behaviour tokens (+1 [CLS] in the encoders), L text
tokens, W model width, E shared embedding width, Q queue length.
"""

from __future__ import annotations

import copy
import math
import zlib
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from tgdt.model.layers import Attention, Block, FeedForward, init_weights


@dataclass
class TGDTConfig:
    state_dim: int
    act_dim: int
    text_width: int = 384  # width of the pretrained text encoder's token states (MiniLM: 384)
    context_length: int = 20  # K: steps per segment
    max_timestep: int = 1024  # size of the timestep embedding table (episodes are 200 steps)
    width: int = 128  # W
    layers: int = 3
    heads: int = 1
    dropout: float = 0.1  # on the residual stream (attention outputs and feed-forward), as the paper's 0.1
    # on the attention probabilities; GPT-2 (and so the paper) use the same 0.1. Random numbers are
    # slow on CPU (dropout over a tensor costs several matmuls of it), so conf/ sets 0 for 2 cores.
    attention_dropout: float = 0.1
    embed_dim: int = 128  # E: the shared text-behaviour space of TBC
    queue_size: int = 1024  # Q: momentum features kept for TBC's negatives (ALBEF keeps 57600 images)
    momentum: float = 0.995  # EMA rate of the momentum encoders
    distill_alpha: float = 0.4  # weight of the momentum encoders' soft targets in TBC (ALBEF's alpha)
    init_temperature: float = 0.07
    tbm_anchors: int = 0  # TBM's pairs are built around this many random samples of a batch (0: all of them)


class BehaviourTokens(nn.Module):
    """(rtg, state, action) per step -> 3 tokens per step, each with its step's timestep embedding."""

    def __init__(self, cfg: TGDTConfig):
        super().__init__()
        self.rtg = nn.Linear(1, cfg.width)
        self.state = nn.Linear(cfg.state_dim, cfg.width)
        self.action = nn.Linear(cfg.act_dim, cfg.width)
        self.timestep = nn.Embedding(cfg.max_timestep, cfg.width)
        self.norm = nn.LayerNorm(cfg.width)

    def forward(self, batch: dict) -> tuple[torch.Tensor, torch.Tensor]:
        b, k = batch["states"].shape[:2]
        time = self.timestep(batch["timesteps"].clamp(max=self.timestep.num_embeddings - 1))  # (B, K, W)
        tokens = torch.stack(
            [self.rtg(batch["returns_to_go"]) + time, self.state(batch["states"]) + time, self.action(batch["actions"]) + time],
            dim=2,
        ).reshape(b, 3 * k, -1)  # (B, 3K, W): R_1, s_1, a_1, R_2, ...
        mask = batch["mask"].repeat_interleave(3, dim=1)  # (B, 3K)
        return self.norm(tokens), mask


class UnimodalEncoders(nn.Module):
    """Text layers and behaviour encoder with shared feed-forward layers, plus their projections."""

    def __init__(self, cfg: TGDTConfig):
        super().__init__()
        w, d = cfg.width, cfg.dropout
        self.ffn = nn.ModuleList(FeedForward(w, d) for _ in range(cfg.layers))  # shared: text and behaviour
        self.text_in = nn.Linear(cfg.text_width, w)
        self.text_blocks = nn.ModuleList(Block(w, Attention(w, cfg.heads, cfg.attention_dropout), self.ffn[i], dropout=d) for i in range(cfg.layers))
        self.text_norm = nn.LayerNorm(w)
        self.tokens = BehaviourTokens(cfg)
        self.cls = nn.Parameter(torch.zeros(1, 1, w))
        self.behaviour_blocks = nn.ModuleList(
            Block(w, Attention(w, cfg.heads, cfg.attention_dropout), self.ffn[i], dropout=d) for i in range(cfg.layers)
        )
        self.behaviour_norm = nn.LayerNorm(w)
        self.text_proj = nn.Linear(w, cfg.embed_dim)
        self.behaviour_proj = nn.Linear(w, cfg.embed_dim)

    def encode_text(self, states: torch.Tensor, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Pretrained token states (B, L, D) -> text tokens (B, L, W) and the normalised [CLS] feature (B, E)."""
        x = self.text_in(states)
        for block in self.text_blocks:
            x = block(x, mask)
        x = self.text_norm(x)
        return x, F.normalize(self.text_proj(x[:, 0]), dim=-1)

    def behaviour_input(self, batch: dict) -> tuple[torch.Tensor, torch.Tensor]:
        tokens, mask = self.tokens(batch)
        cls = self.cls.expand(tokens.shape[0], -1, -1)
        return torch.cat([cls, tokens], 1), torch.cat([torch.ones_like(mask[:, :1]), mask], 1)  # (B, 1+3K, W)

    def encode_behaviour(self, batch: dict) -> tuple[torch.Tensor, torch.Tensor]:
        """Segment -> behaviour tokens (B, 1+3K, W) and the normalised [CLS] feature (B, E); bidirectional."""
        x, mask = self.behaviour_input(batch)
        for block in self.behaviour_blocks:
            x = block(x, mask)
        x = self.behaviour_norm(x)
        return x, F.normalize(self.behaviour_proj(x[:, 0]), dim=-1)


class TGDT(nn.Module):
    def __init__(self, cfg: TGDTConfig):
        super().__init__()
        self.cfg = cfg
        w, d = cfg.width, cfg.dropout
        self.encoders = UnimodalEncoders(cfg)
        self.cross = nn.ModuleList(Attention(w, cfg.heads, cfg.attention_dropout) for _ in range(cfg.layers))
        # text-behaviour encoder (TBM): the behaviour encoder's self-attention and FFN + cross-attention
        self.match_blocks = nn.ModuleList(
            Block(w, self.encoders.behaviour_blocks[i].self_attn, self.encoders.ffn[i], self.cross[i], dropout=d)
            for i in range(cfg.layers)
        )
        self.match_norm = nn.LayerNorm(w)
        self.match_head = nn.Linear(w, 1)
        # decoder: its own causal self-attention, the encoder's cross-attention and FFN
        self.decoder_blocks = nn.ModuleList(
            Block(w, Attention(w, cfg.heads, cfg.attention_dropout), self.encoders.ffn[i], self.cross[i], dropout=d) for i in range(cfg.layers)
        )
        self.decoder_norm = nn.LayerNorm(w)
        self.action_head = nn.Sequential(nn.Linear(w, cfg.act_dim), nn.Tanh())
        self.log_temperature = nn.Parameter(torch.tensor(cfg.init_temperature).log())
        self.apply(init_weights)

        # momentum encoders: an EMA copy, no gradients, never in the optimiser
        self.encoders_m = copy.deepcopy(self.encoders)
        for p in self.encoders_m.parameters():
            p.requires_grad_(False)
        self.register_buffer("text_queue", F.normalize(torch.randn(cfg.embed_dim, cfg.queue_size), dim=0))
        self.register_buffer("behaviour_queue", F.normalize(torch.randn(cfg.embed_dim, cfg.queue_size), dim=0))
        self.register_buffer("id_queue", torch.full((1, cfg.queue_size), -100, dtype=torch.long))  # -100: empty slot
        self.register_buffer("queue_ptr", torch.zeros(1, dtype=torch.long))

    @property
    def temperature(self) -> torch.Tensor:
        return self.log_temperature.exp()  # kept in [0.001, 0.5] by tbc_loss, as ALBEF clamps it

    # ---- decoder: actions ---------------------------------------------------------------------
    def decode(self, batch: dict, text: torch.Tensor | None, text_mask: torch.Tensor | None) -> torch.Tensor:
        """Predicted actions (B, K, A) from the state tokens; ``text`` None is the text-off control."""
        x, mask = self.encoders.tokens(batch)  # (B, 3K, W), no [CLS]
        for block in self.decoder_blocks:
            x = block(x, mask, text, text_mask, causal=True)
        x = self.decoder_norm(x)
        return self.action_head(x[:, 1::3])  # the state token of each step predicts its action

    # ---- the losses -------------------------------------------------------------------------
    def forward(
        self,
        batch: dict,
        text_states: torch.Tensor,  # (U, L, D) pretrained token states of the batch's U distinct texts
        text_mask: torch.Tensor,  # (U, L)
        text_index: torch.Tensor | None = None,  # (B,) each sample's description in text_states; None: U = B
        negative_index: torch.Tensor | None = None,  # (B,) or (n,) same-task negatives in text_states, for TBM
        anchors: torch.Tensor | None = None,  # (n,) TBM's anchor samples, negative_index then aligned with them
        use_tbc: bool = True,
        use_tbm: bool = True,
        use_text: bool = True,
    ) -> dict[str, torch.Tensor]:
        """Losses and metrics of one batch.

        The text layers run once per distinct text (U <= 2B): a batch holds several segments of
        each trajectory, and TBM's same-task negatives are other trajectories' descriptions.
        """
        out: dict[str, torch.Tensor] = {}
        if not use_text:  # the text-off control: no task information, no alignment losses
            out["loss_dt"] = masked_action_mse(self.decode(batch, None, None), batch["actions"], batch["mask"])
            return out
        if text_index is None:
            text_index = torch.arange(len(text_states), device=text_states.device)
        text_u, text_feat_u = self.encoders.encode_text(text_states, text_mask)  # (U, L, W), (U, E)
        text, text_feat, mask = text_u[text_index], text_feat_u[text_index], text_mask[text_index]
        if use_tbc or use_tbm:
            _, behaviour_feat = self.encoders.encode_behaviour(batch)
            ids = description_ids(batch["description"]).to(text_feat.device)
            sim_b2t = behaviour_feat @ text_feat.t() / self.temperature  # (B, B), in-batch, for TBM sampling
            if use_tbc:
                out["loss_tbc"], out["recall_t2b"] = self.tbc_loss(
                    batch, text_states, text_mask, text_index, behaviour_feat, text_feat, ids
                )
            if use_tbm:
                if negative_index is None:
                    raise ValueError("TBM needs negative_index: the same-task negative description of each sample")
                out["loss_tbm"], metrics = self.tbm_loss(
                    batch, text, mask, text_u[negative_index], text_mask[negative_index], sim_b2t, anchors
                )
                out.update(metrics)
        actions = self.decode(batch, text, mask)
        out["loss_dt"] = masked_action_mse(actions, batch["actions"], batch["mask"])
        return out

    def tbc_loss(self, batch, text_states, text_mask, text_index, behaviour_feat, text_feat, ids):
        """Eq. (1): symmetric InfoNCE over the batch and the queue, ALBEF soft targets from momentum features."""
        with torch.no_grad():
            if self.training:  # evaluation never moves the temperature, the EMA or the queues
                self.log_temperature.clamp_(math.log(0.001), math.log(0.5))
                self.momentum_update()
            # the momentum text features of the descriptions only (TBM's negatives need none)
            used, inverse = torch.unique(text_index, return_inverse=True)
            text_feat_m = self.encoders_m.encode_text(text_states[used], text_mask[used])[1][inverse]
            _, behaviour_feat_m = self.encoders_m.encode_behaviour(batch)
            text_all = torch.cat([text_feat_m.t(), self.text_queue.clone().detach()], 1)  # (E, B+Q)
            behaviour_all = torch.cat([behaviour_feat_m.t(), self.behaviour_queue.clone().detach()], 1)
            ids_all = torch.cat([ids[None, :], self.id_queue.clone().detach()], 1)  # (1, B+Q)
            positives = (ids[:, None] == ids_all).float()
            positives = positives / positives.sum(1, keepdim=True)  # a description's own pairs share the mass
        loss, _ = albef_contrastive(
            behaviour_feat, text_feat, behaviour_feat_m, text_feat_m, text_all, behaviour_all, positives,
            self.temperature, self.cfg.distill_alpha,
        )
        if self.training:
            self._enqueue(text_feat_m, behaviour_feat_m, ids)
        with torch.no_grad():  # text-to-behaviour retrieval in the batch: right if it finds a segment of its trajectory
            recall = (ids[(text_feat @ behaviour_feat.t()).argmax(1)] == ids).float().mean()
        return loss, recall

    def tbm_anchor_indices(self, b: int, device=None) -> torch.Tensor:
        """The samples TBM builds its pairs around: all ``b``, or ``cfg.tbm_anchors`` random ones."""
        if 0 < self.cfg.tbm_anchors < b:
            return torch.randperm(b, device=device)[: self.cfg.tbm_anchors]
        return torch.arange(b, device=device)

    def tbm_loss(self, batch, text, text_mask, negative, negative_mask, sim_b2t, anchors=None):
        """Eq. (2): matched / mismatched BCE of the text-behaviour encoder, with hard negatives.

        Per anchor sample i, four pairs: (b_i, t_i) matched; mismatched (b_i, another task's text
        drawn by similarity), (b_i, the same task's description of a visibly different return),
        (another task's behaviour drawn by similarity, t_i). Anchors are every sample, or
        ``cfg.tbm_anchors`` random ones: the pairs cost four encoder passes per anchor. An anchor
        with no other task in the batch has no other-task pairs (they are left out of the loss).
        ``negative`` holds each sample's same-task negative text, or only the anchors' when
        ``anchors`` is given (so the text layers need not run on the other samples' negatives).

        Returns the loss and its metrics: accuracy overall and per pair type (at logit 0), and per
        negative type the ranking accuracy P(logit of the matched pair > logit of that negative) of
        the same anchor, whose chance level is 0.5 whatever the label prior (accuracy alone cannot
        tell "learned" from "always says mismatched": both give 0.75 on 1:3 labels).
        """
        b = batch["states"].shape[0]
        tasks = batch["task"].to(text.device)
        text_for_b, text_valid = hard_negatives(sim_b2t, tasks)  # (B,), drawn over the whole batch
        behaviour_for_t, behaviour_valid = hard_negatives(sim_b2t.t(), tasks)
        if anchors is None:  # negatives are given per sample: take the anchors' own
            anchors = self.tbm_anchor_indices(b, text.device)
            negative, negative_mask = negative[anchors], negative_mask[anchors]
        n = len(anchors)
        tokens, behaviour_mask = self.encoders.behaviour_input(batch)  # raw embeddings, as BLIP (see match)
        length = max(text.shape[1], negative.shape[1])

        def pad(x, m):
            return F.pad(x, (0, 0, 0, length - x.shape[1])), F.pad(m, (0, length - m.shape[1]))

        own, other = anchors, text_for_b[anchors]
        texts = [pad(text[own], text_mask[own]), pad(text[other], text_mask[other]),
                 pad(negative, negative_mask), pad(text[own], text_mask[own])]
        partners = torch.cat([own, own, own, behaviour_for_t[anchors]])
        logits = self.match(
            tokens[partners],  # (4n, 1+3K, W)
            behaviour_mask[partners],
            torch.cat([t for t, _ in texts]),
            torch.cat([m for _, m in texts]),
        ).float().view(4, n)  # rows: matched, other-task text, same-task text, other-task behaviour
        labels = torch.zeros(4, n, device=logits.device)
        labels[0] = 1.0
        weights = torch.stack([torch.ones(n, device=logits.device), text_valid[anchors].float(),
                               torch.ones(n, device=logits.device), behaviour_valid[anchors].float()])
        bce = F.binary_cross_entropy_with_logits(logits, labels, reduction="none")
        loss = (bce * weights).sum() / weights.sum()
        with torch.no_grad():
            correct = ((logits > 0).float() == labels).float()
            metrics = {"tbm_accuracy": (correct * weights).sum() / weights.sum()}
            positive = weights[0].sum() / weights.sum()  # the label prior: BCE of always predicting it
            metrics["tbm_loss_prior"] = -(positive * positive.clamp(min=1e-12).log()
                                          + (1 - positive) * (1 - positive).clamp(min=1e-12).log())
            for row, name in enumerate(TBM_PAIR_TYPES):
                w = weights[row]
                metrics[f"tbm_accuracy_{name}"] = (correct[row] * w).sum() / w.sum().clamp(min=1)
                if row:
                    metrics[f"tbm_rank_{name}"] = ((logits[0] > logits[row]).float() * w).sum() / w.sum().clamp(min=1)
        return loss, metrics

    def match(self, tokens, behaviour_mask, text, text_mask) -> torch.Tensor:
        """Matched-ness logit of each (behaviour, text) pair, from the [CLS] of the text-behaviour encoder.

        The text-behaviour encoder is BLIP's design: it *shares* the behaviour encoder's
        self-attention and FFN (adding cross-attention to the text) and reads the same raw
        embeddings ([CLS] + (R, s, a) tokens) that encoder reads, not its output. ALBEF instead
        stacks separate fusion layers on the encoder's output. Sharing keeps TG-DT's parameter
        count and matches the decoder, which reads raw tokens through the same cross-attention and
        FFN; feeding the shared layers their own output would make one tied 6-layer stack see two
        input distributions at once.
        """
        x = tokens
        for block in self.match_blocks:
            x = block(x, behaviour_mask, text, text_mask)
        return self.match_head(self.match_norm(x)[:, 0]).squeeze(-1)

    # ---- momentum -----------------------------------------------------------------------------
    @torch.no_grad()
    def momentum_update(self) -> None:
        m = self.cfg.momentum
        for p, p_m in zip(self.encoders.parameters(), self.encoders_m.parameters()):
            p_m.mul_(m).add_(p.detach(), alpha=1 - m)

    @torch.no_grad()
    def _enqueue(self, text_feat: torch.Tensor, behaviour_feat: torch.Tensor, ids: torch.Tensor) -> None:
        n, ptr, q = len(ids), int(self.queue_ptr), self.cfg.queue_size
        idx = (ptr + torch.arange(n, device=ids.device)) % q
        self.text_queue[:, idx] = text_feat.t().to(self.text_queue.dtype)  # autocast may hand in bf16
        self.behaviour_queue[:, idx] = behaviour_feat.t().to(self.behaviour_queue.dtype)
        self.id_queue[0, idx] = ids
        self.queue_ptr[0] = (ptr + n) % q


# TBM's four pairs per anchor, in order (the first is the matched one)
TBM_PAIR_TYPES = ("matched", "other_task_text", "same_task_text", "other_task_behaviour")


def albef_contrastive(behaviour_feat, text_feat, behaviour_feat_m, text_feat_m, text_all, behaviour_all,
                      positives, temperature, alpha):
    """Symmetric InfoNCE with targets ``alpha * softmax(momentum similarity) + (1 - alpha) * positives``."""
    sim_b2t = behaviour_feat @ text_all / temperature  # (B, B+Q)
    sim_t2b = text_feat @ behaviour_all / temperature
    with torch.no_grad():
        target_b2t = alpha * F.softmax(behaviour_feat_m @ text_all / temperature, 1) + (1 - alpha) * positives
        target_t2b = alpha * F.softmax(text_feat_m @ behaviour_all / temperature, 1) + (1 - alpha) * positives
    loss_b2t = -(F.log_softmax(sim_b2t, 1) * target_b2t).sum(1).mean()
    loss_t2b = -(F.log_softmax(sim_t2b, 1) * target_t2b).sum(1).mean()
    return (loss_b2t + loss_t2b) / 2, sim_b2t


def hard_negatives(sim: torch.Tensor, tasks: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """For each row, a column of another task drawn with probability softmax(similarity) (BLIP's sampling).

    Returns the columns (B,) and whether each row had another task to draw from (B,); a row with
    none gets its own index, which the caller must leave out (never a same-task "negative").
    """
    with torch.no_grad():
        weights = F.softmax(sim.float(), dim=1).masked_fill(tasks[:, None] == tasks[None, :], 0.0)
        valid = weights.sum(1) > 0
        weights[~valid] = torch.eye(len(tasks), device=sim.device)[~valid]
        return torch.multinomial(weights, 1).squeeze(1), valid


def masked_action_mse(predicted: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Eq. (3): mean squared error over action dims, averaged over the real (unpadded) steps only."""
    per_step = ((predicted - target) ** 2).mean(-1)  # (B, K)
    return (per_step * mask).sum() / mask.sum().clamp(min=1)


def description_ids(descriptions: list[str]) -> torch.Tensor:
    """A stable id per distinct description: TBC's positives are a trajectory and its own description."""
    return torch.tensor([zlib.crc32(d.encode()) for d in descriptions], dtype=torch.long)

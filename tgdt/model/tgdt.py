"""The Text-Guided Decision Transformer: text-behaviour alignment (TBC, TBM) and a text-conditioned decoder.

Reads top to bottom: config, the unimodal encoders (text layers over a frozen pretrained encoder,
a behaviour encoder over (return-to-go, state, action) tokens; they share their feed-forward
layers) and their momentum copy, then the text-behaviour encoder (behaviour self-attention +
cross-attention to the text) and the causal decoder that reuses its cross-attention and
feed-forward layers, then the three losses.

Shapes: B batch, K context steps, T = 3K behaviour tokens (+1 [CLS] in the encoders), U distinct
texts of a batch, L text tokens, W model width, H heads, E shared embedding width, Q queue length.

Work that cannot change a result is skipped: a last layer computes only the positions read from
it ([CLS] of the encoders and of the matcher, the state tokens of the decoder), and each
cross-attention layer computes the keys and values of a distinct text once (:class:`TextMemory`),
for TBM's pairs and the decoder alike. tests/test_reference.py holds the results to the ones of
the plain implementation.
"""

from __future__ import annotations

import copy
import math
import zlib
from dataclasses import dataclass, replace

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
    # the decoder also reads the text's [CLS] token (the one TBC aligns), through a linear layer added to
    # every input token. Not in the paper, whose decoder reads the text only by cross-attention; see TGDT.
    text_summary: bool = False
    # "shared": the decoder embeds its (rtg, state, action) tokens with the behaviour encoder's layers;
    # "own": with layers of its own, which only the DT loss trains. The paper has the decoder reuse the
    # cross-attention and feed-forward layers; it does not say the token embeddings. See TGDT.
    decoder_tokens: str = "shared"  # one of DECODER_TOKENS
    # share of the DT loss's samples decoded with no text (skipping the cross-attention, as the text-off
    # control does), drawn per sample at every training step: the decoder then also learns the
    # unconditional branch that classifier-free guidance contrasts with (TGDTPolicy's ``guidance``).
    # Not in the paper; 0 keeps its training exactly (the same random numbers).
    text_dropout: float = 0.0


DECODER_TOKENS = ("shared", "own")


class BehaviourTokens(nn.Module):
    """(rtg, state, action) per step -> 3 tokens per step, each with its step's timestep embedding.

    ``norm``: a LayerNorm over the tokens (the Decision Transformer's ``embed_ln``); Prompt-DT's
    prompt tokens go without one.
    """

    def __init__(self, cfg: TGDTConfig, norm: bool = True):
        super().__init__()
        self.rtg = nn.Linear(1, cfg.width)
        self.state = nn.Linear(cfg.state_dim, cfg.width)
        self.action = nn.Linear(cfg.act_dim, cfg.width)
        self.timestep = nn.Embedding(cfg.max_timestep, cfg.width)
        self.norm = nn.LayerNorm(cfg.width) if norm else nn.Identity()

    def forward(self, batch: dict) -> tuple[torch.Tensor, torch.Tensor]:
        b, k = batch["states"].shape[:2]
        time = self.timestep(batch["timesteps"].clamp(max=self.timestep.num_embeddings - 1))  # (B, K, W)
        tokens = torch.stack(
            [self.rtg(batch["returns_to_go"]) + time, self.state(batch["states"]) + time, self.action(batch["actions"]) + time],
            dim=2,
        ).reshape(b, 3 * k, -1)  # (B, 3K, W): R_1, s_1, a_1, R_2, ...
        mask = batch["mask"].repeat_interleave(3, dim=1)  # (B, 3K)
        return self.norm(tokens), mask


@dataclass
class TextMemory:
    """Texts as the cross-attention layers read them: each distinct text's keys and values, once.

    ``kv[i]`` holds layer i's keys and values of the U distinct texts, (U, H, L, W/H) each; ``index``
    (B,) says which text each sample reads. The text-behaviour encoder and the decoder share their
    cross-attention, so one memory serves TBM's 4n pairs and the decoder's B samples: a gather per
    sample instead of a (B, L, W) x (W, 2W) product per sample and per layer.
    """

    kv: list[tuple[torch.Tensor, torch.Tensor]]
    mask: torch.Tensor  # (U, L) True for real tokens
    index: torch.Tensor  # (B,)
    gathered: bool = False  # True: kv and mask already hold one row per sample (U = B, index 0..B-1)
    summary: torch.Tensor | None = None  # (U, W) the decoder's text-summary input (cfg.text_summary), else None

    def layer(self, i: int) -> tuple[tuple[torch.Tensor, torch.Tensor], torch.Tensor]:
        """Layer i's per-sample keys and values ((B, H, L, W/H) each) and key mask (B, L)."""
        k, v = self.kv[i]
        if self.gathered:
            return (k, v), self.mask
        return (k[self.index], v[self.index]), self.mask[self.index]

    def sample_summary(self) -> torch.Tensor | None:
        """Each sample's text summary (B, W), or None when the model reads none."""
        if self.summary is None:
            return None
        return self.summary if self.gathered else self.summary[self.index]

    def read_by(self, index: torch.Tensor) -> TextMemory:
        """The same texts, read by other samples: sample j reads text ``index[j]``."""
        return replace(self, index=index)

    def per_sample(self) -> TextMemory:
        """The keys and values gathered once for every sample, for a memory read many times (a rollout)."""
        kv = [(k[self.index], v[self.index]) for k, v in self.kv]
        return TextMemory(kv, self.mask[self.index], torch.arange(len(self.index), device=self.index.device), gathered=True,
                          summary=self.sample_summary())

    def rows(self, rows: slice) -> TextMemory:
        """The samples ``rows`` of a per-sample memory (:meth:`per_sample`), for decoding a batch in chunks."""
        if not self.gathered:
            raise ValueError("rows() slices a per-sample memory: call per_sample() first")
        kv, mask = [(k[rows], v[rows]) for k, v in self.kv], self.mask[rows]
        return TextMemory(kv, mask, torch.arange(len(mask), device=self.index.device), gathered=True,
                          summary=None if self.summary is None else self.summary[rows])


def _last_layer_keeps(i: int, layers: int, positions: slice | None) -> slice | None:
    return positions if i == layers - 1 else None


CLS = slice(0, 1)  # the position an encoder's feature is read from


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

    def encode_text(self, states: torch.Tensor, mask: torch.Tensor, cls_only: bool = False) -> tuple[torch.Tensor, torch.Tensor]:
        """Pretrained token states (B, L, D) -> text tokens (B, L, W) and the normalised [CLS] feature (B, E).

        ``cls_only``: the tokens returned are [CLS] alone (B, 1, W), for a caller that reads the feature only.
        """
        x = self.text_in(states)
        cls = CLS if cls_only else None
        for i, block in enumerate(self.text_blocks):
            x = block(x, mask, keep=_last_layer_keeps(i, len(self.text_blocks), cls))
        x = self.text_norm(x)
        return x, F.normalize(self.text_proj(x[:, 0]), dim=-1)

    def behaviour_input(self, batch: dict) -> tuple[torch.Tensor, torch.Tensor]:
        tokens, mask = self.tokens(batch)
        cls = self.cls.expand(tokens.shape[0], -1, -1)
        return torch.cat([cls, tokens], 1), torch.cat([torch.ones_like(mask[:, :1]), mask], 1)  # (B, 1+3K, W)

    def encode_behaviour(self, batch: dict, cls_only: bool = False) -> tuple[torch.Tensor, torch.Tensor]:
        """Segment -> behaviour tokens (B, 1+3K, W) and the normalised [CLS] feature (B, E); bidirectional.

        ``cls_only``: the tokens returned are [CLS] alone (B, 1, W).
        """
        x, mask = self.behaviour_input(batch)
        cls = CLS if cls_only else None
        for i, block in enumerate(self.behaviour_blocks):
            x = block(x, mask, keep=_last_layer_keeps(i, len(self.behaviour_blocks), cls))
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
        # cfg.decoder_tokens "own": TBC and TBM pull on shared token embeddings up to 8-32x harder than the
        # DT loss does (scripts/loss_gradients.py), reshaping the decoder's view of states and returns
        # for telling trajectories apart rather than for acting; own embeddings keep that view the DT's.
        # Measured on the val_tasks splits, they lose: the alignment's pull on the shared embeddings is
        # also what lets the decoder read Ant-dir's goal (conf/README.md). Hence "shared" by default.
        if cfg.decoder_tokens not in DECODER_TOKENS:
            raise ValueError(f"decoder_tokens must be 'shared' or 'own', got {cfg.decoder_tokens!r}")
        self.decoder_tokens = BehaviourTokens(cfg) if cfg.decoder_tokens == "own" else None
        # cfg.text_summary: the text's [CLS] token as an input of every decoder token. With one head the
        # decoder's cross-attention spreads over ~130 text tokens of which a word or two tell the tasks
        # apart, and the DT loss rewards reading them only at an episode's first steps (the state soon
        # shows where the agent is going); the [CLS] token, which TBC trains to summarise the goal, is
        # one linear read away.
        self.text_summary = nn.Linear(w, w) if cfg.text_summary else None
        self.action_head = nn.Sequential(nn.Linear(w, cfg.act_dim), nn.Tanh())
        # an adapted copy's learned offset of the text tokens (L_max, W, one per token position), added
        # to every text the cross-attention reads (tgdt.adaptation's FewShotFinetune(tune="text"): prompt
        # tuning). None in every trained model, so not in a checkpoint's state dict; a prompt-tuned copy is
        # evaluated where it was adapted (tgdt.adaptation.adapt), not saved.
        self.register_parameter("text_shift", None)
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

    def text_memory(self, text: torch.Tensor, text_mask: torch.Tensor, index: torch.Tensor | None = None) -> TextMemory:
        """The cross-attention layers' keys and values of text tokens (U, L, W); sample j reads ``index[j]``."""
        index = torch.arange(len(text), device=text.device) if index is None else index
        if self.text_shift is not None:  # an adapted copy's tuned text (FewShotFinetune(tune="text"))
            text = text + self.text_shift[: text.shape[1]]
        summary = self.text_summary(text[:, 0]) if self.text_summary is not None else None  # (U, W)
        return TextMemory([cross.keys_values(text) for cross in self.cross], text_mask, index, summary=summary)

    # ---- decoder: actions ---------------------------------------------------------------------
    def decode(
        self,
        batch: dict,
        text: TextMemory | torch.Tensor | None,  # a memory, or text tokens (B, L, W); None: the text-off control
        text_mask: torch.Tensor | None = None,  # (B, L), with text tokens
        last_only: bool = False,
    ) -> torch.Tensor:
        """Predicted actions (B, K, A) from the state tokens; ``last_only``: the last step's only, (B, 1, A)."""
        if isinstance(text, torch.Tensor):
            text = self.text_memory(text, text_mask)
        tokens = self.encoders.tokens if self.decoder_tokens is None else self.decoder_tokens
        x, mask = tokens(batch)  # (B, 3K, W), no [CLS]
        summary = text.sample_summary() if text is not None else None
        if summary is not None:  # cfg.text_summary
            x = x + summary[:, None]
        t = x.shape[1]
        # the state token of each step predicts its action: the last layer computes those only
        states = slice(t - 2, t - 1) if last_only else slice(1, t, 3)
        for i, block in enumerate(self.decoder_blocks):
            kv, kv_mask = text.layer(i) if text is not None else (None, None)
            x = block(x, mask, kv, kv_mask, causal=True, keep=_last_layer_keeps(i, len(self.decoder_blocks), states))
        return self.action_head(self.decoder_norm(x))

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
        text_cls: bool = False,
    ) -> dict[str, torch.Tensor]:
        """Losses and metrics of one batch; ``text_cls``: also each sample's text [CLS] token (B, W), as
        ``out["text_cls"]`` (what an auxiliary head of the text reads, TGDTModule's ``goal_weight``).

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
        memory = self.text_memory(text_u, text_mask, text_index)  # keys and values once per distinct text
        text_feat = text_feat_u[text_index]
        if text_cls:
            out["text_cls"] = text_u[text_index, 0]
        if use_tbc or use_tbm:
            _, behaviour_feat = self.encoders.encode_behaviour(batch, cls_only=True)
            # TBC's positives: the pairs of one trajectory (ALBEF's image ids), however its text is phrased
            ids = description_ids(batch.get("trajectory_description", batch["description"])).to(text_feat.device)
            sim_b2t = behaviour_feat @ text_feat.t() / self.temperature  # (B, B), in-batch, for TBM sampling
            if use_tbc:
                out["loss_tbc"], out["recall_t2b"] = self.tbc_loss(
                    batch, text_states, text_mask, text_index, behaviour_feat, text_feat, ids
                )
            if use_tbm:
                if negative_index is None:
                    raise ValueError("TBM needs negative_index: the same-task negative description of each sample")
                out["loss_tbm"], metrics = self.tbm_loss(batch, memory, negative_index, sim_b2t, anchors)
                out.update(metrics)
        if self.training and self.cfg.text_dropout > 0:
            actions = self.decode_dropping_text(batch, memory)
        else:
            actions = self.decode(batch, memory)
        out["loss_dt"] = masked_action_mse(actions, batch["actions"], batch["mask"])
        return out

    def decode_dropping_text(self, batch: dict, memory: TextMemory) -> torch.Tensor:
        """Actions (B, K, A) with each sample's text dropped with probability ``cfg.text_dropout``
        (those samples are decoded as the text-off control is, with no cross-attention)."""
        drop = torch.rand(len(memory.index), device=memory.index.device) < self.cfg.text_dropout  # (B,)
        keep = ~drop
        actions = torch.empty_like(batch["actions"])
        if keep.any():
            actions[keep] = self.decode(_rows(batch, keep), memory.read_by(memory.index[keep]))
        if drop.any():
            actions[drop] = self.decode(_rows(batch, drop), None)
        return actions

    def tbc_loss(self, batch, text_states, text_mask, text_index, behaviour_feat, text_feat, ids):
        """Eq. (1): symmetric InfoNCE over the batch and the queue, ALBEF soft targets from momentum features."""
        with torch.no_grad():
            if self.training:  # evaluation never moves the temperature, the EMA or the queues
                self.log_temperature.clamp_(math.log(0.001), math.log(0.5))
                self.momentum_update()
            # the momentum text features of the descriptions only (TBM's negatives need none)
            used, inverse = torch.unique(text_index, return_inverse=True)
            text_feat_m = self.encoders_m.encode_text(text_states[used], text_mask[used], cls_only=True)[1][inverse]
            _, behaviour_feat_m = self.encoders_m.encode_behaviour(batch, cls_only=True)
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

    def tbm_loss(self, batch, texts: TextMemory, negative_index, sim_b2t, anchors=None):
        """Eq. (2): matched / mismatched BCE of the text-behaviour encoder, with hard negatives.

        Per anchor sample i, four pairs: (b_i, t_i) matched; mismatched (b_i, another task's text
        drawn by similarity), (b_i, the same task's description of a visibly different return),
        (another task's behaviour drawn by similarity, t_i). Anchors are every sample, or
        ``cfg.tbm_anchors`` random ones: the pairs cost four encoder passes per anchor. An anchor
        with no other task in the batch has no other-task pairs (they are left out of the loss).
        ``texts`` reads each sample's description; ``negative_index`` points into the same texts at
        each sample's same-task negative, or only the anchors' when ``anchors`` is given (so the text
        layers need not run on the other samples' negatives).

        Returns the loss and its metrics: accuracy overall and per pair type (at logit 0), and per
        negative type the ranking accuracy P(logit of the matched pair > logit of that negative) of
        the same anchor, whose chance level is 0.5 whatever the label prior (accuracy alone cannot
        tell "learned" from "always says mismatched": both give 0.75 on 1:3 labels).
        """
        b = batch["states"].shape[0]
        device = texts.index.device
        tasks = batch["task"].to(device)
        text_for_b, text_valid = hard_negatives(sim_b2t, tasks)  # (B,), drawn over the whole batch
        behaviour_for_t, behaviour_valid = hard_negatives(sim_b2t.t(), tasks)
        if anchors is None:  # negatives are given per sample: take the anchors' own
            anchors = self.tbm_anchor_indices(b, device)
            negative_index = negative_index[anchors]
        n = len(anchors)
        tokens, behaviour_mask = self.encoders.behaviour_input(batch)  # raw embeddings, as BLIP (see match)
        own, other = anchors, text_for_b[anchors]
        text_rows = torch.cat([texts.index[own], texts.index[other], negative_index, texts.index[own]])
        partners = torch.cat([own, own, own, behaviour_for_t[anchors]])
        logits = self.match(
            tokens[partners],  # (4n, 1+3K, W)
            behaviour_mask[partners],
            texts.read_by(text_rows),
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

    def match(self, tokens, behaviour_mask, texts: TextMemory) -> torch.Tensor:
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
        for i, block in enumerate(self.match_blocks):  # the last layer computes [CLS] alone
            kv, kv_mask = texts.layer(i)
            x = block(x, behaviour_mask, kv, kv_mask, keep=_last_layer_keeps(i, len(self.match_blocks), CLS))
        return self.match_head(self.match_norm(x)[:, 0]).squeeze(-1)

    # ---- momentum -----------------------------------------------------------------------------
    @torch.no_grad()
    def momentum_update(self) -> None:
        m = self.cfg.momentum
        online, momentum = list(self.encoders.parameters()), list(self.encoders_m.parameters())
        torch._foreach_mul_(momentum, m)  # one fused kernel over all tensors: p_m = m p_m + (1 - m) p
        torch._foreach_add_(momentum, [p.detach() for p in online], alpha=1 - m)

    @torch.no_grad()
    def _enqueue(self, text_feat: torch.Tensor, behaviour_feat: torch.Tensor, ids: torch.Tensor) -> None:
        """Push the momentum features of every rank's batch (ALBEF): each rank keeps the same queues."""
        text_feat, behaviour_feat, ids = (concat_all_gather(x) for x in (text_feat, behaviour_feat, ids))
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


@torch.no_grad()
def concat_all_gather(x: torch.Tensor) -> torch.Tensor:
    """``x`` of every rank, concatenated along dim 0 in rank order (ALBEF's); ``x`` itself in one process.

    Only the queues need other ranks' features. TBC's in-batch terms and TBM's hard negatives
    stay per rank: each rank draws its negatives from its own batch (BLIP gathers them, with
    gradients; with 16 segments per rank the rank's batch already holds several tasks).
    """
    import torch.distributed as dist

    if not (dist.is_available() and dist.is_initialized()) or dist.get_world_size() == 1:
        return x
    out = [torch.empty_like(x) for _ in range(dist.get_world_size())]
    dist.all_gather(out, x.contiguous())
    return torch.cat(out)


DECODER_INPUTS = ("states", "actions", "returns_to_go", "timesteps", "mask")


def _rows(batch: dict, rows: torch.Tensor) -> dict:
    """The decoder's inputs of the samples selected by ``rows`` (a boolean (B,) mask)."""
    return {k: batch[k][rows] for k in DECODER_INPUTS}


def masked_action_mse(predicted: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Eq. (3): mean squared error over action dims, averaged over the real (unpadded) steps only."""
    per_step = ((predicted - target) ** 2).mean(-1)  # (B, K)
    return (per_step * mask).sum() / mask.sum().clamp(min=1)


def description_ids(descriptions: list[str]) -> torch.Tensor:
    """A stable id per distinct description: TBC's positives are a trajectory and its own description.

    Called on each sample's templated description (``trajectory_description``): a trajectory read
    in another phrasing (``data.text_variety``) keeps its id, so its sentences are never each other's
    negatives; trajectories with the same templated description, which no text can tell apart, share one.
    """
    return torch.tensor([zlib.crc32(d.encode()) for d in descriptions], dtype=torch.long)

"""The Decision Transformer trunk the DT baselines share, and their LightningModule base.

A GPT over (return-to-go, state, action) tokens (TG-DT's token embedding, pre-norm blocks and tanh
action head), with an optional *prefix* of tokens placed before the K main steps in the same
causal pass: Prompt-DT's trajectory prompt (3 K* tokens with their own embeddings) or the task
oracle's single task token. Every main token sees the whole prefix; the loss is the masked action
MSE on the main steps. No prefix is the multi-task DT with no task information.

Shapes: B batch, K context steps, P prefix tokens, T = P + 3K, W width, A action size.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from tgdt.model.layers import Attention, Block, FeedForward, init_weights
from tgdt.model.tgdt import BehaviourTokens, masked_action_mse
from tgdt.model.zero_shot import ZeroShotModule


@dataclass
class DTConfig:
    state_dim: int
    act_dim: int
    context_length: int = 20  # K
    max_timestep: int = 1024
    width: int = 128  # W
    layers: int = 3
    heads: int = 1
    dropout: float = 0.1
    attention_dropout: float = 0.1
    prompt_length: int = 0  # K*: Prompt-DT's prompt steps (0: no prompt)
    task_dim: int = 0  # the task oracle's task vector size (0: no task token)


class PrefixDT(nn.Module):
    def __init__(self, cfg: DTConfig):
        super().__init__()
        self.cfg = cfg
        w, d = cfg.width, cfg.dropout
        self.tokens = BehaviourTokens(cfg)
        # the prompt's own embeddings, not layer-normalised (as mxu34/prompt-dt)
        self.prompt_tokens = BehaviourTokens(cfg, norm=False) if cfg.prompt_length else None
        # an MLP, not one linear map: the first block's pre-norm would see LN(v w) = LN(w) for every v > 0
        self.task_token = nn.Sequential(nn.Linear(cfg.task_dim, w), nn.GELU(), nn.Linear(w, w)) if cfg.task_dim else None
        self.blocks = nn.ModuleList(
            Block(w, Attention(w, cfg.heads, cfg.attention_dropout), FeedForward(w, d), dropout=d) for _ in range(cfg.layers)
        )
        self.norm = nn.LayerNorm(w)
        self.action_head = nn.Sequential(nn.Linear(w, cfg.act_dim), nn.Tanh())
        self.apply(init_weights)

    def prefix(self, prompt: dict | None = None, task: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor] | None:
        """The prefix tokens (B, P, W) and mask (B, P): a prompt's 3K* tokens, a task vector's (B, task_dim) one token."""
        if prompt is not None:
            return self.prompt_tokens(prompt)
        if task is not None:
            tokens = self.task_token(task)[:, None]  # (B, 1, W)
            return tokens, torch.ones(tokens.shape[:2], dtype=torch.bool, device=tokens.device)
        return None

    def forward(self, batch: dict, prefix: tuple[torch.Tensor, torch.Tensor] | None = None, last_only: bool = False) -> torch.Tensor:
        """Predicted actions (B, K, A) from the main state tokens; ``last_only``: the last step's, (B, 1, A)."""
        x, mask = self.tokens(batch)  # (B, 3K, W)
        p = 0
        if prefix is not None:
            p = prefix[0].shape[1]
            x, mask = torch.cat([prefix[0], x], 1), torch.cat([prefix[1], mask], 1)
        t = x.shape[1]
        states = slice(t - 2, t - 1) if last_only else slice(p + 1, t, 3)  # the last layer computes these only
        for i, block in enumerate(self.blocks):
            x = block(x, mask, causal=True, keep=states if i == len(self.blocks) - 1 else None)
        return self.action_head(self.norm(x))


class DTBaseline(ZeroShotModule):
    """A DT baseline: ``PrefixDT`` trained with the masked action MSE; a subclass says what its prefix is."""

    prompt_length = 0

    def __init__(self, state_dim: int, act_dim: int, context_length: int = 20, width: int = 128, layers: int = 3,
                 heads: int = 1, dropout: float = 0.1, attention_dropout: float = 0.1, lr: float = 1e-4,
                 weight_decay: float = 1e-4, warmup_steps: int = 10_000, lr_schedule: str = "constant",
                 min_lr_ratio: float = 0.1, eval_episodes: int = 50, eval_seed: int = 0,
                 eval_max_envs: int | None = None, eval_precision: str = "32", eval_tasks: list[int] | None = None,
                 zero_shot_target: str = "expert_mean", ema_decay: float = 0.0, task_dim: int = 0, prompt_length: int = 0):
        """The options are TG-DT's of the same names (:class:`tgdt.model.lightning.TGDTModule`)."""
        import inspect

        super().__init__()
        # a subclass computes task_dim / prompt_length from options of its own: only those are kept
        own = inspect.signature(type(self).__init__).parameters
        self.save_hyperparameters(ignore=[n for n in ("task_dim", "prompt_length") if n not in own])
        self._task_of_text: dict[str, int] = {}
        self.model = PrefixDT(DTConfig(state_dim=state_dim, act_dim=act_dim, context_length=context_length, width=width,
                                       layers=layers, heads=heads, dropout=dropout, attention_dropout=attention_dropout,
                                       prompt_length=prompt_length, task_dim=task_dim))

    def batch_prefix(self, batch: dict):
        """The prefix of each training sample (None: no prefix)."""

    def training_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        loss = masked_action_mse(self.model(batch, self.batch_prefix(batch)), batch["actions"], batch["mask"])
        self.log("train/loss_dt", loss, on_step=True, on_epoch=False, prog_bar=True, batch_size=len(batch["states"]))
        return loss

    def policy_prefix(self, texts: list[str]):
        """The prefix of each evaluation environment, one per text (None: no prefix)."""

    def make_policy(self, texts, target_returns):
        from tgdt.baselines.policy import PrefixDTPolicy

        return PrefixDTPolicy(self, texts, target_returns)

    def zero_shot_tasks(self, tasks=None, target: str | None = None) -> list:
        todo = super().zero_shot_tasks(tasks, target)
        for t in todo:  # what test_task_of looks up
            if self._task_of_text.setdefault(t.description, t.task) != t.task:
                raise ValueError(f"tasks {self._task_of_text[t.description]} and {t.task} have the same description; "
                                 f"{type(self).__name__} cannot tell them apart (try goal_words 'fine')")
        return todo

    def test_task_of(self, texts: list[str]) -> list[int]:
        """The test task each text describes, as ``zero_shot_tasks`` described it (a privileged baseline's lookup)."""
        unknown = [x for x in texts if x not in self._task_of_text]
        if unknown:
            raise ValueError(f"{type(self).__name__} is told the task, not the text: it acts on descriptions that "
                             f"zero_shot_tasks gave, and {unknown[0][:80]!r} is not one")
        return [self._task_of_text[x] for x in texts]

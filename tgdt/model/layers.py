"""The transformer pieces TG-DT is made of: attention (self or cross, optionally causal) and a feed-forward.

Written small on purpose (one head is the paper's setting, several work): the sharing between
encoders and decoder is done by passing the same module objects to several blocks, so a block
holds references, not copies.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class Attention(nn.Module):
    """Multi-head attention of ``x`` over ``context`` (itself when None); masks are True where allowed."""

    def __init__(self, width: int, heads: int, dropout: float):
        super().__init__()
        if width % heads:
            raise ValueError(f"width {width} is not divisible by heads {heads}")
        self.heads = heads
        self.q = nn.Linear(width, width)
        self.kv = nn.Linear(width, 2 * width)
        self.out = nn.Linear(width, width)
        self.dropout = dropout

    def forward(
        self,
        x: torch.Tensor,  # (B, T, W)
        context: torch.Tensor | None = None,  # (B, S, W)
        key_mask: torch.Tensor | None = None,  # (B, S) True for real keys
        causal: bool = False,
    ) -> torch.Tensor:
        context = x if context is None else context
        b, t, w = x.shape
        s = context.shape[1]
        q = self.q(x).view(b, t, self.heads, w // self.heads).transpose(1, 2)  # (B, H, T, W/H)
        k, v = self.kv(context).view(b, s, 2, self.heads, w // self.heads).permute(2, 0, 3, 1, 4)  # (B, H, S, W/H) each
        allowed = torch.ones(b, 1, t, s, dtype=torch.bool, device=x.device)
        if key_mask is not None:
            allowed = allowed & key_mask[:, None, None, :]
        if causal:
            allowed = allowed & torch.ones(t, s, dtype=torch.bool, device=x.device).tril()
        # a query with no allowed key (a fully padded prefix) attends to nothing rather than NaN
        allowed = allowed | ~allowed.any(-1, keepdim=True)
        y = F.scaled_dot_product_attention(q, k, v, attn_mask=allowed, dropout_p=self.dropout if self.training else 0.0)
        return self.out(y.transpose(1, 2).reshape(b, t, w))


class FeedForward(nn.Module):
    def __init__(self, width: int, dropout: float, expansion: int = 4):
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(width, expansion * width), nn.GELU(), nn.Linear(expansion * width, width), nn.Dropout(dropout)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


class Block(nn.Module):
    """Pre-norm block: self-attention, optional cross-attention to text, feed-forward.

    ``cross`` and ``ffn`` may be modules owned by another block (TG-DT's sharing); the layer
    norms belong to the block.
    """

    def __init__(self, width: int, self_attn: Attention, ffn: FeedForward, cross: Attention | None = None, dropout: float = 0.0):
        super().__init__()
        self.self_attn, self.cross, self.ffn = self_attn, cross, ffn
        self.norm1, self.norm3 = nn.LayerNorm(width), nn.LayerNorm(width)
        self.norm2 = nn.LayerNorm(width) if cross is not None else None
        self.drop = nn.Dropout(dropout)

    def forward(
        self,
        x: torch.Tensor,  # (B, T, W)
        mask: torch.Tensor | None = None,  # (B, T) True for real tokens
        text: torch.Tensor | None = None,  # (B, L, W)
        text_mask: torch.Tensor | None = None,  # (B, L)
        causal: bool = False,
    ) -> torch.Tensor:
        x = x + self.drop(self.self_attn(self.norm1(x), key_mask=mask, causal=causal))
        if self.cross is not None and text is not None:  # no text (the text-off control): no cross-attention at all
            x = x + self.drop(self.cross(self.norm2(x), context=text, key_mask=text_mask))
        return x + self.ffn(self.norm3(x))


def init_weights(module: nn.Module) -> None:
    """GPT-style initialisation: small normal weights, zero biases."""
    if isinstance(module, (nn.Linear, nn.Embedding)):
        nn.init.normal_(module.weight, std=0.02)
        if isinstance(module, nn.Linear) and module.bias is not None:
            nn.init.zeros_(module.bias)


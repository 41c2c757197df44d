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

    def keys_values(self, context: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Keys and values of ``context`` (B, S, W), each (B, H, S, W/H): computed once for a fixed text."""
        b, s, w = context.shape
        k, v = self.kv(context).view(b, s, 2, self.heads, w // self.heads).permute(2, 0, 3, 1, 4)
        return k, v

    def forward(
        self,
        x: torch.Tensor,  # (B, T, W) queries
        context: torch.Tensor | None = None,  # (B, S, W) keys and values come from it (x itself when None)
        key_mask: torch.Tensor | None = None,  # (B, S) True for real keys
        causal: bool = False,
        kv: tuple[torch.Tensor, torch.Tensor] | None = None,  # (B, H, S, W/H) each: keys_values(context), given
        query_positions: slice | None = None,  # where x's queries sit among the keys (default: all, in order)
    ) -> torch.Tensor:
        """Attention of x's queries; a key mask must allow at least one key per sample ([CLS] is always real).

        Causal: query i sees keys 0..i, and always itself, so a query on the left padding (whose
        keys are all padding) attends to itself rather than to nothing (NaN). Its output is never
        read: padding is never a key of a real token and never predicts an action.
        """
        b, t, w = x.shape
        q = self.q(x).view(b, t, self.heads, w // self.heads).transpose(1, 2)  # (B, H, T, W/H)
        k, v = kv if kv is not None else self.keys_values(x if context is None else context)
        s = k.shape[2]
        allowed = None if key_mask is None else key_mask[:, None, None, :]  # (B, 1, 1, S), broadcast over queries
        if causal:
            keys = torch.arange(s, device=x.device)
            rows = keys[query_positions if query_positions is not None else slice(0, t)]
            past = keys[None, :] <= rows[:, None]  # (T, S)
            allowed = past if allowed is None else (allowed & past) | (keys[None, :] == rows[:, None])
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
        text: tuple[torch.Tensor, torch.Tensor] | None = None,  # the text's keys_values, (B, H, L, W/H) each
        text_mask: torch.Tensor | None = None,  # (B, L)
        causal: bool = False,
        keep: slice | None = None,  # the positions whose outputs are wanted (default: all)
    ) -> torch.Tensor:
        """(B, T, W) -> (B, T, W), or (B, T', W) at ``keep``: every token is a key, only those are queries.

        A last layer of which only some positions are read (an encoder's [CLS], the decoder's state
        tokens) computes only those: the same values, a fraction of the work.
        """
        h = self.norm1(x)
        if keep is None:
            x = x + self.drop(self.self_attn(h, key_mask=mask, causal=causal))
        else:
            x = x[:, keep] + self.drop(self.self_attn(h[:, keep], context=h, key_mask=mask, causal=causal, query_positions=keep))
        if self.cross is not None and text is not None:  # no text (the text-off control): no cross-attention at all
            x = x + self.drop(self.cross(self.norm2(x), kv=text, key_mask=text_mask))
        return x + self.ffn(self.norm3(x))


def init_weights(module: nn.Module) -> None:
    """GPT-style initialisation: small normal weights, zero biases."""
    if isinstance(module, (nn.Linear, nn.Embedding)):
        nn.init.normal_(module.weight, std=0.02)
        if isinstance(module, nn.Linear) and module.bias is not None:
            nn.init.zeros_(module.bias)


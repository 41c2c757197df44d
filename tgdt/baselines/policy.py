"""Policies of the baselines: TG-DT's context keeping (:class:`tgdt.policy.TGDTPolicy`) with their own conditioning."""

from __future__ import annotations

import torch

from tgdt.policy import TGDTPolicy


class PrefixDTPolicy(TGDTPolicy):
    """A DT baseline acting: each environment's prefix (prompt or task token) is built once per episode set."""

    @torch.no_grad()
    def _encode_texts(self):
        prefix = self.module.policy_prefix(self.texts)
        return None if prefix is None else tuple(x.to(self.device) for x in prefix)

    def _predict(self, batch: dict) -> torch.Tensor:
        return self.module.model(batch, self.text, last_only=True)[:, -1]


class LanguageBCPolicy(TGDTPolicy):
    """Language-conditioned BC acting: the pooled sentence embedding of each text, the current state only."""

    @torch.no_grad()
    def _encode_texts(self):
        return self.module.sentence_embeddings(self.texts).to(self.device)

    def _predict(self, batch: dict) -> torch.Tensor:
        return self.module.model(batch["states"][:, -1:], self.text)[:, -1]

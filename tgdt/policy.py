"""A trained TG-DT as a policy: give it a description, then ``reset()`` and ``act(observation)``.

    policy = TGDTPolicy.from_checkpoint("last.ckpt", "Run forward at around 1.5 m/s ...", target_returns=-30)
    observation, _ = env.reset()
    policy.reset()
    while not done:
        action = policy.act(observation, reward)   # reward: what the previous action earned (None first)
        observation, reward, terminated, truncated, _ = env.step(action)

The policy keeps its own context, as the Decision Transformer does at test time: the last K steps
of (return-to-go, state, action), left-padded at the start of an episode. The return-to-go starts
at ``target_return`` and drops by each reward it is told. It also runs N environments at once
(one description per environment), which is how :mod:`tgdt.evaluation` rolls out every episode of
every test task with one model call per step.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Sequence

import numpy as np
import torch

from tgdt.data.normalisation import normalise_states

_TRAJECTORY_RETURN = re.compile(r"demonstration yields a return of (-?\d+(?:\.\d+)?)")
_EXPECTED_RETURN = re.compile(r"expected return of (-?\d+(?:\.\d+)?)")


def target_return_from_text(text: str) -> float | None:
    """The return a templated description asks for: its "This demonstration yields a return of R"
    (what training conditioned the return-to-go on), else its "expected return of R"; None if neither."""
    found = _TRAJECTORY_RETURN.search(text) or _EXPECTED_RETURN.search(text)
    return float(found.group(1)) if found else None


def _checked_texts(texts) -> list[str]:
    """The descriptions as a list; an empty, blank or non-text one is refused, naming its position."""
    single = isinstance(texts, str)
    try:
        items = [texts] if single else list(texts)
    except TypeError:
        raise ValueError(f"texts must be a description or a list of descriptions, got {texts!r}") from None
    if not items:
        raise ValueError("texts is empty; give at least one description")
    for i, text in enumerate(items):
        name = "the description" if single else f"texts[{i}]"
        if not isinstance(text, str):
            raise ValueError(f"{name} must be a string, got {text!r}")
        if not text.strip():
            raise ValueError(f"{name} must be a task description, not empty or blank, got {text!r}")
    return items


def _checked_target_returns(target_returns, n: int) -> list[float | None]:
    """One finite number or None per text (one number or None: the same for all)."""
    import math
    import numbers

    def number(x) -> bool:
        return isinstance(x, numbers.Real) and not isinstance(x, bool)

    allowed = "a number, None, or a list of them (one per text)"
    single = target_returns is None or number(target_returns)
    if single:
        values = [target_returns] * n
    elif isinstance(target_returns, (str, bytes)):
        raise ValueError(f"target_returns must be {allowed}, got {target_returns!r}")
    else:
        try:
            values = list(target_returns)
        except TypeError:
            raise ValueError(f"target_returns must be {allowed}, got {target_returns!r}") from None
    if len(values) != n:
        raise ValueError(f"got {len(values)} target returns for {n} texts; give one per text, or one number for all")
    for i, value in enumerate(values):
        name = "target_return" if single else f"target_returns[{i}]"
        if value is not None and not number(value):
            raise ValueError(f"{name} must be a number or None, got {value!r}")
        if value is not None and not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")
    return [None if v is None else float(v) for v in values]


class TGDTPolicy:
    """Acts in ``len(texts)`` environments at once; a single string acts in one (no batch axis)."""

    # environments decoded per forward pass: a batch of 250 contexts (an evaluation of 5 tasks x 50
    # episodes) runs faster on a CPU as 4 passes of at most 64, whose attention maps stay in cache
    # (bench/bench_decode.py); the actions are the same, row by row
    chunk_size: int = 64

    def __init__(self, module, texts: str | Sequence[str], target_returns: float | Sequence[float | None] | None = None):
        """
        Args:
            module: a trained :class:`tgdt.model.lightning.TGDTModule` (with its evaluation context).
            texts: the task description of each environment, templated or free-form.
            target_returns: the return-to-go each episode starts from. None (per text): the return
                the description quotes (:func:`target_return_from_text`); a text that quotes none
                (free-form) takes the target of the training tasks whose descriptions are nearest
                it in the trained text space (:func:`tgdt.retrieval.retrieved_target_returns`,
                under the model's ``zero_shot_target``). Give a number to override either.
        """
        self.single = isinstance(texts, str)
        self.texts = _checked_texts(texts)
        target_returns = _checked_target_returns(target_returns, len(self.texts))
        self.module = module.eval()
        context = module.evaluation_context
        if context is None:
            raise ValueError("the module has no evaluation context (state statistics); train it or load a checkpoint")
        targets = [t if t is not None else target_return_from_text(x) for t, x in zip(target_returns, self.texts)]
        missing = [i for i, t in enumerate(targets) if t is None]  # a quoted 0.0 is a target, not a missing one
        if missing:
            from tgdt.retrieval import retrieved_target_returns

            for i, value in zip(missing, retrieved_target_returns(module, [self.texts[i] for i in missing])):
                targets[i] = value
        self.target_returns = torch.tensor(targets, dtype=torch.float32)
        self.state_mean = torch.as_tensor(context["state_mean"], dtype=torch.float32)
        self.state_std = torch.as_tensor(context["state_std"], dtype=torch.float32)
        self.rtg_scale = float(context["rtg_scale"])
        cfg = module.model.cfg
        self.k, self.state_dim, self.act_dim = cfg.context_length, cfg.state_dim, cfg.act_dim
        self.device = next(module.model.parameters()).device
        self.text = self._encode_texts()
        self.reset()

    @classmethod
    def from_checkpoint(cls, path: str | Path, texts, target_returns=None, device: str = "cpu") -> TGDTPolicy:
        from tgdt.model.lightning import TGDTModule

        return cls(TGDTModule.from_checkpoint(path, device=device), texts, target_returns)

    @classmethod
    def from_pretrained(cls, name_or_path: str | Path, texts, target_returns=None, device: str = "cpu") -> TGDTPolicy:
        """A policy of a pretrained model: a zoo name (e.g. "cheetah_vel-medium"), a folder, or a Hub repo id."""
        from tgdt.model.lightning import TGDTModule

        return cls(TGDTModule.from_pretrained(str(name_or_path), map_location=device), texts, target_returns)

    @torch.no_grad()
    def _encode_texts(self):
        """The texts' keys and values for every cross-attention layer: fixed for the episode, so computed once."""
        if not self.module.hparams.text:  # the text-off control reads no text
            return None
        return self.module.text_memory(self.texts).per_sample()

    def _predict(self, batch: dict) -> torch.Tensor:
        """The action (N, A) of each environment's newest step, from its context ``batch``.

        With the module's ``guidance`` w > 0 (classifier-free guidance, for a model trained with
        ``text_dropout``): ``a_text + w (a_text - a_none)``, clipped to the tanh head's [-1, 1].
        """
        n, size = len(batch["states"]), self.chunk_size
        if n <= size:
            return self._predict_rows(batch, self.text)
        chunks = [slice(i, i + size) for i in range(0, n, size)]
        return torch.cat([self._predict_rows({k: v[rows] for k, v in batch.items()},
                                             None if self.text is None else self.text.rows(rows)) for rows in chunks])

    def _predict_rows(self, batch: dict, text) -> torch.Tensor:
        decode = self.module.model.decode
        actions = decode(batch, text, last_only=True)[:, -1]
        w = float(getattr(self.module.hparams, "guidance", 0.0))
        if w and text is not None:
            unconditional = decode(batch, None, last_only=True)[:, -1]
            actions = (actions + w * (actions - unconditional)).clamp(-1.0, 1.0)
        return actions

    def reset(self) -> None:
        """Start new episodes in every environment: empty context, return-to-go back to the target."""
        n = len(self.texts)
        self.t = 0
        self.rtg = self.target_returns.clone() / self.rtg_scale  # (N,)
        self.context = {
            "states": torch.zeros(n, self.k, self.state_dim),
            "actions": torch.zeros(n, self.k, self.act_dim),
            "returns_to_go": torch.zeros(n, self.k, 1),
            "timesteps": torch.zeros(n, self.k, dtype=torch.long),
            "mask": torch.zeros(n, self.k, dtype=torch.bool),
        }

    def _check_step(self, observation, reward) -> None:
        n, size = len(self.texts), self.chunk_size
        if isinstance(size, bool) or not isinstance(size, int) or size < 1:
            raise ValueError(f"chunk_size must be a positive number of environments, got {size!r}")
        what = "observation" if self.single else "observations"
        try:
            obs = np.asarray(observation, dtype=np.float32)
        except (TypeError, ValueError):
            raise ValueError(f"{what} must be an array of numbers, got {observation!r}") from None
        expected = (self.state_dim,) if self.single else (n, self.state_dim)
        if obs.size != n * self.state_dim or obs.shape[-1:] != (self.state_dim,):
            per = f"{self.state_dim} values, the model's state_dim"
            raise ValueError(f"{what} {'has' if self.single else 'have'} shape {obs.shape}, expected {expected}: "
                             + (per if self.single else f"one row of {per}, for each of the {n} environments"))
        if not np.isfinite(obs).all():
            at = tuple(int(i) for i in np.argwhere(~np.isfinite(obs))[0])
            raise ValueError(f"{what} must be finite, got {obs[at]} at index {at[0] if len(at) == 1 else at}")
        if reward is None:
            return
        try:
            rewards = np.asarray(reward, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise ValueError(f"reward must be a number (or one per environment), got {reward!r}") from None
        if rewards.size not in (1, n):
            raise ValueError(f"reward has {rewards.size} values, expected " + ("1" if n == 1 else f"{n} (one per environment) or 1"))
        if not np.isfinite(rewards).all():
            i = int(np.argwhere(~np.isfinite(rewards))[0][0])
            raise ValueError(f"reward must be finite, got {rewards[i]}" + (f" at index {i}" if rewards.size > 1 else ""))

    @torch.no_grad()
    def act(self, observation: np.ndarray, reward: float | np.ndarray | None = None) -> np.ndarray:
        """The action for ``observation`` ((obs,) single, (N, obs) batched); ``reward`` is the previous step's."""
        self._check_step(observation, reward)  # a wrong size or a NaN: one line here, not NaN actions
        obs = torch.as_tensor(np.asarray(observation, dtype=np.float32)).reshape(len(self.texts), self.state_dim)
        if self.t > 0 and reward is not None:
            self.rtg = self.rtg - torch.as_tensor(np.asarray(reward, dtype=np.float32)).reshape(-1) / self.rtg_scale
        c = self.context
        for key in c:  # slide the window one step: the newest step is always last, as in training
            c[key] = torch.roll(c[key], -1, dims=1)
        c["states"][:, -1] = normalise_states(obs, self.state_mean, self.state_std)  # as in training
        c["actions"][:, -1] = 0.0  # unknown yet; the causal decoder never lets it reach its own prediction
        c["returns_to_go"][:, -1, 0] = self.rtg
        c["timesteps"][:, -1] = self.t
        c["mask"][:, -1] = True
        # the first K - 1 steps: only the steps so far (the left padding is masked anyway: the same actions)
        real = slice(max(0, self.k - self.t - 1), self.k)
        batch = {k: v[:, real].to(self.device) for k, v in c.items()}
        action = self._predict(batch).float().cpu()  # (N, A)
        c["actions"][:, -1] = action
        self.t += 1
        out = action.numpy()
        return out[0] if self.single else out

"""Prompt-DT (Xu et al. 2022), privileged: it is shown a demonstration of the task it acts on (dagger).

As in mxu34/prompt-dt: a trajectory prompt of K* = 5 steps, the *end* of one expert trajectory of
the same task (the steps before its last), with its own timestep, return, state and action embeddings
(no LayerNorm over them), is placed before the K
main steps in one causal pass (:class:`tgdt.baselines.trunk.PrefixDT`); the loss is the masked
action MSE of the main steps. In training each sample's prompt comes from a random expert
trajectory of its task; at evaluation one expert trajectory of each test task is drawn (seeded by
``eval_seed``, through ``few_shot_episodes``, the data module's only door to test-task data) and its
prompt is reused for every episode of that task.

Kept from TG-DT rather than the original: the state statistics are the training tasks' only (the
original pools test-task data into them), and the return-to-go scale, the zero-shot target return
(``zero_shot_target``; Prompt-DT's own fixed targets through ``tgdt test --target <number>``), the
data (medium, with expert prompts), the batch (16 segments, where the original takes 16 per
training task), the optimiser, budget and the absence of gradient clipping (the original clips at
0.25) are TG-DT's: the same budget for every method.
"""

from __future__ import annotations

import numpy as np
import torch

from tgdt.baselines.trunk import DTBaseline
from tgdt.data.normalisation import ACTION_LIMIT, normalise_states


def prompt_of(episode, length: int, state_mean, state_std, rtg_scale: float) -> dict[str, np.ndarray]:
    """The ``length`` steps before the last of ``episode`` as a prompt (K*, ...), with their returns-to-go
    (of the rest of the trajectory) and timesteps: mxu34/prompt-dt cuts steps T-K*-1 .. T-2."""
    end = max(1, episode.length - 1)
    start = max(0, end - length)
    rewards = episode.rewards.astype(np.float64)
    rtg = np.cumsum(rewards[::-1])[::-1][start:end]  # the return still to come from each step
    n, pad = end - start, length - (end - start)
    obs_dim, act_dim = episode.observations.shape[1], episode.actions.shape[1]
    return {
        "states": np.concatenate([np.zeros((pad, obs_dim), np.float32),
                                  normalise_states(episode.observations[start:end], state_mean, state_std)]),
        "actions": np.concatenate([np.zeros((pad, act_dim), np.float32), np.clip(episode.actions[start:end], -ACTION_LIMIT, ACTION_LIMIT)]),
        "returns_to_go": np.concatenate([np.zeros(pad), rtg / rtg_scale]).astype(np.float32)[:, None],
        "timesteps": np.concatenate([np.zeros(pad, np.int64), np.arange(start, end)]),
        "mask": np.concatenate([np.zeros(pad, bool), np.ones(n, bool)]),
    }


def stack_prompts(prompts: list[dict]) -> dict[str, torch.Tensor]:
    return {k: torch.from_numpy(np.stack([p[k] for p in prompts])) for k in prompts[0]}


class PromptDTModule(DTBaseline):
    def __init__(self, state_dim: int, act_dim: int, context_length: int = 20, prompt_length: int = 5,
                 prompt_quality: str = "expert", width: int = 128, layers: int = 3, heads: int = 1,
                 dropout: float = 0.1, attention_dropout: float = 0.1, lr: float = 1e-4, weight_decay: float = 1e-4,
                 warmup_steps: int = 10_000, lr_schedule: str = "constant", min_lr_ratio: float = 0.1,
                 eval_episodes: int = 50, eval_seed: int = 0, eval_max_envs: int | None = None,
                 eval_precision: str = "32", eval_tasks: list[int] | None = None,
                 zero_shot_target: str = "expert_mean", ema_decay: float = 0.0):
        """
        Args:
            prompt_length: K*, the prompt's steps (Prompt-DT: 5).
            prompt_quality: the data prompts are cut from (Prompt-DT: "expert").
            The other options are TG-DT's of the same names (:class:`tgdt.model.lightning.TGDTModule`).
        """
        if isinstance(prompt_length, bool) or not isinstance(prompt_length, int) or prompt_length < 1:
            raise ValueError(f"prompt_length must be a positive integer, got {prompt_length!r}")
        options = dict(locals())
        for name in ("self", "__class__", "prompt_quality"):
            options.pop(name)
        super().__init__(**options)
        self._train_prompts: dict[int, dict[str, torch.Tensor]] = {}  # task -> (n, K*, ...) prompts of its trajectories
        self._test_prompts: dict[tuple, dict[str, np.ndarray]] = {}  # (task, eval_seed, quality) -> its prompt

    def _statistics(self):
        c = self.evaluation_context
        return np.asarray(c["state_mean"], np.float32), np.asarray(c["state_std"], np.float32), float(c["rtg_scale"])

    def on_fit_start(self) -> None:
        data = self.trainer.datamodule
        mean, std, scale = self._statistics()
        k, quality = self.hparams.prompt_length, self.hparams.prompt_quality
        self._train_prompts = {t: stack_prompts([prompt_of(e, k, mean, std, scale) for e in data.demonstrations(t, quality)])
                               for t in data.suite.train_tasks}

    def batch_prefix(self, batch: dict):
        picked = []
        for task in batch["task"].tolist():
            bank = self._train_prompts[int(task)]
            i = int(torch.randint(len(bank["mask"]), ()))
            picked.append({k: v[i] for k, v in bank.items()})
        prompt = {k: torch.stack([p[k] for p in picked]).to(self.device) for k in picked[0]}
        return self.model.prefix(prompt=prompt)

    def test_prompts(self, tasks: list[int]) -> dict[int, dict[str, np.ndarray]]:
        """One prompt per test task, cut from an expert trajectory drawn with ``eval_seed`` (privileged data)."""
        from tgdt.data.datamodule import datamodule_from_context

        data = getattr(self._trainer, "datamodule", None) if self._trainer is not None else None
        if data is None or not hasattr(data, "few_shot_episodes"):
            data = datamodule_from_context(self.evaluation_context, setup=False)
        mean, std, scale = self._statistics()
        out = {}
        for task in sorted(set(tasks)):
            key = (task, self.hparams.eval_seed, self.hparams.prompt_quality)
            if key not in self._test_prompts:  # drawn once: every evaluation of a fit reads the same prompt
                episodes = data.few_shot_episodes(task, 10**9, quality=self.hparams.prompt_quality)  # all of them
                rng = np.random.default_rng([self.hparams.eval_seed, task])
                self._test_prompts[key] = prompt_of(episodes[int(rng.integers(len(episodes)))],
                                                    self.hparams.prompt_length, mean, std, scale)
            out[task] = self._test_prompts[key]
        return out

    def policy_prefix(self, texts: list[str]):
        tasks = self.test_task_of(texts)
        prompts = self.test_prompts(tasks)
        prompt = {k: v.to(self.device) for k, v in stack_prompts([prompts[t] for t in tasks]).items()}
        return self.model.prefix(prompt=prompt)

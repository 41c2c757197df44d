"""Text reliance: how much a trained TG-DT's actions depend on its description, from training data alone.

On training segments the decoder's action error is measured twice: with each segment's own
description, and with the description of a trajectory of another training task. The ratio
other / own says how much the model reads the text: 1 means it ignores it. It is given by the step
of the episode the action is taken at, because in an episode's first steps the text (with the
return-to-go) is all the agent has to go on, while later the state history shows the task.
Segments are drawn twice: windows opening at the episode's first step (``start_share`` 1) and
uniform windows (as in training). Nothing here reads a test task.

Measured on Cheetah-dir's medium fits it tells a seed that follows both directions (x2.2) from
one that runs forward on the backward task (x1.1) before any episode is played (README).
"""

from __future__ import annotations

import numpy as np
import torch

BINS = ((0, 3), (3, 10), (10, 20), (20, 10_000))
DRAWS = (("windows opening at step 0", 1.0), ("uniform windows", 0.0))


def action_errors(module, batch: dict, texts: list[str]) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, K) squared action error of the decoder reading ``texts``, and the DT loss mask."""
    with torch.no_grad():
        predicted = module.model.decode(batch, module.text_memory(texts))
    return ((predicted.float() - batch["actions"]) ** 2).mean(-1), batch["mask"]


def other_task_texts(batch: dict, episodes: dict, rng: np.random.Generator) -> list[str]:
    """Per sample, the description of a random trajectory of another training task."""
    tasks = sorted(episodes)
    out = []
    for t in batch["task"].tolist():
        u = int(rng.choice([x for x in tasks if x != t]))
        out.append(episodes[u][int(rng.integers(len(episodes[u])))].meta["description"])
    return out


def by_step(errors: torch.Tensor, mask: torch.Tensor, timesteps: torch.Tensor) -> dict[str, float]:
    """Mean error per episode-step bin (``BINS``) over the unpadded positions, and over all of them."""
    out = {"all steps": float(errors[mask].mean())}
    for lo, hi in BINS:
        chosen = mask & (timesteps >= lo) & (timesteps < hi)
        if chosen.any():
            out[f"steps {lo}-{hi - 1}" if hi < 10_000 else f"steps {lo}+"] = float(errors[chosen].mean())
    return out


def text_reliance(module, data, segments: int = 512, seed: int = 0) -> dict[str, dict[str, dict[str, float]]]:
    """Per draw (``DRAWS``) and step bin: own-text and other-task-text action MSE and their ratio.

    ``data`` is the model's data module, set up (its ``train_episodes``, in the model's context
    length); it needs two training tasks or more. The draws are seeded by ``seed``; the module's
    mode (train / eval) is the caller's.
    """
    from torch.utils.data import DataLoader

    if len(data.train_episodes) < 2:
        raise ValueError(f"text reliance needs at least two training tasks, got {len(data.train_episodes)}")
    rng = np.random.default_rng(seed)
    device = next(module.model.parameters()).device
    out = {}
    for name, share in DRAWS:
        stream = data._stream()
        stream.seed, stream.start_share, stream.samples = seed, share, segments
        batch = next(iter(DataLoader(stream, batch_size=segments)))
        batch = {k: v.to(device) if isinstance(v, torch.Tensor) else v for k, v in batch.items()}
        own, mask = action_errors(module, batch, list(batch["description"]))
        other, _ = action_errors(module, batch, other_task_texts(batch, data.train_episodes, rng))
        own_steps, other_steps = by_step(own, mask, batch["timesteps"]), by_step(other, mask, batch["timesteps"])
        out[name] = {step: {"own_text_mse": own_steps[step], "other_task_text_mse": other_steps[step],
                            "ratio": other_steps[step] / own_steps[step]} for step in own_steps}
    return out

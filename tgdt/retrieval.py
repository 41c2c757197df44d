"""Descriptions compared in the trained text space (TBC's normalised [CLS] feature).

Data sharing (:class:`tgdt.adaptation.DataSharing`) takes the training trajectories nearest a test
description; a policy given a text that quotes no return takes its target from the training tasks
whose descriptions are nearest (:func:`retrieved_target_returns`).
"""

from __future__ import annotations

import torch


@torch.no_grad()
def text_features(module, texts: list[str], chunk: int = 256) -> torch.Tensor:
    """(N, E) unit-norm text features of ``texts`` from a trained :class:`~tgdt.model.lightning.TGDTModule`."""
    if not module.hparams.text:
        raise ValueError("a text-off model has no text space to retrieve in (it was trained with text: false)")
    was_training = module.training
    module.eval()
    try:
        out = []
        for start in range(0, len(texts), chunk):
            states, mask = module.text_encoder(texts[start : start + chunk])
            out.append(module.model.encoders.encode_text(states, mask, cls_only=True)[1])
        return torch.cat(out).float()
    finally:
        module.train(was_training)


def nearest_trajectories(module, query: str, episodes: dict[int, list], k: int) -> list[tuple[int, int, float]]:
    """The ``k`` trajectories of ``episodes`` ({task: [Episode]}) whose descriptions are nearest ``query``.

    Returns (task, index in that task's list, cosine similarity), most similar first; ties go to
    the lower task id, then the lower index, so the choice is repeatable.
    """
    if k < 1:
        raise ValueError(f"k must be a positive number of trajectories, got {k}")
    keys = [(t, i) for t in sorted(episodes) for i in range(len(episodes[t]))]
    if not keys:
        raise ValueError("no training trajectories to retrieve from")
    texts = [episodes[t][i].meta["description"] for t, i in keys]
    distinct = sorted(set(texts))
    position = {x: j for j, x in enumerate(distinct)}
    features = text_features(module, distinct + [query])
    similarity = (features[:-1] @ features[-1]).tolist()
    scored = sorted(((-similarity[position[x]], key) for x, key in zip(texts, keys)))
    return [(t, i, -s) for s, (t, i) in scored[:k]]


NEAREST_TASKS = 3  # training tasks a retrieved target return is averaged over


@torch.no_grad()
def retrieved_target_returns(module, texts: list[str]) -> list[float]:
    """Per text, the target return of the training tasks whose descriptions are nearest it.

    Each training task is described as the test tasks are (its statistics, its target under the
    model's ``zero_shot_target``); a text's target is the mean of its ``NEAREST_TASKS`` nearest
    tasks' targets, weighted by their (non-negative) cosine similarity.
    """
    from tgdt.tasks import TaskStats, describe_trajectory

    suite, targets = module.evaluation_suite(), module.training_targets()
    stats = {int(t): TaskStats(**s) for t, s in module.evaluation_context["train_stats"].items()}
    tasks = sorted(stats)
    described = [describe_trajectory(suite, t, stats[t], targets[t]).text for t in tasks]
    similarity = text_features(module, list(texts)) @ text_features(module, described).t()  # (N, tasks)
    top = similarity.topk(min(NEAREST_TASKS, len(tasks)), dim=1)
    weights = top.values.clamp(min=0) + 1e-8
    values = torch.tensor([targets[t] for t in tasks], dtype=torch.float32)[top.indices]
    return ((weights * values).sum(1) / weights.sum(1)).tolist()

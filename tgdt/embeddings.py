"""The text-behaviour space of a trained TG-DT: the paper's Figure 4 (``tgdt plot embeddings``).

TBC puts a description and the behaviour it describes close together in one unit-norm space.
:func:`alignment_features` reads that space: the normalised [CLS] text feature of one description
per training task, and the behaviour feature of segments of each task's training trajectories, with
the cosine similarity of every segment to its own trajectory's description (matched) and to another
task's description (mismatched). :func:`plot_embeddings` draws a t-SNE of both kinds of feature,
coloured by task, beside the histogram of matched and mismatched similarities. Training data only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch


@torch.no_grad()
def alignment_features(module, segments_per_task: int = 20, seed: int = 0, data_root=None) -> dict:
    """Text features (one per training task), behaviour features (``segments_per_task`` per task) and similarities."""
    from torch.utils.data import default_collate

    from tgdt.data.datamodule import datamodule_from_context

    if not module.hparams.get("text", True):
        raise ValueError("the text-off control has no text-behaviour space to plot")
    data = datamodule_from_context(module.evaluation_context, data_root=data_root, seed=seed)
    stream, rng = data._stream(), np.random.default_rng(seed)
    tasks = list(data.suite.train_tasks)
    segments = [stream.segment(t, rng) for t in tasks for _ in range(segments_per_task)]
    batch = default_collate([{k: v for k, v in s.items() if k != "same_task_negative"} for s in segments])
    model = module.model.eval()
    _, behaviour = model.encoders.encode_behaviour(batch, cls_only=True)  # (N, E)
    task_texts = [data.train_episodes[t][0].meta["description"] for t in tasks]  # one per task
    texts = list(dict.fromkeys(task_texts + list(batch["description"])))
    states, mask, (index,) = module.text_encoder.unique(texts)
    _, features = model.encoders.encode_text(states, mask, cls_only=True)
    features = features[index]
    position = {x: i for i, x in enumerate(texts)}
    own = features[[position[x] for x in batch["description"]]]  # each segment's own description
    seg_tasks = batch["task"].numpy()
    other = [(tasks.index(int(t)) + 1 + int(rng.integers(len(tasks) - 1))) % len(tasks) for t in seg_tasks]
    mismatched = features[[position[task_texts[i]] for i in other]] if len(tasks) > 1 else own[:0]
    return {
        "tasks": tasks,
        "text_features": features[: len(tasks)].numpy(),
        "behaviour_features": behaviour.numpy(),
        "behaviour_tasks": seg_tasks,
        "matched_cosine": (behaviour * own).sum(-1).numpy(),
        "mismatched_cosine": (behaviour[: len(mismatched)] * mismatched).sum(-1).numpy(),
        "benchmark": module.evaluation_context["benchmark"],
        "parameter_name": data.suite.parameter_name,
        "task_parameters": [data.suite.parameters[t] for t in tasks],
    }


def plot_embeddings(features: dict, path: str | Path, seed: int = 0) -> Path:
    """t-SNE of text and behaviour features coloured by task, and the similarity histograms, as one PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from sklearn.manifold import TSNE

    from tgdt.utils.io import atomic_path

    text, behaviour = features["text_features"], features["behaviour_features"]
    points = np.concatenate([text, behaviour])
    perplexity = float(min(30, max(2, (len(points) - 1) // 3)))
    xy = TSNE(n_components=2, perplexity=perplexity, init="pca", random_state=seed, metric="cosine").fit_transform(points)
    tasks, values = features["tasks"], features.get("task_parameters") or []
    if values and all(isinstance(v, (int, float)) for v in values):  # by the goal: angles on a cyclic map
        angle = features.get("parameter_name") == "goal_angle"
        cmap, low, high = (plt.cm.twilight, 0.0, 2 * np.pi) if angle else (plt.cm.viridis, min(values), max(values))
        colour = {t: cmap((v - low) / ((high - low) or 1)) for t, v in zip(tasks, values)}
        by = features.get("parameter_name", "task")
    else:
        colour = {t: plt.cm.viridis(i / max(1, len(tasks) - 1)) for i, t in enumerate(tasks)}
        by = "task"
    fig, (ax, hist) = plt.subplots(1, 2, figsize=(10, 4.2))
    ax.scatter(xy[len(text):, 0], xy[len(text):, 1], s=8, alpha=0.6,
               c=[colour[int(t)] for t in features["behaviour_tasks"]], label="behaviour segment")
    ax.scatter(xy[: len(text), 0], xy[: len(text), 1], s=90, marker="*", edgecolors="black", linewidths=0.6,
               c=[colour[t] for t in tasks], label="task description")
    ax.set_title(f"{features['benchmark']}: t-SNE of TBC features (colour: {by})")
    ax.legend(fontsize=8)
    ax.set_xticks([])
    ax.set_yticks([])
    bins = np.linspace(-1, 1, 41)
    hist.hist(features["matched_cosine"], bins=bins, alpha=0.7, label="matched (own description)")
    if len(features["mismatched_cosine"]):
        hist.hist(features["mismatched_cosine"], bins=bins, alpha=0.7, label="mismatched (another task's)")
    hist.set_xlabel("cosine similarity of behaviour and text features")
    hist.set_ylabel("segments")
    hist.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path

"""Fine-tuning callbacks: the decoder alone, the DT loss alone, on data chosen for one test task.

    trainer = L.Trainer(max_steps=10_000, limit_val_batches=0, callbacks=[FewShotFinetune(task=2, episodes=5)])
    trainer.fit(copy_of_pretrained, datamodule=CheetahVelDataModule(quality="medium"))

Each callback, at setup: gives the data module the pretrained model's statistics (state
normalisation, return-to-go scale, training-task statistics: the copy must see states as it was
trained to), replaces its training episodes with the ones it chooses, freezes every parameter but
the decoder's (``FewShotFinetune(tune="text")``: every parameter, learning an offset of the text
instead) and switches the module to the DT loss at its own learning rate; training stops
after ``steps`` optimiser steps. The module is changed in place: give it a copy.
"""

from __future__ import annotations

import dataclasses

import torch
from lightning.pytorch.callbacks import BaseFinetuning

# What "the decoder" is (the paper fine-tunes it with L_DT only): its blocks (its own causal
# self-attention, and the cross-attention and feed-forward layers it shares with the text-behaviour
# encoder and the unimodal encoders), its final norm and its action head. Frozen: the pretrained
# text encoder, the text layers' own self-attention and input layer, the behaviour token
# embeddings, the behaviour encoder's own self-attention, [CLS], TBC's projections and temperature,
# TBM's head, and the momentum copies. The text layers run through the shared feed-forward layers,
# so the description's keys and values are recomputed at every step. A model with token embeddings
# of its own (``decoder_tokens="own"``) trains those too.
DECODER = ("decoder_blocks", "decoder_norm", "action_head", "decoder_tokens")
TARGETS = ("model", "episodes_max", "episodes_mean")  # what an adapted copy asks for (DecoderFinetuning)
RETRIEVALS = ("nearest", "random")  # which training trajectories data sharing takes (DataSharing)
TUNES = ("decoder", "text")  # what few-shot fine-tuning trains (FewShotFinetune)


def check_rehearsal(value) -> float:
    """``value`` as FewShotFinetune's ``rehearsal`` (a share of the segments in [0, 1)), or one line saying why not."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value < 1:
        raise ValueError(f"rehearsal must be a share of the segments in [0, 1), got {value!r}")
    return float(value)


def decoder_names(model) -> list[str]:
    """The names of :data:`DECODER` that ``model`` has (a shared-token model has no ``decoder_tokens``)."""
    return [name for name in DECODER if getattr(model, name, None) is not None]


def decoder_modules(model) -> list:
    return [getattr(model, name) for name in decoder_names(model)]


class DecoderFinetuning(BaseFinetuning):
    """Fine-tune the decoder of a :class:`~tgdt.model.lightning.TGDTModule` on :meth:`episodes` for ``task``."""

    strategy = "decoder"

    def __init__(self, task: int, steps: int = 200, lr: float = 1e-4, warmup_steps: int = 0, target: str = "model"):
        """
        Args:
            task: the test task adapted to (of the checkpoint's benchmark; its val_tasks for a
                checkpoint trained with training tasks held out).
            steps: optimiser steps of fine-tuning.
            lr: AdamW's learning rate (constant after the warm-up); weight decay as the checkpoint's.
            warmup_steps: linear warm-up steps.
            target: the return the adapted copy asks for on ``task``: "model" (the model's
                ``zero_shot_target``, as zero-shot) or "episodes_max" / "episodes_mean" (the best /
                mean return of the episodes it was fine-tuned on).
        """
        super().__init__()
        if target not in TARGETS:
            raise ValueError(f"target must be one of {', '.join(TARGETS)}, got {target!r}")
        self.target = target
        for name, value, low in (("steps", steps, 1), ("warmup_steps", warmup_steps, 0)):
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
        if isinstance(lr, bool) or not isinstance(lr, (int, float)) or not 0 < lr < 1:
            raise ValueError(f"lr must be a number in (0, 1), got {lr!r}")
        self.task, self.steps, self.lr, self.warmup_steps = task, steps, float(lr), warmup_steps
        self.chosen: list[dict] = []  # what the data was: filled at setup, reported by adapt()
        self._target_return: float | None = None  # set at setup unless target is "model"
        self._start = 0

    # ---- what to train on --------------------------------------------------------------------
    def episodes(self, datamodule, pl_module) -> list:
        raise NotImplementedError

    def train_on(self, datamodule, episodes: list) -> None:
        """Make ``episodes`` (the test task's, as :meth:`episodes` chose them) the data module's training data."""
        datamodule.train_episodes = {self.task: episodes}

    # ---- Lightning hooks ---------------------------------------------------------------------
    def setup(self, trainer, pl_module, stage: str) -> None:
        if stage != "fit":
            return
        context = pl_module.evaluation_context
        if context is None:
            raise ValueError("adaptation needs a trained TG-DT (a checkpoint or a zoo model): this module has no evaluation context")
        data = trainer.datamodule
        if data is None or not hasattr(data, "few_shot_episodes"):
            raise ValueError("adaptation needs a tgdt data module (tgdt.data.datamodule) of the checkpoint's benchmark")
        if data.benchmark != context["benchmark"]:
            raise ValueError(f"the data module is {data.benchmark!r} but the model was trained on {context['benchmark']!r}")
        if list(data.suite.test_tasks) != list(context.get("val_tasks") or data.suite.test_tasks):
            raise ValueError(f"the data module holds out tasks {list(data.suite.test_tasks)}, the model {context['val_tasks']}")
        pl_module.check_test_task(self.task)
        data.load_state_dict(context)  # the pretrained statistics, not ones recomputed from the chosen data
        episodes = self.episodes(data, pl_module)
        self.train_on(data, episodes)
        returns = [e.episode_return for e in episodes]
        self._target_return = {"model": None, "episodes_max": max(returns), "episodes_mean": sum(returns) / len(returns)}[self.target]
        super().setup(trainer, pl_module, stage)  # -> freeze_before_training

    def freeze_before_training(self, pl_module) -> None:
        self.freeze(pl_module, train_bn=False)
        self.make_trainable(decoder_modules(pl_module.model))
        pl_module.finetuning = {"strategy": self.strategy, "task": self.task, "steps": self.steps, "lr": self.lr,
                                "warmup_steps": self.warmup_steps, "trained": decoder_names(pl_module.model), "target": self.target,
                                "target_return": self._target_return}

    def finetune_function(self, pl_module, epoch: int, optimizer) -> None:
        pass  # nothing is unfrozen later

    def on_fit_start(self, trainer, pl_module) -> None:
        super().on_fit_start(trainer, pl_module)
        self._start = trainer.global_step

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        if trainer.global_step - self._start >= self.steps:
            trainer.should_stop = True


class FewShotFinetune(DecoderFinetuning):
    """Few-shot fine-tuning (the paper's Table 2): ``episodes`` trajectories of the test task itself.

    They come from :meth:`~tgdt.data.datamodule.OfflineDataModule.few_shot_episodes` (the data
    module's quality unless ``quality`` is given), evenly spaced over the task's dataset, each
    described as the test task at its own return with statistics inferred from training tasks.

    ``rehearsal`` (not in the paper) is the share of the fine-tuning segments drawn from the training
    tasks' own trajectories, each read with its own description, as in training: the decoder then
    learns the test task from its few episodes without forgetting how returns and descriptions
    condition it elsewhere. 0 (the default) fine-tunes on the test task's episodes alone.

    ``share`` (not in the paper) adds the ``share`` training trajectories that :class:`DataSharing`
    would take (the nearest descriptions, each read as the test task at its own return) to the test
    task's episodes: the paper's two adaptation methods at once. The fine-tuning set is then the
    episodes and the shared trajectories together, drawn as one task's data; 0 (the default) adds none.

    ``tune="text"`` (not in the paper; prompt tuning) trains no weight at all: every parameter stays
    frozen and one offset of the text tokens, ``TGDT.text_shift`` (L_max, W, from zeros), is learned
    with the DT loss on the episodes, each read with its own return. The episodes then tell the frozen
    decoder *which* task this is, in the space its training made it read; they cannot teach it the
    episodes' quality, which the return-to-go carries. ``tune="decoder"`` (the default) is the paper's.
    """

    strategy = "few-shot"

    def __init__(self, task: int, episodes: int = 5, steps: int = 200, lr: float = 1e-4, warmup_steps: int = 0,
                 quality: str | None = None, target: str = "model", rehearsal: float = 0.0, share: int = 0,
                 tune: str = "decoder"):
        super().__init__(task, steps, lr, warmup_steps, target)
        if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
            raise ValueError(f"episodes must be a positive number of test-task trajectories, got {episodes!r}")
        self.n_episodes, self.quality, self.rehearsal = episodes, quality, check_rehearsal(rehearsal)
        self.share = check_share(share)
        self.tune = check_tune(tune)
        if self.tune == "text" and self.rehearsal:
            raise ValueError("tune='text' learns one offset of every text the copy reads; with rehearsal it would shift the "
                             "training tasks' descriptions too: use rehearsal=0")

    def train_on(self, datamodule, episodes: list) -> None:
        if not self.rehearsal:
            return super().train_on(datamodule, episodes)
        train = datamodule.train_episodes  # the training tasks' episodes, as the checkpoint trained on them
        datamodule.train_episodes = {**train, self.task: episodes}
        datamodule.task_weights = {**{t: self.rehearsal / len(train) for t in train}, self.task: 1 - self.rehearsal}

    def freeze_before_training(self, pl_module) -> None:
        super().freeze_before_training(pl_module)
        pl_module.finetuning.update(rehearsal=self.rehearsal, share=self.share, tune=self.tune)
        if self.tune == "text":
            model = pl_module.model
            self.freeze(pl_module, train_bn=False)  # the decoder too: nothing of the checkpoint moves
            ref = model.action_head[0].weight
            model.text_shift = torch.nn.Parameter(torch.zeros(pl_module.text_encoder.max_tokens, model.cfg.width,
                                                              device=ref.device, dtype=ref.dtype))
            pl_module.finetuning["trained"] = ["text_shift"]

    def episodes(self, datamodule, pl_module) -> list:
        picked = datamodule.few_shot_episodes(self.task, self.n_episodes, self.quality)
        self.chosen = [{"task": self.task, "return": round(e.episode_return, 3)} for e in picked]
        if not self.share:
            return picked
        # retrieved before the training tasks are replaced: from the data the checkpoint trained on
        shared, chosen = shared_trajectories(datamodule, pl_module, self.task, self.share)
        self.chosen += chosen
        return picked + shared


class DataSharing(DecoderFinetuning):
    """Description-guided data sharing (the paper's section 4): no test-task data at all.

    The ``k`` training trajectories whose descriptions are nearest the test task's description
    (:func:`~tgdt.retrieval.nearest_trajectories`), each described as the test task at
    that trajectory's own return (the test description with its return slot filled as training
    descriptions fill theirs), so the decoder learns from them *conditioned on the test description*.

    ``retrieval="random"`` is the control for the description's part in this: ``k`` training
    trajectories drawn uniformly (seeded by ``seed`` and the task), described and trained on in the
    same way. Not in the paper.
    """

    strategy = "share"

    def __init__(self, task: int, k: int = 2, steps: int = 200, lr: float = 1e-4, warmup_steps: int = 0,
                 target: str = "model", retrieval: str = "nearest", seed: int = 0):
        super().__init__(task, steps, lr, warmup_steps, target)
        if isinstance(k, bool) or not isinstance(k, int) or k < 1:
            raise ValueError(f"k must be a positive number of training trajectories, got {k!r} (k = 0 is plain zero-shot)")
        if retrieval not in RETRIEVALS:
            raise ValueError(f"retrieval must be one of {', '.join(RETRIEVALS)}, got {retrieval!r}")
        self.k, self.retrieval, self.seed = k, retrieval, seed

    def episodes(self, datamodule, pl_module) -> list:
        shared, self.chosen = shared_trajectories(datamodule, pl_module, self.task, self.k, self.retrieval, self.seed)
        return shared


def check_tune(value) -> str:
    """``value`` as FewShotFinetune's ``tune`` (one of :data:`TUNES`), or one line saying why not."""
    if value not in TUNES:
        raise ValueError(f"tune must be one of {', '.join(TUNES)}, got {value!r}")
    return value


def check_share(value) -> int:
    """``value`` as FewShotFinetune's ``share`` (a number of shared training trajectories, >= 0), or one line saying why not."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ValueError(f"share must be a number of training trajectories >= 0, got {value!r}")
    return value


def shared_trajectories(datamodule, pl_module, task: int, k: int, retrieval: str = "nearest", seed: int = 0) -> tuple[list, list[dict]]:
    """Data sharing's choice for ``task``: ``k`` training trajectories of ``datamodule``, each described as
    ``task`` at its own return, and what they were ({task, index, similarity, return} each).

    ``retrieval``: "nearest" (the descriptions nearest the test task's) or "random" (drawn per
    (``seed``, ``task``)); see :class:`DataSharing`.
    """
    from tgdt.model.checks import text_cache_dir
    from tgdt.retrieval import nearest_trajectories
    from tgdt.tasks import TaskStats, describe_trajectory, infer_task_stats

    query = pl_module.zero_shot_tasks([task])[0].description
    # the set training cached on disk (same data module, same texts): read, not re-encoded; a
    # no-op when the cache is already in memory (adapt() shares one across its copies)
    pl_module.text_encoder.precompute(datamodule.descriptions(), cache_dir=text_cache_dir())
    if retrieval == "nearest":
        nearest = nearest_trajectories(pl_module, query, datamodule.train_episodes, k)
    else:
        nearest = random_trajectories(datamodule.train_episodes, k, (seed, task))
    train_stats = {int(t): TaskStats(**s) for t, s in pl_module.evaluation_context["train_stats"].items()}
    stats = infer_task_stats(datamodule.suite, task, train_stats)
    shared, chosen = [], []
    for source, index, similarity in nearest:
        e = datamodule.train_episodes[source][index]
        text = describe_trajectory(datamodule.suite, task, stats, e.episode_return).text
        shared.append(dataclasses.replace(e, meta={**e.meta, "description": text, "shared_from_task": source}))
        chosen.append({"task": source, "index": index, "similarity": None if similarity is None else round(similarity, 4),
                       "return": round(e.episode_return, 3)})
    return shared, chosen


def random_trajectories(episodes: dict[int, list], k: int, seed) -> list[tuple[int, int, None]]:
    """``k`` trajectories of ``episodes`` ({task: [Episode]}) drawn uniformly without replacement, as
    (task, index, None): :func:`~tgdt.retrieval.nearest_trajectories`'s shape, with no similarity."""
    import numpy as np

    keys = [(t, i) for t in sorted(episodes) for i in range(len(episodes[t]))]
    if not 0 < k <= len(keys):
        raise ValueError(f"k must be between 1 and the {len(keys)} training trajectories, got {k}")
    picked = np.random.default_rng(seed).choice(len(keys), size=k, replace=False)
    return [(*keys[j], None) for j in picked]

"""``adapt``: one adapted copy of a pretrained TG-DT per test task, each evaluated on its own task."""

from __future__ import annotations

import copy

STRATEGIES = ("share", "few-shot")


def adapt(
    module,
    strategy: str,
    tasks: list[int] | None = None,
    *,
    k: int = 2,
    episodes: int = 5,
    steps: int = 200,
    lr: float = 1e-4,
    batch_size: int = 16,
    seed: int = 0,
    eval_episodes: int | None = None,
    eval_seed: int | None = None,
    quality: str | None = None,
    target: str = "model",
    retrieval: str = "nearest",
    rehearsal: float = 0.0,
    share: int = 0,
    tune: str = "decoder",
    data_root: str | None = None,
    progress: bool = False,
) -> dict:
    """Adapt ``module`` (never changed) to each of ``tasks`` and evaluate; the JSON of ``tgdt test`` plus "adaptation".

    Args:
        strategy: "share" (description-guided data sharing, ``k`` training trajectories; k = 0 is
            plain zero-shot) or "few-shot" (``episodes`` trajectories of the test task).
        tasks: test tasks (default: the model's evaluation tasks).
        steps, lr, batch_size: the fine-tuning: optimiser steps, AdamW rate, segments per step.
        seed: seed of the fine-tuning (segments, dropout).
        eval_episodes, eval_seed: the evaluation, as ``tgdt test``; episode i of task j (in the
            order of ``tasks``) resets with ``eval_seed + j * eval_episodes + i``, exactly as in one
            zero-shot evaluation of all tasks, so an adapted return and the zero-shot one meet the
            same initial states.
        quality: the data the few-shot episodes (or shared trajectories) come from (default: what
            the model was trained on).
        target: what each adapted copy asks for: "model" (its zero_shot_target), "episodes_max"
            or "episodes_mean" (of the episodes it was fine-tuned on); see DecoderFinetuning.
        retrieval: share: "nearest" (the paper's: the nearest descriptions) or "random" (the control:
            k training trajectories drawn uniformly); see DataSharing.
        rehearsal: few-shot: the share of the segments drawn from the training tasks' own
            trajectories (0: the test task's episodes alone, the paper's); see FewShotFinetune.
        share: few-shot: training trajectories with the nearest descriptions added to the test task's
            episodes, as data sharing takes them (0: none, the paper's); see FewShotFinetune.
        tune: few-shot: "decoder" (the paper's) or "text" (every weight frozen, one offset of the
            text tokens learned, which the copy adds to every text it reads: prompt tuning); see
            FewShotFinetune.
    """
    import lightning as L
    import torch

    from tgdt.adaptation.callbacks import (RETRIEVALS, DataSharing, FewShotFinetune, check_rehearsal, check_share,
                                           check_tune, decoder_names)
    from tgdt.data.datamodule import datamodule_from_context
    from tgdt.evaluation import aggregate
    from tgdt.model.checks import check_evaluation_options

    if strategy not in STRATEGIES:
        raise ValueError(f"strategy must be one of {', '.join(STRATEGIES)}, got {strategy!r}")
    for name, value in (("k", k), ("batch_size", batch_size)):
        if isinstance(value, bool) or not isinstance(value, int) or value < (0 if name == "k" else 1):
            raise ValueError(f"{name} must be an integer >= {0 if name == 'k' else 1}, got {value!r}")
    if retrieval not in RETRIEVALS:
        raise ValueError(f"retrieval must be one of {', '.join(RETRIEVALS)}, got {retrieval!r}")
    if check_rehearsal(rehearsal) and strategy != "few-shot":
        raise ValueError(f"rehearsal is a few-shot option (the training tasks' data beside the test task's), not {strategy!r}'s")
    if check_share(share) and strategy != "few-shot":
        raise ValueError(f"share is a few-shot option (shared training trajectories beside the test task's episodes), not {strategy!r}'s; data sharing alone is k")
    if check_tune(tune) != "decoder" and strategy != "few-shot":
        raise ValueError(f"tune is a few-shot option (what the test task's episodes train), not {strategy!r}'s")
    check_evaluation_options(tasks, eval_episodes, eval_seed)
    todo = module.zero_shot_tasks(tasks)
    n_eval = module.hparams.eval_episodes if eval_episodes is None else eval_episodes
    first_seed = module.hparams.eval_seed if eval_seed is None else eval_seed
    context = module.evaluation_context
    quality = quality or context.get("quality", "medium")
    settings = {"strategy": strategy, "steps": steps, "lr": lr, "batch_size": batch_size, "seed": seed,
                "quality": quality, "target": target, "loss": "dt",
                "trained": ["text_shift"] if tune == "text" else decoder_names(module.model)}
    settings.update({"k": k, "retrieval": retrieval} if strategy == "share"
                    else {"episodes": episodes, "rehearsal": rehearsal, "share": share, "tune": tune})
    if strategy == "share" and k == 0:  # plain zero-shot: nothing to fine-tune on
        result = module.zero_shot([t.task for t in todo], n_eval, first_seed, progress)
        result["adaptation"] = settings
        return result

    # once: every task's copy starts from the same training episodes, with the pretrained statistics
    base = datamodule_from_context(context, quality, context_length=module.hparams.context_length,
                                   batch_size=batch_size, steps_per_epoch=steps, seed=seed, data_root=data_root)
    per_task = {}
    for j, task in enumerate(todo):
        callback = (DataSharing(task.task, k, steps, lr, target=target, retrieval=retrieval, seed=seed) if strategy == "share"
                    else FewShotFinetune(task.task, episodes, steps, lr, quality=quality, target=target, rehearsal=rehearsal,
                                        share=share, tune=tune))
        data = copy.copy(base)
        data.train_episodes = dict(base.train_episodes)  # the callback replaces the copy's, not base's
        # the pretrained weights are never changed in place; the frozen text encoder's cache (token
        # states of texts: the same for every copy) is shared, not copied or re-read per task
        cache = module.text_encoder._cache
        adapted = copy.deepcopy(module, {id(cache): cache})
        torch.manual_seed(seed)
        trainer = L.Trainer(max_steps=steps, limit_val_batches=0, num_sanity_val_steps=0, logger=False,
                            enable_checkpointing=False, enable_progress_bar=progress, enable_model_summary=False,
                            callbacks=[callback], accelerator=module.device.type, devices=1)
        trainer.fit(adapted, datamodule=data)
        result = adapted.zero_shot([task.task], n_eval, first_seed + j * n_eval, progress)
        entry = result["tasks"][str(task.task)]
        entry["adaptation"] = {"data": callback.chosen, "final_loss_dt": _last_loss(trainer)}
        per_task[str(task.task)] = entry
        del adapted, trainer
    out = aggregate(module.evaluation_suite(), per_task, n_eval, first_seed)
    out["adaptation"] = settings
    return out


def _last_loss(trainer) -> float | None:
    value = trainer.callback_metrics.get("train/loss_dt")
    return None if value is None else round(float(value), 5)

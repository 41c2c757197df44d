"""``ZeroShotModule``: what every tgdt model shares, TG-DT and the baselines alike.

A model of this framework is trained on a benchmark's training tasks and judged on its test tasks
from their descriptions alone. This base class holds that contract, once:

- the *evaluation context* (the benchmark, state statistics and return-to-go scale of the training
  data, the training tasks' statistics a test description is inferred from), taken from the data
  module at setup and kept in every checkpoint;
- zero-shot evaluation as Lightning's validation (during fit) and test loops, through
  :func:`tgdt.evaluation.evaluate`, logging ``<split>/return`` (per task too, and the success rate on
  Meta-World) and writing each evaluation as JSON beside the logs;
- AdamW with decay / no-decay groups and a linear warm-up (nanoGPT's ``configure_optimizers``).

A subclass builds its network, computes its loss in ``training_step`` and says how it acts:
``make_policy(texts, target_returns)`` returns a batched policy (``reset()``, ``act(obs, rewards)``).
Its ``__init__`` takes the options every model has: ``lr``, ``weight_decay``, ``warmup_steps``,
``lr_schedule``, ``min_lr_ratio``, ``eval_episodes``, ``eval_seed``, ``eval_max_envs``,
``eval_precision``, ``eval_tasks``, ``zero_shot_target``, ``ema_decay`` (see :class:`tgdt.model.lightning.TGDTModule`).
"""

from __future__ import annotations

import lightning as L
import torch

from tgdt.model.checks import (
    check_checkpoint,
    check_device,
    check_eval_tasks,
    check_evaluation_options,
)

__all__ = ["ZeroShotModule", "decay_groups", "lr_factor"]

_FROZEN_PREFIX = "text_encoder.model."  # state_dict keys of a pretrained text encoder


class ZeroShotModule(L.LightningModule):
    # set from the data module at setup, or from a checkpoint; see tgdt.data.datamodule
    evaluation_context: dict | None = None
    # set by tgdt.adaptation on an adapted copy of TG-DT ({"lr": ..., "task": ..., ...}); None otherwise
    finetuning: dict | None = None

    def make_policy(self, texts: list[str], target_returns: list[float]):
        """A batched policy acting in ``len(texts)`` environments, one description and target return each."""
        raise NotImplementedError(f"{type(self).__name__} must say how it acts: define make_policy")

    def setup(self, stage: str) -> None:
        datamodule = getattr(self.trainer, "datamodule", None) if self._trainer is not None else None
        # an adapted copy keeps the context it was pretrained with (tgdt.adaptation)
        if datamodule is not None and hasattr(datamodule, "evaluation_context") and self.finetuning is None:
            context = datamodule.evaluation_context()
            if context is not None:
                self.evaluation_context = context
        if self.evaluation_context is not None:  # eval_tasks outside the test tasks: refused now, not after training
            check_eval_tasks(self.hparams.eval_tasks, self.evaluation_suite().test_tasks, self.evaluation_context["benchmark"])

    def evaluation_suite(self):
        """The benchmark this model is evaluated on: its test tasks, or its val_tasks for a tuning checkpoint."""
        from tgdt.tasks import load_suite

        if self.evaluation_context is None:
            raise ValueError("no evaluation context: fit with a tgdt data module or load a tgdt checkpoint")
        context = self.evaluation_context
        suite = load_suite(context["benchmark"]).with_goal_words(context.get("goal_words", "paper"))
        if context.get("val_tasks"):  # trained with training tasks held out: those are what it is evaluated on
            suite = suite.validation_split(context["val_tasks"])
        return suite

    def check_test_task(self, task) -> None:
        suite = self.evaluation_suite()
        if isinstance(task, bool) or not isinstance(task, int) or task not in suite.test_tasks:
            raise ValueError(f"task {task!r} is not a test task of {suite.name}; test tasks: {list(suite.test_tasks)}")

    def zero_shot_tasks(self, tasks=None, target: str | None = None) -> list:
        """The test tasks (default: ``eval_tasks``, else all) with the descriptions and targets they are evaluated with.

        ``target`` overrides ``zero_shot_target`` (the same choices).
        """
        from tgdt.evaluation import zero_shot_tasks
        from tgdt.tasks import TaskStats

        suite, context = self.evaluation_suite(), self.evaluation_context
        train_stats = {int(t): TaskStats(**s) for t, s in context["train_stats"].items()}
        targets = self.training_targets(target)
        todo = zero_shot_tasks(suite, train_stats, tasks if tasks is not None else self.hparams.eval_tasks, targets)
        adapted = (self.finetuning or {}).get("target_return")
        if adapted is not None:  # an adapted copy asks for the return of the episodes it learned from
            import dataclasses

            from tgdt.tasks import describe_trajectory, infer_task_stats

            for i, t in enumerate(todo):
                if t.task == self.finetuning["task"]:
                    text = describe_trajectory(suite, t.task, infer_task_stats(suite, t.task, train_stats), adapted).text
                    todo[i] = dataclasses.replace(t, description=text, target_return=float(adapted))
        return todo

    def training_targets(self, target: str | float | None = None) -> dict[int, float]:
        """Each training task's target return under ``target`` (default: ``zero_shot_target``).

        A number asks every task for that return (e.g. Prompt-DT's own fixed targets).
        """
        import math
        import numbers

        from tgdt.model.checks import ZERO_SHOT_TARGETS

        target = self.hparams.get("zero_shot_target", "expert_mean") if target is None else target
        if isinstance(target, numbers.Real) and not isinstance(target, bool):
            if not math.isfinite(target):
                raise ValueError(f"a target return must be finite, got {target!r}")
            return {int(t): float(target) for t in self.evaluation_context["train_stats"]}
        if target not in ZERO_SHOT_TARGETS:
            raise ValueError(f"zero-shot target must be a number or one of {', '.join(ZERO_SHOT_TARGETS)}, got {target!r}")
        context = self.evaluation_context
        if target == "expert_mean":
            return {int(t): float(s["expected_return"]) for t, s in context["train_stats"].items()}
        if not context.get("data_returns"):
            raise ValueError(f"zero-shot target {target!r} needs the training data's returns, which this "
                             "checkpoint's evaluation context lacks (it predates them); use 'expert_mean'")
        return {int(t): float(s[target.removeprefix("data_")]) for t, s in context["data_returns"].items()}

    def zero_shot(self, tasks=None, episodes=None, seed=None, progress=False, target: str | None = None) -> dict:
        """Evaluate on the test tasks from their descriptions alone; see :mod:`tgdt.evaluation`."""
        from tgdt.evaluation import evaluate

        check_evaluation_options(tasks, episodes, seed)
        hp, suite, todo = self.hparams, self.evaluation_suite(), self.zero_shot_tasks(tasks, target)
        was_training = self.training
        bf16 = torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=hp.get("eval_precision", "32") == "bf16")
        try:
            with bf16:
                result = evaluate(self.make_policy, suite, todo,
                                  hp.eval_episodes if episodes is None else episodes,
                                  hp.eval_seed if seed is None else seed, progress, hp.get("eval_max_envs"))
        finally:
            self.train(was_training)
        result["zero_shot_target"] = target if target is not None else hp.get("zero_shot_target", "expert_mean")
        if hp.get("guidance"):  # TG-DT's classifier-free guidance weight, when it acts with one
            result["guidance"] = float(hp.guidance)
        return result

    def validation_step(self, batch, batch_idx: int) -> None:
        self._evaluation_step("val", batch)

    def test_step(self, batch, batch_idx: int) -> None:
        self._evaluation_step("test", batch)

    def _evaluation_step(self, split: str, tasks) -> None:
        from pathlib import Path

        from tgdt.evaluation import format_result, write_result

        # the data module hands over every test task; eval_tasks narrows them. In multi-process
        # training rank 0 rolls out every episode and the others receive its result: one evaluation
        result = None
        if self.trainer.is_global_zero:
            result = self.zero_shot(self.hparams.eval_tasks if self.hparams.eval_tasks is not None else [int(t) for t in tasks])
            result["global_step"] = int(self.global_step)
        if self.trainer.world_size > 1:
            result = self.trainer.strategy.broadcast(result, src=0)
        log = {"batch_size": 1, "sync_dist": self.trainer.world_size > 1}  # the same value on every rank
        self.log(f"{split}/return", result["mean_return"], **log)
        for task, entry in result["tasks"].items():
            self.log(f"{split}/return/{task}", entry["mean_return"], **log)
        if "success_rate" in result:
            self.log(f"{split}/success_rate", result["success_rate"], **log)
        folder = Path(self.trainer.log_dir or self.trainer.default_root_dir)  # every rank: log_dir is a collective
        if self.trainer.is_global_zero:
            print(f"\n[step {self.global_step}] " + format_result(result), flush=True)
            write_result(result, folder / "zero_shot" / f"{split}_step{self.global_step}.json")

    # ---- weight averaging (``ema_decay`` > 0) -------------------------------------------------
    # An exponential moving average of the trained weights (Polyak averaging) is what validation
    # evaluates and what a checkpoint gives to test, adapt and the zoo; training goes on from the raw
    # weights. Only the trained parameters are averaged: the momentum encoders and queues are buffers
    # or EMAs of their own, and the frozen text encoder does not change. (Lightning's
    # ``EMAWeightAveraging`` averages a deep copy of the whole module: here that would copy the frozen
    # MiniLM and its text cache, hundreds of MB, and average the queues.) The first updates use
    # ``min(ema_decay, (1 + n) / (10 + n))`` after n updates, so the random initialisation fades fast.
    _ema: list[torch.Tensor] | None = None
    _ema_params: list[torch.Tensor] | None = None
    _ema_updates: int = 0

    def _averaged(self) -> list[tuple[str, torch.nn.Parameter]]:
        return [(name, p) for name, p in self.named_parameters() if p.requires_grad]

    def _state_names(self) -> list[list[str]]:
        """Every state_dict name of each averaged parameter: a shared layer (TG-DT's FFN) has several."""
        names: dict[int, list[str]] = {}
        for name, p in self.named_parameters(remove_duplicate=False):
            names.setdefault(id(p), []).append(name)
        return [names[id(p)] for _, p in self._averaged()]

    def _averaging(self) -> bool:
        return bool(self.hparams.get("ema_decay", 0.0)) and self.finetuning is None

    def on_train_batch_end(self, outputs, batch, batch_idx: int) -> None:
        if not self._averaging():
            return
        if self._ema_params is None:  # views of the parameters, found once: the optimiser updates them in place
            self._ema_params = [p.detach() for _, p in self._averaged()]
        if self._ema is None:
            self._ema, self._ema_updates = [p.clone() for p in self._ema_params], 0
        decay = min(float(self.hparams.ema_decay), (1 + self._ema_updates) / (10 + self._ema_updates))
        torch._foreach_lerp_(self._ema, self._ema_params, 1.0 - decay)
        self._ema_updates += 1

    def _swap_average(self) -> None:
        """Exchange the raw weights and their average (called in pairs: before and after an evaluation)."""
        if self._ema is None:
            return
        with torch.no_grad():
            for (_, p), average in zip(self._averaged(), self._ema):
                raw = p.detach().clone()
                p.copy_(average)
                average.copy_(raw)

    def on_validation_epoch_start(self) -> None:
        self._swap_average()

    def on_validation_epoch_end(self) -> None:
        self._swap_average()

    def on_train_end(self) -> None:
        if self._ema is not None:  # the fit ends holding the average, as its last checkpoint does
            self._swap_average()
            self._ema = None

    # ---- what a checkpoint keeps ------------------------------------------------------------
    # A model with a pretrained ``text_encoder`` (tgdt.model.text_encoder) that stays frozen does not
    # store its weights (~90 MB that ship with its package); loading checks the installed one is the
    # same file and puts its weights back.
    def on_save_checkpoint(self, checkpoint: dict) -> None:
        checkpoint["tgdt"] = {"evaluation_context": self.evaluation_context,
                              "module": f"{type(self).__module__}.{type(self).__qualname__}"}
        if self._ema is not None:  # the average is the model; the raw weights stay beside it for a resumed fit
            state = checkpoint["state_dict"]
            checkpoint["tgdt"]["raw_weights"] = {name: state[name] for name, _ in self._averaged()}
            checkpoint["tgdt"]["ema_updates"] = self._ema_updates
            for names, average in zip(self._state_names(), self._ema):
                state.update({name: average.detach().clone() for name in names})
        encoder = getattr(self, "text_encoder", None)
        if encoder is not None:
            checkpoint["tgdt"]["text_encoder"] = encoder.identity()
            if encoder.frozen:
                for key in [k for k in checkpoint["state_dict"] if k.startswith(_FROZEN_PREFIX)]:
                    del checkpoint["state_dict"][key]

    def on_load_checkpoint(self, checkpoint: dict) -> None:
        saved = checkpoint.get("tgdt")
        if saved is None:
            raise ValueError("not a tgdt checkpoint: it has no 'tgdt' entry (evaluation context, text encoder)")
        self.evaluation_context = saved["evaluation_context"]
        raw = saved.get("raw_weights")
        if raw is not None and self._trainer is not None and self.trainer.state.fn == "fit":
            # a resumed fit trains on from the raw weights and keeps averaging; anything else loads the average
            state = checkpoint["state_dict"]
            self._ema = [state[name].clone() for name, _ in self._averaged()]
            self._ema_updates = int(saved.get("ema_updates", 0))
            for names, (name, _) in zip(self._state_names(), self._averaged()):
                state.update({alias: raw[name] for alias in names})
        encoder = getattr(self, "text_encoder", None)
        if encoder is not None and encoder.frozen:
            mine = encoder.identity()
            if saved["text_encoder"]["weights_sha256"] != mine["weights_sha256"]:
                raise ValueError(
                    f"checkpoint was trained with text encoder {saved['text_encoder']}, but {mine} is installed"
                )
            for key, value in encoder.model.state_dict().items():
                checkpoint["state_dict"].setdefault(_FROZEN_PREFIX + key, value)

    @classmethod
    def from_checkpoint(cls, path, device: str = "cpu") -> ZeroShotModule:
        """A tgdt checkpoint loaded onto ``device``; a missing, damaged or foreign file is one ``ValueError`` line.

        Called on this base class, it loads whichever tgdt model the checkpoint holds (TG-DT or a baseline).
        """
        import io

        map_location = check_device(device)
        data = check_checkpoint(path)
        target = cls
        if cls is ZeroShotModule:
            target = checkpoint_class(data, path)
        try:
            return target.load_from_checkpoint(io.BytesIO(data), map_location=map_location, weights_only=False)
        except (RuntimeError, KeyError) as err:  # e.g. a state dict that does not fit this tgdt's model
            raise ValueError(f"{path}: does not load into this tgdt's model ({str(err).strip().splitlines()[0]})") from err

    def configure_optimizers(self):
        """AdamW with two groups, as nanoGPT: weight decay on the matrices of linear layers only.

        Biases, LayerNorm weights, embeddings (timesteps, [CLS]) and the TBC temperature are not
        decayed: shrinking them towards 0 has no regularising meaning (a temperature pulled to 1,
        a LayerNorm gain to 0). Linear warm-up of ``warmup_steps``, then ``lr_schedule``.
        """
        hp = self.hparams
        decay, no_decay = decay_groups(self)
        if not decay and not no_decay:
            raise ValueError("every parameter is frozen: nothing to train")
        lr, warmup, kind = hp.lr, hp.warmup_steps, hp.lr_schedule
        if self.finetuning is not None:  # an adapted copy: tgdt.adaptation sets its own rate
            lr, warmup, kind = self.finetuning["lr"], self.finetuning["warmup_steps"], "constant"
        optimizer = torch.optim.AdamW(
            [{"params": decay, "weight_decay": hp.weight_decay}, {"params": no_decay, "weight_decay": 0.0}], lr=lr
        )
        total, tail = None, hp.get("dt_only_steps", 0)  # baselines have no DT-only phase
        if kind != "constant":
            total = self.trainer.estimated_stepping_batches
            if total == float("inf") or total <= warmup:
                raise ValueError(f"lr_schedule '{kind}' needs trainer.max_steps above warmup_steps ({hp.warmup_steps}), "
                                 f"got {self.trainer.max_steps}")
            total = int(total)
        if kind == "dt_only_cosine" and not 0 < tail <= total - warmup:
            raise ValueError(f"lr_schedule 'dt_only_cosine' decays over the DT-only phase: it needs dt_only_steps in "
                             f"[1, max_steps - warmup_steps] ({total - warmup}), got {tail}")
        schedule = torch.optim.lr_scheduler.LambdaLR(
            optimizer, lambda step: lr_factor(step, warmup, kind, total, hp.min_lr_ratio, tail)
        )
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": schedule, "interval": "step"}}



def checkpoint_class(data: bytes, path) -> type[ZeroShotModule]:
    """The tgdt model class a checkpoint was written by (older checkpoints, which do not say: TG-DT)."""
    import importlib
    import io

    saved = torch.load(io.BytesIO(data), map_location="cpu", weights_only=False).get("tgdt") or {}
    name = saved.get("module", "tgdt.model.lightning.TGDTModule")
    module_name, _, class_name = name.rpartition(".")
    if not module_name.startswith("tgdt."):
        raise ValueError(f"{path}: names model class {name!r}, which is not a tgdt model")
    found = getattr(importlib.import_module(module_name), class_name, None)
    if isinstance(found, type) and issubclass(found, ZeroShotModule):
        return found
    raise ValueError(f"{path}: names model class {name!r}, which is not a tgdt model")


# the schedules after the warm-up that lr_factor knows (check_options refuses any other)
LR_SCHEDULES = ("constant", "cosine", "dt_only_cosine")


def lr_factor(step: int, warmup: int, schedule: str = "constant", total: int | None = None, min_ratio: float = 0.1,
              tail: int = 0) -> float:
    """The learning rate at optimiser step ``step`` as a fraction of ``lr``: linear warm-up, then constant, a cosine
    from the warm-up's end to ``total`` ("cosine"), or constant with a cosine over the last ``tail`` steps
    ("dt_only_cosine": the DT-only phase)."""
    import math

    if step < warmup:
        return (step + 1) / warmup
    if schedule == "constant":
        return 1.0
    start = total - tail if schedule == "dt_only_cosine" else warmup
    if step < start:
        return 1.0
    progress = min(1.0, (step - start) / max(1, total - start))
    return min_ratio + (1 - min_ratio) * 0.5 * (1 + math.cos(math.pi * progress))


def decay_groups(module: torch.nn.Module) -> tuple[list[torch.nn.Parameter], list[torch.nn.Parameter]]:
    """The trainable parameters of ``module``, split into (weights of ``nn.Linear``, everything else).

    Shared modules are counted once; frozen ones (the momentum encoders, a frozen text encoder)
    are left out, as an optimiser must only hold parameters that get gradients.
    """
    linear_weights = {id(m.weight) for m in module.modules() if isinstance(m, torch.nn.Linear)}
    decay, no_decay, seen = [], [], set()
    for _, p in module.named_parameters():  # named_parameters yields a shared parameter once
        if not p.requires_grad or id(p) in seen:
            continue
        seen.add(id(p))
        (decay if id(p) in linear_weights else no_decay).append(p)
    return decay, no_decay

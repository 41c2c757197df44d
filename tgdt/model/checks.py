"""Checks of what a user hands TG-DT: module options, evaluation options, checkpoints, devices, caches.

Each refuses a bad value with one ``ValueError`` line that names the value and what is allowed;
``tgdt``'s command line prints that line (no traceback).
"""

from __future__ import annotations

import torch

from tgdt.model.text_encoder import DEFAULT_TEXT_ENCODER


# the return a zero-shot episode asks for: see TGDTModule's zero_shot_target
ZERO_SHOT_TARGETS = ("expert_mean", "data_mean", "data_q75", "data_q90", "data_max")


def check_options(options: dict) -> None:
    """Refuse a bad :class:`TGDTModule` option in one line that names its value and what is allowed."""
    import math
    import numbers
    from pathlib import Path

    def fail(name: str, allowed: str):
        raise ValueError(f"{name} must be {allowed}, got {options[name]!r}")

    def integer(x) -> bool:
        return isinstance(x, numbers.Integral) and not isinstance(x, bool)

    def number(x) -> bool:
        return isinstance(x, numbers.Real) and not isinstance(x, bool) and math.isfinite(x)

    for name in ("state_dim", "act_dim", "context_length", "width", "layers", "heads", "eval_episodes"):
        if not (integer(options[name]) and options[name] > 0):
            fail(name, "a positive integer")
    for name in ("tbm_anchors", "text_trainable_layers", "warmup_steps", "eval_seed"):
        if not (integer(options[name]) and options[name] >= 0):
            fail(name, "an integer >= 0")
    if not (integer(options.get("dt_only_steps", 0)) and options.get("dt_only_steps", 0) >= 0):
        fail("dt_only_steps", "an integer >= 0")
    if options["width"] % options["heads"]:
        fail("heads", f"a divisor of width {options['width']}")
    for name in ("dropout", "attention_dropout"):
        if not (number(options[name]) and 0 <= options[name] < 1):
            fail(name, "a probability in [0, 1)")
    if not (number(options["lr"]) and options["lr"] > 0):
        fail("lr", "a positive number")
    for name in ("weight_decay", "weight_tbc", "weight_tbm", "weight_dt", "goal_weight"):
        if name in options and not (number(options[name]) and options[name] >= 0):
            fail(name, "a number >= 0")
    from tgdt.model.zero_shot import LR_SCHEDULES

    if options["lr_schedule"] not in LR_SCHEDULES:
        fail("lr_schedule", ", ".join(f"'{k}'" for k in LR_SCHEDULES[:-1]) + f" or '{LR_SCHEDULES[-1]}'")
    if not (number(options["min_lr_ratio"]) and 0 <= options["min_lr_ratio"] <= 1):
        fail("min_lr_ratio", "a number in [0, 1]")
    if options["eval_max_envs"] is not None and not (integer(options["eval_max_envs"]) and options["eval_max_envs"] > 0):
        fail("eval_max_envs", "null (every episode at once) or a positive integer")
    from tgdt.model.tgdt import DECODER_TOKENS

    if options.get("decoder_tokens", "shared") not in DECODER_TOKENS:
        fail("decoder_tokens", "'shared' or 'own'")
    if not (number(options.get("ema_decay", 0.0)) and 0 <= options.get("ema_decay", 0.0) < 1):
        fail("ema_decay", "0 (no averaging) or a decay in (0, 1), e.g. 0.995")
    if not (number(options.get("text_dropout", 0.0)) and 0 <= options.get("text_dropout", 0.0) < 1):
        fail("text_dropout", "a probability in [0, 1)")
    if not (number(options.get("guidance", 0.0)) and options.get("guidance", 0.0) >= 0):
        fail("guidance", "a number >= 0 (0: no guidance)")
    if options.get("guidance", 0.0) and not (options["text"] and options.get("text_dropout", 0.0) > 0):
        raise ValueError(f"guidance {options['guidance']!r} needs a model trained with text_dropout > 0 and text true "
                         "(its no-text branch is untrained otherwise); set guidance 0 or train with text_dropout")
    if options.get("goal_weight", 0.0) and not options["text"]:
        raise ValueError(f"goal_weight {options['goal_weight']!r} reads the goal from the text: it needs text true "
                         "(the text-off control has none); set goal_weight 0")
    if options["eval_precision"] not in ("32", "bf16"):
        fail("eval_precision", "'32' or 'bf16'")
    if options["zero_shot_target"] not in ZERO_SHOT_TARGETS:
        fail("zero_shot_target", "one of " + ", ".join(repr(t) for t in ZERO_SHOT_TARGETS))
    for name in ("tbc", "tbm", "text", "text_digits", "text_numbers", "text_angles", "goal_in_dt_only"):
        if name in options and not isinstance(options[name], bool):
            fail(name, "true or false")
    if options.get("goal_in_dt_only") and not options.get("goal_weight", 0.0):
        raise ValueError("goal_in_dt_only true keeps goal_weight's reading on in the DT-only phase: it needs "
                         "goal_weight > 0; set goal_weight or goal_in_dt_only false")
    tasks = options["eval_tasks"]
    if tasks is not None and not (isinstance(tasks, (list, tuple)) and tasks and all(integer(t) for t in tasks)):
        fail("eval_tasks", "null (every test task) or a non-empty list of test task ids")
    encoder, allowed = options["text_encoder"], f"{DEFAULT_TEXT_ENCODER!r}, a local folder or a cached Hugging Face Hub id"
    if not isinstance(encoder, str) or not encoder.strip():
        fail("text_encoder", allowed)
    folder = Path(encoder).expanduser()
    if encoder.startswith(("/", ".", "~")) and not folder.is_dir():
        raise ValueError(f"text_encoder {encoder!r} is not a folder; give {allowed}")
    if folder.is_dir() and not (folder / "config.json").is_file():
        raise ValueError(f"text_encoder {encoder!r} is a folder without a model (no config.json); give {allowed}")


def check_eval_tasks(eval_tasks, test_tasks, benchmark: str) -> None:
    """``eval_tasks`` (None: all) must be test tasks: refused before training, not after it."""
    if eval_tasks is not None and any(t not in test_tasks for t in eval_tasks):
        raise ValueError(f"eval_tasks must be test tasks of {benchmark} ({list(test_tasks)}), got {list(eval_tasks)}")


def check_evaluation_options(tasks=None, episodes=None, seed=None) -> None:
    """Zero-shot options (None: the model's own): test task ids, episodes per task, reset seed."""
    import numbers

    def integer(x) -> bool:
        return isinstance(x, numbers.Integral) and not isinstance(x, bool)

    if tasks is not None and not (isinstance(tasks, (list, tuple)) and tasks and all(integer(t) for t in tasks)):
        raise ValueError(f"tasks must be null (every test task) or a non-empty list of test task ids, got {tasks!r}")
    if episodes is not None and not (integer(episodes) and episodes > 0):
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    if seed is not None and not (integer(seed) and seed >= 0):
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")


def check_checkpoint(path) -> bytes:
    """The bytes of the tgdt checkpoint at ``path``; a missing, damaged or foreign file is one line."""
    import io
    from pathlib import Path

    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{path} is a folder, not a checkpoint file (tgdt fit writes <run>/checkpoints/last.ckpt)")
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {path}")
    data = path.read_bytes()  # an OSError here (permissions) is not damage: reported as it is
    try:
        checkpoint = torch.load(io.BytesIO(data), map_location="cpu", weights_only=False)
    except Exception as err:  # arbitrary bytes: unpickling, zip, EOF, OS or runtime errors alike
        raise ValueError(f"{path}: not a tgdt checkpoint (truncated or corrupt?)") from err
    if not isinstance(checkpoint, dict) or "tgdt" not in checkpoint:
        raise ValueError(f"{path}: not a tgdt checkpoint: it has no 'tgdt' entry (evaluation context, text encoder)")
    return data


def check_device(device) -> torch.device:
    """``device`` as a torch device that this machine has; else one line saying what it has."""
    try:
        found = torch.device(device)
    except (RuntimeError, TypeError, ValueError):
        raise ValueError(f"device must be a torch device such as 'cpu' or 'cuda', got {device!r}") from None
    if found.type != "cpu":
        backend = getattr(torch, found.type, None)
        available = bool(backend is not None and hasattr(backend, "is_available") and backend.is_available())
        count = backend.device_count() if available and hasattr(backend, "device_count") else int(available)
        if (found.index or 0) >= count:
            raise ValueError(f"device {device!r} is not available: this machine has {count} {found.type} device(s); use 'cpu'")
    return found


def text_cache_dir():
    """Where a frozen text encoder keeps its token states: ``$TGDT_TEXT_CACHE``, else ``TEXT_CACHE``."""
    import os

    from tgdt.model.text_encoder import TEXT_CACHE
    from tgdt.utils.io import check_folder

    raw = os.environ.get("TGDT_TEXT_CACHE") or TEXT_CACHE
    what = f"TGDT_TEXT_CACHE={raw}" if os.environ.get("TGDT_TEXT_CACHE") else f"the text cache {raw}"
    return check_folder(raw, what, "point TGDT_TEXT_CACHE at a folder for the text encoder's token states")

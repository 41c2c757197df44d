"""Pretrained TG-DT folders: ``config.json`` + ``model.safetensors`` + ``README.md`` (a model card).

What :class:`~tgdt.model.lightning.TGDTModule` writes through ``huggingface_hub``'s
``PyTorchModelHubMixin`` (``save_pretrained`` / ``from_pretrained`` / ``push_to_hub``):

- ``config.json``: the module's constructor arguments (the model config), its evaluation context
  (benchmark, state statistics, return-to-go scale, training-task statistics and the training
  data's returns: all that acting on a test task needs) and the text encoder's id and sha256;
- ``model.safetensors``: the weights that act and adapt, once each (the feed-forward layers shared by
  the encoders and the decoder are stored under their first name). Not stored: the momentum encoders
  and the queues (training state; a loaded model's momentum copy starts equal to its encoders), the
  auxiliary goal head of ``goal_weight`` (it trains the text layers and never acts),
  the optimiser, and a frozen text encoder's weights (they ship with its package and are checked
  against config.json's sha256 on load). Saved with ``max_shard_size``, weights over that size are
  split, as the Hub's sharded checkpoints are (``huggingface_hub.save_torch_state_dict``):
  ``model-00001-of-0000N.safetensors`` ... and ``model.safetensors.index.json`` naming each tensor's file.

Loading is strict: any weight the file lacks (other than the aliases of a stored one) or holds
beyond the model is an error. Nothing is unpickled.
"""

from __future__ import annotations

import json
from pathlib import Path

import torch

WEIGHTS = "model.safetensors"
INDEX = "model.safetensors.index.json"  # a sharded checkpoint: {"weight_map": {tensor: shard file}}
CONFIG = "config.json"
MAX_SHARD_SIZE = "5GB"  # huggingface_hub's default: below it the weights are one model.safetensors
TRAINING_STATE = ("model.encoders_m.", "model.text_queue", "model.behaviour_queue", "model.id_queue", "model.queue_ptr",
                  "goal_head.")
FROZEN_TEXT = "text_encoder.model."


def inference_state_dict(module) -> dict[str, torch.Tensor]:
    """The stored weights: one name per tensor, no training state, no frozen text encoder."""
    out, seen = {}, set()
    for name, tensor in module.state_dict(keep_vars=False).items():
        if name.startswith(TRAINING_STATE) or (module.text_encoder.frozen and name.startswith(FROZEN_TEXT)):
            continue
        key = _storage_key(tensor)
        if key in seen:  # an alias of a stored tensor (a shared module)
            continue
        seen.add(key)
        out[name] = tensor.detach().contiguous().clone()
    return out


def hub_config(module) -> dict:
    if module.evaluation_context is None:
        raise ValueError("only a trained model can be saved as pretrained: it has no evaluation context")
    from tgdt import __version__

    return {**dict(module.hparams), "evaluation_context": module.evaluation_context,
            "text_encoder_identity": module.text_encoder.identity(), "tgdt_version": __version__}


def save(module, folder: Path, max_shard_size: int | str = MAX_SHARD_SIZE) -> None:
    """The weights as ``model.safetensors``, or as shards of at most ``max_shard_size`` and their index."""
    from huggingface_hub import save_torch_state_dict

    save_torch_state_dict(inference_state_dict(module), Path(folder), max_shard_size=max_shard_size,
                          metadata={"format": "pt", "library": "tgdt"})


def weight_files(folder: Path) -> list[str]:
    """The names of ``folder``'s weight files: ``model.safetensors``, or the index and the shards it names."""
    folder = Path(folder)
    if not (folder / INDEX).exists():
        return [WEIGHTS]
    return [INDEX, *_shards(folder / INDEX)]


def _shards(index: Path) -> list[str]:
    return sorted(set(_weight_map(index).values()))


def _weight_map(index: Path) -> dict[str, str]:
    """The index's {tensor: shard file}, each file a .safetensors name in the index's own folder."""
    try:
        weight_map = dict(json.loads(Path(index).read_text())["weight_map"])
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
        raise ValueError(f"{index}: not a readable safetensors index ({err!r})") from err
    bad = [f for f in weight_map.values() if not isinstance(f, str) or Path(f).name != f or not f.endswith(".safetensors")]
    if bad:
        raise ValueError(f"{index}: shard {bad[0]!r} is not a .safetensors file name in its folder")
    return weight_map


def read_weights(folder: Path, map_location: str = "cpu") -> dict[str, torch.Tensor]:
    """Every stored tensor of ``folder``, from ``model.safetensors`` or from the shards its index names.

    Each shard must hold exactly the tensors the index assigns it; otherwise, or when a file is
    missing or unreadable, one ``ValueError`` names the file.
    """
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    folder = Path(folder)
    if not (folder / INDEX).exists():
        try:
            return load_file(str(folder / WEIGHTS), device=str(map_location))
        except (OSError, SafetensorError) as err:
            raise ValueError(f"{folder}/{WEIGHTS}: not a readable safetensors file ({err})") from err
    weight_map = _weight_map(folder / INDEX)
    weights: dict[str, torch.Tensor] = {}
    for shard in sorted(set(weight_map.values())):
        try:
            part = load_file(str(folder / shard), device=str(map_location))
        except (OSError, SafetensorError) as err:
            raise ValueError(f"{folder}/{shard}: not a readable safetensors file ({err})") from err
        assigned = {name for name, file in weight_map.items() if file == shard}
        if set(part) != assigned:
            odd = sorted(set(part) ^ assigned)
            raise ValueError(f"{folder}/{shard} does not match {INDEX}: {odd[0]} is "
                             f"{'in the shard only' if odd[0] in part else 'missing from the shard'}")
        weights.update(part)
    return weights


def load(cls, folder: Path, map_location: str = "cpu", **init_kwargs):
    """A module built from ``folder``'s config.json and loaded strictly from its weights (one file or shards)."""
    folder = Path(folder)
    try:
        config = json.loads((folder / CONFIG).read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ValueError(f"{folder}: no readable {CONFIG} ({err})") from err
    missing_keys = [k for k in ("evaluation_context", "text_encoder_identity") if k not in config]
    if missing_keys:
        raise ValueError(f"{folder}/{CONFIG}: not a tgdt pretrained config (no {', '.join(missing_keys)})")
    module = cls(**init_kwargs)
    mine = module.text_encoder.identity()
    if module.text_encoder.frozen and config["text_encoder_identity"]["weights_sha256"] != mine["weights_sha256"]:
        raise ValueError(f"{folder}: trained with text encoder {config['text_encoder_identity']}, but {mine} is installed")
    weights = read_weights(folder, map_location)
    source = folder / (INDEX if (folder / INDEX).exists() else WEIGHTS)
    expected = module.state_dict()
    unexpected = sorted(set(weights) - set(expected))
    aliases = _aliases(module)
    covered = {alias for name in weights for alias in aliases.get(name, [name])}
    missing = sorted(k for k in expected if k not in covered and not k.startswith(TRAINING_STATE)
                     and not (module.text_encoder.frozen and k.startswith(FROZEN_TEXT)))
    if missing or unexpected:
        detail = (f"missing {missing[:3]}{'...' if len(missing) > 3 else ''}" if missing else "") + \
                 (f" unexpected {unexpected[:3]}{'...' if len(unexpected) > 3 else ''}" if unexpected else "")
        raise ValueError(f"{source} does not fit this tgdt model: {detail.strip()}")
    shapes = [k for k, v in weights.items() if v.shape != expected[k].shape]
    if shapes:
        raise ValueError(f"{source} does not fit this tgdt model: {shapes[0]} is {tuple(weights[shapes[0]].shape)}, "
                         f"the model's {tuple(expected[shapes[0]].shape)}")
    module.load_state_dict(weights, strict=False)
    module.model.encoders_m.load_state_dict(module.model.encoders.state_dict())  # the momentum copy starts equal
    module.evaluation_context = config["evaluation_context"]
    return module.to(map_location).eval()


def _aliases(module) -> dict[str, list[str]]:
    """Every state-dict name -> all names of the same tensor (shared modules)."""
    groups: dict[tuple, list[str]] = {}
    for name, tensor in module.state_dict(keep_vars=True).items():
        groups.setdefault(_storage_key(tensor), []).append(name)
    return {name: names for names in groups.values() for name in names}


def _storage_key(tensor: torch.Tensor) -> tuple:
    """Equal for the names of one shared tensor."""
    return tensor.untyped_storage().data_ptr(), tensor.storage_offset(), tuple(tensor.shape)

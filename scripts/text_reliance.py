"""How much a trained model's actions depend on the description, by episode step.

    python scripts/text_reliance.py --model zoo:cheetah_dir-medium \
        --out results/diagnostics/text_reliance_cheetah_dir-medium.json

On training segments (the model's own data module: training tasks only), the decoder's action
error is measured twice: with each segment's own description, and with the description of a
trajectory of another training task. The ratio other / own says how much the model reads the
text: 1 means it ignores it. It is given by the step in the episode the action is taken at,
because in an episode's first steps the text (with the return-to-go) is all the agent has to go
on, while later the state history shows the task. Segments are drawn twice: windows opening at
the episode's first step (``start_share`` 1) and uniform windows (as in training).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

BINS = ((0, 3), (3, 10), (10, 20), (20, 10_000))


def action_errors(module, batch: dict, texts: list[str]):
    """(B, K) squared action error of the decoder reading ``texts``, and the DT loss mask."""
    import torch

    model = module.model
    states, mask, indices = module.text_encoder.unique(texts)
    with torch.no_grad():
        text, _ = model.encoders.encode_text(states, mask)
        predicted = model.decode(batch, model.text_memory(text, mask, indices[0]))
    return ((predicted - batch["actions"]) ** 2).mean(-1), batch["mask"]


def other_task_texts(batch: dict, episodes: dict, rng: np.random.Generator) -> list[str]:
    """Per sample, the description of a random trajectory of another training task."""
    tasks = sorted(episodes)
    out = []
    for t in batch["task"].tolist():
        u = int(rng.choice([x for x in tasks if x != t]))
        out.append(episodes[u][int(rng.integers(len(episodes[u])))].meta["description"])
    return out


def by_step(errors, mask, timesteps) -> dict[str, float]:
    out = {}
    for lo, hi in BINS:
        chosen = mask & (timesteps >= lo) & (timesteps < hi)
        if chosen.any():
            out[f"steps {lo}-{hi - 1}" if hi < 10_000 else f"steps {lo}+"] = float(errors[chosen].mean())
    return out


def main() -> None:
    from tgdt.cli import _add_model_arguments, _load_model

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_model_arguments(parser)  # --ckpt_path / --model, as tgdt test takes them
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--segments", type=int, default=512, help="segments per draw (default 512)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--data_root", default=None, help="dataset root (default: the usual, $TGDT_DATA or ~/.cache/tgdt/datasets)")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    if args.segments < 1:
        sys.exit(f"--segments must be positive, got {args.segments}")

    from torch.utils.data import DataLoader

    from tgdt.data.datamodule import datamodule_from_context
    from tgdt.utils.io import write_text_atomic
    from tgdt.utils.machine import cpu

    module = _load_model(args).eval()
    if not module.hparams.get("text", True):
        sys.exit("the model is the text-off control: it reads no description")
    context = module.evaluation_context
    # its training tasks and statistics, in windows of its own context length
    data = datamodule_from_context(context, seed=args.seed, data_root=args.data_root,
                                   context_length=module.model.cfg.context_length)
    if len(data.train_episodes) < 2:
        sys.exit("text reliance needs at least two training tasks")
    rng = np.random.default_rng(args.seed)
    result = {"source": args.model or str(args.ckpt_path), "benchmark": context["benchmark"],
              "quality": context.get("quality", "medium"), "segments": args.segments, "seed": args.seed,
              "cpu": cpu(), "draws": {}}
    for name, share in (("windows opening at step 0", 1.0), ("uniform windows", 0.0)):
        stream = data._stream()
        stream.start_share, stream.samples = share, args.segments
        batch = next(iter(DataLoader(stream, batch_size=args.segments)))
        own, mask = action_errors(module, batch, list(batch["description"]))
        other, _ = action_errors(module, batch, other_task_texts(batch, data.train_episodes, rng))
        own_steps, other_steps = by_step(own, mask, batch["timesteps"]), by_step(other, mask, batch["timesteps"])
        result["draws"][name] = {
            step: {"own_text_mse": own_steps[step], "other_task_text_mse": other_steps[step],
                   "ratio": other_steps[step] / own_steps[step]}
            for step in own_steps
        }
    write_text_atomic(args.out, json.dumps(result, indent=1) + "\n")
    for name, rows in result["draws"].items():
        print(name)
        for step, row in rows.items():
            print(f"  {step:>11}: own text {row['own_text_mse']:.4f}, another task's {row['other_task_text_mse']:.4f}"
                  f" (x{row['ratio']:.2f})")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

"""How much a trained model's actions depend on the description, by episode step.

    python scripts/text_reliance.py --model zoo:cheetah_dir-medium \
        --out results/diagnostics/text_reliance_cheetah_dir-medium.json

What it measures and why: :mod:`tgdt.reliance`. Training tasks only: nothing here reads a test task.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main() -> None:
    from tgdt.cli import _add_model_arguments, _load_model

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_model_arguments(parser)  # --ckpt_path / --model / --device, as tgdt test takes them
    parser.add_argument("--segments", type=int, default=512, help="segments per draw (default 512)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--data_root", default=None, help="dataset root (default: the usual, $TGDT_DATA or ~/.cache/tgdt/datasets)")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    if args.segments < 1:
        sys.exit(f"--segments must be positive, got {args.segments}")

    from tgdt.data.datamodule import datamodule_from_context
    from tgdt.reliance import text_reliance
    from tgdt.utils.io import write_text_atomic
    from tgdt.utils.machine import cpu

    module = _load_model(args).eval()
    if not module.hparams.get("text", True):
        sys.exit("the model is the text-off control: it reads no description")
    context = module.evaluation_context
    # its training tasks and statistics, in windows of its own context length
    data = datamodule_from_context(context, seed=args.seed, data_root=args.data_root,
                                   context_length=module.model.cfg.context_length)
    result = {"source": args.model or str(args.ckpt_path), "benchmark": context["benchmark"],
              "quality": context.get("quality", "medium"), "segments": args.segments, "seed": args.seed,
              "cpu": cpu(), "draws": text_reliance(module, data, args.segments, args.seed)}
    write_text_atomic(args.out, json.dumps(result, indent=1) + "\n")
    for name, rows in result["draws"].items():
        print(name)
        for step, row in rows.items():
            print(f"  {step:>11}: own text {row['own_text_mse']:.4f}, another task's {row['other_task_text_mse']:.4f}"
                  f" (x{row['ratio']:.2f})")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    try:
        main()
    except (ValueError, FileNotFoundError) as err:  # a bad --model / --ckpt_path, a single training task, no dataset: one line, nothing written
        sys.exit(f"text_reliance: {err}")

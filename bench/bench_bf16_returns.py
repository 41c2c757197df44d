"""Zero-shot returns of trained checkpoints in fp32 and under bf16 autocast: what bf16 inference changes.

    python bench/bench_bf16_returns.py --out bench/results/bf16_inference_cheetah_vel.json \
        runs/acceptance/cheetah_vel/full/seed*/version_0/checkpoints/last.ckpt

Each checkpoint is evaluated twice through ``TGDTModule.zero_shot`` (its test tasks, 50 episodes
each, the same reset seeds): fp32, then with ``eval_precision = "bf16"`` (the rollouts under
``torch.autocast("cpu", dtype=torch.bfloat16)``, what ``--model.eval_precision bf16`` does), timing
both. The precision is set on the module, not by an autocast around the call: ``zero_shot`` opens
its own autocast, which would switch an outer one off.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import torch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoints", nargs="+", help="TG-DT checkpoints (one per seed)")
    parser.add_argument("--out", required=True, help="JSON file to write")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    import numpy as np

    from tgdt.evaluation import write_result
    from tgdt.model.lightning import TGDTModule
    from tgdt.utils.machine import cpu

    rows = []
    for path in args.checkpoints:
        module = TGDTModule.from_checkpoint(path)
        row = {"checkpoint": path}
        for precision in ("fp32", "bf16"):
            module.hparams.eval_precision = "bf16" if precision == "bf16" else "32"  # zero_shot's own autocast
            start = time.perf_counter()
            result = module.zero_shot(episodes=args.episodes)
            row[f"seconds_{precision}"] = time.perf_counter() - start
            row[f"mean_return_{precision}"] = result["mean_return"]
        rows.append(row)
        print(json.dumps(row), flush=True)
    fp32 = np.array([r["mean_return_fp32"] for r in rows])
    bf16 = np.array([r["mean_return_bf16"] for r in rows])
    summary = {
        "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count(), "threads": args.threads,
                    "torch": torch.__version__, "cpu": cpu()},
        "episodes_per_task": args.episodes,
        "checkpoints": rows,
        "fp32_mean_std": [float(fp32.mean()), float(fp32.std())],
        "bf16_mean_std": [float(bf16.mean()), float(bf16.std())],
        "mean_abs_difference": float(np.abs(bf16 - fp32).mean()),
        "bf16_within_fp32_spread": bool(fp32.min() <= bf16.mean() <= fp32.max()),
        "speedup": float(np.mean([r["seconds_fp32"] / r["seconds_bf16"] for r in rows])),
    }
    write_result(summary, args.out)  # atomically
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()

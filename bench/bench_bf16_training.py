"""Zero-shot returns of TG-DT trained in fp32 and under ``--trainer.precision bf16-mixed``: what bf16 training changes.

    RUNS=runs/bf16_training EXTRA="--data.init_args.quality mixed --trainer.precision bf16-mixed" \
        scripts/acceptance_runs.sh cheetah_vel:full:0 cheetah_vel:full:1 cheetah_vel:full:2
    scripts/keep_runs.sh runs
    python bench/bench_bf16_training.py --benchmark cheetah_vel \
        --fp32 results/runs/quality_mixed --bf16 results/runs/bf16_training \
        --out bench/results/bf16_training_cheetah_vel.json

Both sets of runs are ``tgdt fit --config conf/<benchmark>.yaml`` with the same seeds and data; the bf16
ones differ only in the trainer's precision (the zero-shot evaluations stay fp32 either way:
``zero_shot`` opens an autocast of its own, disabled unless ``eval_precision`` is bf16). Each seed's
result is its *last* evaluation with the config's target, read as ``scripts/acceptance_report.py``
reads it; the wall time is the run's ``done.json``. bf16 is adopted for training only if the bf16
seeds' mean lies within the fp32 seeds' range (issue 9); the JSON says whether it does.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))  # acceptance_report: how a run's result is read


def seeds(folder: Path, target: str) -> list[dict]:
    """Each finished seed of one variant's folder: its final zero-shot return, steps and wall time."""
    from acceptance_report import evaluations, final_evaluation

    rows = []
    for run in sorted(folder.glob("seed*")):
        done = run / "done.json"
        evals = evaluations(run)
        if not done.exists() or not evals:
            continue
        final = final_evaluation(run, evals, target)
        if final is None:
            raise ValueError(f"{run}: no evaluation of its last step with target {target!r}")
        info = json.loads(done.read_text())
        rows.append({"run": str(run.relative_to(REPO) if run.is_relative_to(REPO) else run),
                     "seed": int(run.name.removeprefix("seed")), "step": int(final["global_step"]),
                     "mean_return": float(final["mean_return"]), "wall_s": info.get("wall_s"),
                     "extra": info.get("extra", "")})
    return rows


def compare(fp32: list[dict], bf16: list[dict]) -> dict:
    if not fp32 or not bf16:
        raise ValueError(f"need finished runs of both precisions, got {len(fp32)} fp32 and {len(bf16)} bf16")
    a = np.array([r["mean_return"] for r in fp32])
    b = np.array([r["mean_return"] for r in bf16])
    walls = [(r["wall_s"], q["wall_s"]) for r in fp32 for q in bf16 if r["seed"] == q["seed"] and r["wall_s"] and q["wall_s"]]
    return {
        "fp32_mean_std": [float(a.mean()), float(a.std())],
        "bf16_mean_std": [float(b.mean()), float(b.std())],
        "bf16_minus_fp32": float(b.mean() - a.mean()),
        "bf16_within_fp32_spread": bool(a.min() <= b.mean() <= a.max()),
        "wall_ratio_fp32_over_bf16": float(np.mean([f / g for f, g in walls])) if walls else None,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--benchmark", required=True, help="e.g. cheetah_vel")
    parser.add_argument("--fp32", type=Path, required=True, help="runs folder of the fp32 fits (holds <benchmark>/full/seed*)")
    parser.add_argument("--bf16", type=Path, required=True, help="runs folder of the bf16-mixed fits")
    parser.add_argument("--variant", default="full")
    parser.add_argument("--out", type=Path, required=True, help="JSON file to write")
    args = parser.parse_args()
    from acceptance_report import config_target

    from tgdt.evaluation import write_result

    target = config_target(args.benchmark)
    fp32 = seeds(args.fp32 / args.benchmark / args.variant, target)
    bf16 = seeds(args.bf16 / args.benchmark / args.variant, target)
    precision = "--trainer.precision bf16-mixed"
    options = {" ".join(r["extra"].replace(precision, "").split()) for r in fp32 + bf16}
    if any(precision not in r["extra"] for r in bf16) or any("bf16" in r["extra"] for r in fp32) or len(options) > 1:
        raise ValueError(f"{args.bf16} must hold the fits of {args.fp32} with {precision!r} added, and nothing else "
                         f"changed; their options (each done.json's extra) are {sorted(r['extra'] for r in fp32 + bf16)}")
    summary = {"benchmark": args.benchmark, "variant": args.variant, "zero_shot_target": target,
               "fp32_runs": fp32, "bf16_runs": bf16, **compare(fp32, bf16)}
    write_result(summary, args.out)  # atomically
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()

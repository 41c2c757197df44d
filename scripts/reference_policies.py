"""Returns of policies that read nothing, beside the data's own, on a benchmark's test tasks (and a val split).

    python scripts/reference_policies.py ant_dir cheetah_dir cheetah_vel \\
        --val ant_dir=3,14,27,35,46 --val cheetah_vel=4,12,20,30,37 --out results/diagnostics/reference_policies.json

Uniform random actions and zero actions (no torque: the robot stands or lies still) through the same
batched evaluation as every model (tgdt.evaluation.evaluate, the same episodes and seeds), with the
medium (or ``--quality``) dataset's own mean return on the same tasks beside them. Where a benchmark's
reward pays for staying alive more than standing still costs, zero actions are a floor a model must
clear before its return says anything about following the goal. Reads no model, trains nothing.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))


def _val(text: str) -> tuple[str, list[int]]:
    benchmark, _, tasks = text.partition("=")
    try:
        return benchmark, [int(t) for t in tasks.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--val {text!r}: give <benchmark>=<task>,<task>,... (training task ids)") from None


def main(argv: list[str] | None = None) -> int:
    from acceptance_report import dataset_return

    from tgdt.evaluation import REFERENCE_POLICIES, reference_return
    from tgdt.tasks import available_suites, load_suite
    from tgdt.utils.io import write_text_atomic
    from tgdt.utils.machine import cpu

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("benchmarks", nargs="+", choices=available_suites())
    p.add_argument("--val", action="append", type=_val, default=[],
                   help="also a val_tasks split, <benchmark>=<task>,<task>,... (training tasks held out)")
    p.add_argument("--episodes", type=int, default=50, help="episodes per task (default 50, as the models')")
    p.add_argument("--seed", type=int, default=0, help="evaluation seed (default 0, as the models')")
    p.add_argument("--quality", default="medium", help="the dataset whose own return sits beside (default medium)")
    p.add_argument("--out", default=None, help="JSON file for the results")
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error(f"--episodes {args.episodes}: give a positive number of episodes")
    splits = [(b, "test", list(load_suite(b).test_tasks)) for b in args.benchmarks]
    for benchmark, tasks in args.val:
        try:
            load_suite(benchmark).validation_split(tasks)
        except ValueError as err:  # an unknown benchmark, or tasks that are not its training tasks: one line
            p.error(f"--val {benchmark}: {err}")
        splits.append((benchmark, "val", sorted(tasks)))

    report = {"episodes_per_task": args.episodes, "seed": args.seed, "quality": args.quality, "cpu": cpu(), "splits": []}
    for benchmark, split, tasks in splits:
        entry = {"benchmark": benchmark, "split": split, "tasks": tasks,
                 "dataset": dataset_return(benchmark, args.quality, tasks)}
        for kind in REFERENCE_POLICIES:
            result = reference_return(load_suite(benchmark), tasks, args.episodes, args.seed, kind)
            entry[kind] = {k: result[k] for k in ("mean_return", "success_rate") if k in result}
            entry[kind]["per_task"] = {t: r["mean_return"] for t, r in result["tasks"].items()}
        report["splits"].append(entry)
        print(f"{benchmark} {split} {tasks}: " + ", ".join(f"{k} {entry[k]['mean_return']:.1f}"
                                                         for k in (*REFERENCE_POLICIES, "dataset")), flush=True)
    if args.out:
        write_text_atomic(args.out, json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Collect the zero-shot results of scripts/acceptance_runs.sh into one JSON and a Markdown table.

    python scripts/acceptance_report.py --out results/tgdt_zero_shot.json

For every benchmark and variant under runs/acceptance/, the final evaluation (step 1000, the default config's end) of each
seed: mean test return over the test tasks, then the mean and the (population) standard deviation
over seeds. Beside them, the mean return of the offline dataset itself on the same test tasks
(the test tasks' own data, read here for the comparison only; no model ever sees it).
"""

from __future__ import annotations

import argparse
import json
import platform
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def dataset_test_return(benchmark: str, quality: str) -> float:
    from tgdt import zoo
    from tgdt.data.store import load_task_dataset
    from tgdt.tasks import load_suite

    suite = load_suite(benchmark)
    version = zoo.registry_version(suite.family)
    return float(np.mean([load_task_dataset(suite.family, quality, t, version).returns.mean() for t in suite.test_tasks]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", default=str(ROOT / "runs" / "acceptance"))
    parser.add_argument("--step", type=int, default=1000, help="the evaluation to report (the default config's last)")
    parser.add_argument("--out", default=str(ROOT / "results" / "tgdt_zero_shot.json"))
    args = parser.parse_args()

    report = {"machine": f"{platform.machine()}, {__import__('os').cpu_count()} CPU cores, CPU only",
              "step": args.step, "benchmarks": {}}
    lines = ["| benchmark | variant | seeds | zero-shot test return per seed | mean | std | dataset (medium) on test tasks |",
             "|---|---|---|---|---|---|---|"]
    for bench_dir in sorted(Path(args.runs).iterdir()):
        if not bench_dir.is_dir():
            continue
        benchmark = bench_dir.name
        entry = {"variants": {}}
        for variant_dir in sorted(bench_dir.iterdir()):
            seeds = {}
            for seed_dir in sorted(variant_dir.glob("seed*")):
                found = sorted(seed_dir.glob(f"version_*/zero_shot/val_step{args.step}.json"))
                if not found:
                    continue
                result = json.loads(found[-1].read_text())
                wall = seed_dir / "wall.json"
                seeds[seed_dir.name.removeprefix("seed")] = {
                    "mean_return": result["mean_return"],
                    "per_task": {t: v["mean_return"] for t, v in result["tasks"].items()},
                    "wall_s": json.loads(wall.read_text())["wall_s"] if wall.exists() else None,
                }
            if not seeds:
                continue
            returns = np.array([s["mean_return"] for s in seeds.values()])
            entry["variants"][variant_dir.name] = {"seeds": seeds, "mean": float(returns.mean()), "std": float(returns.std())}
        if not entry["variants"]:
            continue
        entry["dataset_medium_test_return"] = dataset_test_return(benchmark, "medium")
        entry["dataset_expert_test_return"] = dataset_test_return(benchmark, "expert")
        report["benchmarks"][benchmark] = entry
        for variant, v in entry["variants"].items():
            per_seed = ", ".join(f"{s['mean_return']:.1f}" for s in v["seeds"].values())
            lines.append(f"| {benchmark} | {variant} | {len(v['seeds'])} | {per_seed} | {v['mean']:.1f} | {v['std']:.1f} "
                         f"| {entry['dataset_medium_test_return']:.1f} |")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

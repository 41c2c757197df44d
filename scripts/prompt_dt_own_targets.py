"""Prompt-DT's acceptance checkpoints evaluated with the original code's own fixed target returns.

    python scripts/prompt_dt_own_targets.py            # -> results/prompt_dt_own_targets.{json,md}

mxu34/prompt-dt asks every test episode for one fixed return per family: Cheetah-vel 0, Ant-dir 500,
Cheetah-dir 1500 (its return-to-go scales, 500 / 500 / 1000, are not taken: a checkpoint keeps the
scale of the data it trained on). Table 1 gives Prompt-DT TG-DT's target instead (the benchmark's
``zero_shot_target``, inferred from training tasks); this script gives the other reading, for the
same last checkpoints of ``runs/acceptance/<benchmark>/prompt_dt/seed<N>`` and the same 50 episodes
per test task. One JSON per run beside its checkpoint (``zero_shot/own_target_<value>.json``), so the
script resumes; then the table (``--benchmarks``: only those are measured again, the others' rows stay).
"""

from __future__ import annotations

import argparse
import json
import platform
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OWN_TARGETS = {"cheetah_vel": 0.0, "ant_dir": 500.0, "cheetah_dir": 1500.0}  # mxu34/prompt-dt's env_targets


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", default=str(ROOT / "runs" / "acceptance"))
    p.add_argument("--out", default=str(ROOT / "results" / "prompt_dt_own_targets.json"))
    p.add_argument("--benchmarks", nargs="+", default=list(OWN_TARGETS), choices=list(OWN_TARGETS))
    args = p.parse_args()

    import torch

    from tgdt.evaluation import write_result
    from tgdt.model.zero_shot import ZeroShotModule
    from tgdt.utils.io import atomic_path

    table = json.loads((ROOT / "results" / "tgdt_zero_shot.json").read_text())["benchmarks"]
    report = {"machine": f"{platform.machine()}, {torch.get_num_threads()} torch threads, CPU", "benchmarks": {}}
    lines = ["| benchmark | own target | return per seed | mean ± std | with TG-DT's target (Table 1) |", "|---|---|---|---|---|"]
    report_path = Path(args.out)
    previous = json.loads(report_path.read_text())["benchmarks"] if report_path.exists() else {}
    for benchmark in OWN_TARGETS:
        if benchmark not in args.benchmarks:  # not asked for: its previous entry stays
            if benchmark in previous:
                report["benchmarks"][benchmark] = previous[benchmark]
                lines.append(_row(benchmark, previous[benchmark]))
            continue
        target = OWN_TARGETS[benchmark]
        seeds = {}
        for run in sorted((Path(args.runs) / benchmark / "prompt_dt").glob("seed*")):
            ckpts = sorted(run.glob("version_*/checkpoints/last.ckpt"))
            if not (run / "done.json").exists() or not ckpts:
                continue
            out = ckpts[-1].parents[1] / "zero_shot" / f"own_target_{target:g}.json"
            if not out.exists():
                module = ZeroShotModule.from_checkpoint(ckpts[-1])
                result = module.zero_shot(target=target)
                result["checkpoint"] = str(ckpts[-1].relative_to(ROOT) if ckpts[-1].is_relative_to(ROOT) else ckpts[-1])
                write_result(result, out)
            seeds[run.name.removeprefix("seed")] = json.loads(out.read_text())["mean_return"]
        if not seeds:
            continue
        values = np.array(list(seeds.values()))
        table1 = table.get(benchmark, {}).get("variants", {}).get("prompt_dt", {})
        report["benchmarks"][benchmark] = {"target": target, "seeds": seeds, "mean": float(values.mean()),
                                           "std": float(values.std()), "table1_mean": table1.get("mean"),
                                           "table1_std": table1.get("std")}
        lines.append(_row(benchmark, report["benchmarks"][benchmark]))
    with atomic_path(report_path) as tmp:
        tmp.write_text(json.dumps(report, indent=2) + "\n")
    with atomic_path(report_path.with_suffix(".md")) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def _row(benchmark: str, entry: dict) -> str:
    """The table's line of one benchmark's entry."""
    t1 = f"{entry['table1_mean']:.1f} ± {entry['table1_std']:.1f}" if entry.get("table1_mean") is not None else ""
    return (f"| {benchmark} | {entry['target']:g} | {', '.join(f'{v:.1f}' for v in entry['seeds'].values())} "
            f"| {entry['mean']:.1f} ± {entry['std']:.1f} | {t1} |")


if __name__ == "__main__":
    main()

"""Write DATASETS.md from the datasets on disk, the zoo registry and the behaviour training logs.

    python scripts/datasets_report.py --out DATASETS.md [--root DATA_ROOT]

Every number in DATASETS.md comes from here: episode counts and returns are read back from the
Minari datasets (the same loader training uses), behaviour facts from zoo/registry.json and the
committed training logs.
"""

from __future__ import annotations

import argparse
import os
import platform
from pathlib import Path

import numpy as np

from tgdt import zoo
from tgdt.data.store import QUALITIES, data_root, load_task_dataset
from tgdt.tasks import load_suite
from tgdt.utils.io import write_text_atomic

BENCHMARKS = ("cheetah_dir", "cheetah_vel", "ant_dir", "ml10", "ml45")
PROMPT_DT_CHEETAH_DIR_EXPERT = {0: 667, 1: 1134}  # per 200-step episode, Prompt-DT's released expert data


def _load_all(benchmark: str, root: Path):
    suite = load_suite(benchmark)
    version = zoo.registry_version(suite.family)
    data = {}
    for quality in QUALITIES:
        for task in suite.task_ids:
            try:
                data[quality, task] = load_task_dataset(suite.family, quality, task, version, root=root)
            except (FileNotFoundError, ValueError):
                pass
    return suite, data


def _behaviour_lines(family: str) -> list[str]:
    reg = zoo.registry()
    entry = reg["datasets"].get(family, {})
    lines = []
    if family == "metaworld":
        for quality in QUALITIES:
            if quality in entry:
                noise = ", ".join(f"{s['noise']:g}" for s in entry[quality]["sources"])
                lines.append(f"- {quality}: Meta-World's scripted expert on the goal-visible state, Gaussian action noise std {noise}")
        return lines
    for quality in QUALITIES:
        if quality not in entry:
            continue
        parts = []
        for s in entry[quality]["sources"]:
            f = reg["files"][s["policy"]]
            parts.append(f"step {f['step']:,} (mean return {f['mean_return']:.1f}, normalised {f['normalised_score']:.2f})")
        lines.append(f"- {quality}: " + "; ".join(parts))
    any_file = next((reg["files"][s["policy"]] for q in QUALITIES if q in entry for s in entry[q]["sources"]), None)
    if any_file:
        lines.append(f"- random policy: mean return {entry['random_return']:.1f} (the 0 of the normalised score)")
        lines.append(f"- trained by: `{any_file['trained_by']}`; log: `zoo/{any_file['train_log']}`")
    return lines


def _fmt(values: np.ndarray) -> str:
    return f"{values.mean():.1f} +- {values.std():.1f}"


def section(benchmark: str, root: Path) -> str:
    suite, data = _load_all(benchmark, root)
    out = [f"## {benchmark}", ""]
    if not data:
        return "\n".join(out + ["No datasets on disk: `tgdt data collect --benchmark " + benchmark + " --quality expert`.", ""])
    metaworld = suite.family == "metaworld"
    out.append(f"Behaviour ({suite.family}):")
    out += _behaviour_lines(suite.family)
    out.append("")
    header = "| quality | episodes | steps | mean return, train tasks | mean return, test tasks |" + (" success, train | success, test |" if metaworld else "")
    out += [header, "|---|---:|---:|---:|---:|" + ("---:|---:|" if metaworld else "")]
    for quality in QUALITIES:
        sets = [data[quality, t] for t in suite.task_ids if (quality, t) in data]
        if not sets:
            continue
        row = [quality, str(sum(len(s.episodes) for s in sets)), f"{sum(int(s.lengths.sum()) for s in sets):,}"]
        for split in (suite.train_tasks, suite.test_tasks):
            rets = [data[quality, t].returns.mean() for t in split if (quality, t) in data]
            row.append(f"{np.mean(rets):.1f}" if rets else "-")
        if metaworld:
            for split in (suite.train_tasks, suite.test_tasks):
                succ = [np.mean([e.success.max() for e in data[quality, t].episodes]) for t in split if (quality, t) in data]
                row.append(f"{np.mean(succ):.0%}" if succ else "-")
        out.append("| " + " | ".join(row) + " |")
    if not metaworld:
        entry = zoo.registry()["datasets"].get(suite.family, {})
        if "random_return" in entry and ("expert", suite.task_ids[0]) in data:
            expert = np.mean([data["expert", t].returns.mean() for t in suite.task_ids if ("expert", t) in data])
            for quality in ("medium", "mixed"):
                rets = [data[quality, t].returns.mean() for t in suite.task_ids if (quality, t) in data]
                if rets:
                    score = (np.mean(rets) - entry["random_return"]) / (expert - entry["random_return"])
                    out.append(f"\n{quality}: {score:.0%} of the way from the random policy to the expert data (all tasks).")
    out += ["", "Per task, mean +- std return over its episodes" + (" (success rate in brackets)" if metaworld else "") + ":", ""]
    out += ["| task | split | parameter | " + " | ".join(q for q in QUALITIES) + " |", "|---:|---|---|" + "---:|" * len(QUALITIES)]
    for task in suite.task_ids:
        cells = []
        for quality in QUALITIES:
            if (quality, task) not in data:
                cells.append("-")
                continue
            d = data[quality, task]
            cell = _fmt(d.returns)
            if metaworld:
                cell += f" ({np.mean([e.success.max() for e in d.episodes]):.0%})"
            cells.append(cell)
        param = suite.parameters[task]
        param = f"{param:g}" if isinstance(param, float) else str(param)
        out.append(f"| {task} | {suite.split_of(task)} | {param} | " + " | ".join(cells) + " |")
    if benchmark == "cheetah_dir" and ("expert", 0) in data:
        ours = {t: data["expert", t].returns.mean() for t in (0, 1) if ("expert", t) in data}
        out += ["", "Reference: Prompt-DT's released Cheetah-dir expert data averages about "
                f"{PROMPT_DT_CHEETAH_DIR_EXPERT[0]} (forward) and {PROMPT_DT_CHEETAH_DIR_EXPERT[1]} (backward) per 200-step episode; "
                f"tgdt's expert data: {ours.get(0, float('nan')):.0f} (forward) and {ours.get(1, float('nan')):.0f} (backward)."]
    return "\n".join(out + [""])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("DATASETS.md"))
    parser.add_argument("--root", type=Path, help="data root (default as for tgdt data collect)")
    args = parser.parse_args()
    root = args.root or data_root()
    head = [
        "# Datasets",
        "",
        "Written by `python scripts/datasets_report.py` from the datasets that `tgdt data collect` creates from",
        "the committed zoo (`zoo/registry.json`); regenerate any of them with",
        "`tgdt data collect --benchmark <benchmark> --quality <expert|medium|mixed>`. Episodes are 200 steps",
        "(Ant-dir episodes end early when the ant falls); MuJoCo actions are sampled from the behaviour policy.",
        f"Read on {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}.",
        "",
    ]
    write_text_atomic(args.out, "\n".join(head + [section(b, root) for b in BENCHMARKS]))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

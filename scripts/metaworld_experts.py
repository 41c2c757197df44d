"""Success rate and return of Meta-World's scripted experts on a suite's training tasks.

The experts act on the privileged (goal-visible) observation while the environment is the
goal-hidden one tgdt's agents see (tgdt.envs.meta_world). The output JSON also serves as
training-task statistics for test descriptions (``tgdt tasks --benchmark ml10 --stats FILE``):
each task's ``episode_length`` and ``expected_return`` are the experts' means.

    python scripts/metaworld_experts.py --benchmark ml10 --goals 10 --out results/metaworld_experts_ml10.json
    python scripts/metaworld_experts.py --table results/metaworld_experts_ml10.json   # Markdown table of a result
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from tgdt.envs.meta_world import ScriptedExpert
from tgdt.tasks import load_suite


def evaluate_experts(benchmark: str, goals: int, seed: int) -> dict:
    suite = load_suite(benchmark)
    if suite.family != "metaworld":
        raise ValueError(f"benchmark {benchmark!r} is not a Meta-World suite")
    tasks = {}
    for task in suite.train_tasks:
        env = suite.make_env(task)
        expert = ScriptedExpert(task)
        returns, lengths, successes = [], [], []
        for goal in range(goals):
            env.reset(seed=seed + goal, options={"goal": goal})
            episode_return, steps, success = 0.0, 0, False
            while True:
                _, reward, terminated, truncated, info = env.step(expert(env.unwrapped.privileged_observation()))
                episode_return += reward
                steps += 1
                success |= bool(info["success"])
                if terminated or truncated:
                    break
            returns.append(episode_return)
            lengths.append(steps)
            successes.append(success)
        env.close()
        tasks[str(task)] = {
            "name": suite.parameters[task],
            "success_rate": float(np.mean(successes)),
            "episodes": goals,
            "expected_return": float(np.mean(returns)),
            "return_std": float(np.std(returns)),
            "episode_length": float(np.mean(lengths)),
        }
        print(f"{task:>3} {suite.parameters[task]:<28} success {np.mean(successes):.2f}  return {np.mean(returns):8.1f}")
    return {
        "benchmark": benchmark,
        "source": "metaworld scripted experts (metaworld.policies) on the goal-hidden tgdt/MetaWorld-v0, "
        f"goal variations 0..{goals - 1} of metaworld.ML1(seed=0) train goals, {suite.episode_length}-step episodes",
        "seed": seed,
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
        "mean_success_rate": float(np.mean([t["success_rate"] for t in tasks.values()])),
        "tasks": tasks,
    }


def markdown_table(result: dict) -> str:
    rows = [
        f"| {task} | {t['name']} | {t['success_rate']:.0%} | {t['expected_return']:.1f} +- {t['return_std']:.1f} |"
        for task, t in result["tasks"].items()
    ]
    header = "| task | name | success | return (mean +- std) |\n|---:|---|---:|---:|"
    footer = f"\nMean success {result['mean_success_rate']:.1%}, {next(iter(result['tasks'].values()))['episodes']} goals per task; {result['machine']}."
    return "\n".join([header, *rows]) + "\n" + footer


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--table", type=Path, help="print a result file as a Markdown table and exit")
    parser.add_argument("--benchmark", default="ml10", help="a Meta-World suite: ml10, ml45, ml10_official, ml45_official")
    parser.add_argument("--goals", type=int, default=5, help="goal variations (one episode each) per task")
    parser.add_argument("--seed", type=int, default=0, help="reset seed of the first episode")
    parser.add_argument("--out", type=Path, help="JSON file to write")
    args = parser.parse_args()
    if args.table:
        print(markdown_table(json.loads(args.table.read_text())))
        return
    if args.out is None:
        parser.error("--out is required (or --table FILE)")
    start = time.perf_counter()
    result = evaluate_experts(args.benchmark, args.goals, args.seed)
    result["seconds"] = round(time.perf_counter() - start, 1)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile("w", dir=args.out.parent, suffix=".tmp", delete=False) as tmp:
        json.dump(result, tmp, indent=2)
    os.replace(tmp.name, args.out)  # atomic: a reader never sees half a file
    print(f"mean success {result['mean_success_rate']:.3f} over {len(result['tasks'])} tasks -> {args.out}")


if __name__ == "__main__":
    main()

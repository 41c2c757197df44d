"""How a trained model acts on its own *training* tasks, beside its data there: underfitting or generalisation?

    python scripts/train_task_eval.py --model zoo:ant_dir-medium --episodes 10 \
        --out results/diagnostics/train_tasks_ant_dir-medium.json

A model that falls short of its data on the test tasks either has not learned to follow the goals
it was trained on (underfitting: more steps or capacity could help) or follows them but does not
carry that to new goals (generalisation). This evaluates it on training tasks, each given the
description its training trajectories carry (the task's own statistics, asking for the return its
config's ``zero_shot_target`` picks for that task) through the same batched path as the zero-shot
evaluation, and sets each task's return and goal-following beside the offline data's own mean return
on the task (and, on Ant-dir, the data's heading error, ``scripts/data_headings.py``). Training tasks
only: nothing here reads a test task. The model's test-task figures are those of its card or run.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))


def training_tasks_to_evaluate(module, tasks: list[int] | None) -> list:
    """ZeroShotTask entries for training tasks: each task's own training description and its config's target."""
    from tgdt.evaluation import ZeroShotTask
    from tgdt.tasks import TaskStats, describe_trajectory

    suite, context = module.evaluation_suite(), module.evaluation_context
    stats = {int(t): TaskStats(**s) for t, s in context["train_stats"].items()}
    chosen = sorted(stats) if tasks is None else tasks
    for t in chosen:
        if t not in stats:
            raise ValueError(f"task {t} is not a training task of {suite.name}; training tasks: {sorted(stats)}")
    targets = module.training_targets()
    return [ZeroShotTask(t, describe_trajectory(suite, t, stats[t], targets[t]).text, targets[t]) for t in chosen]


def main() -> None:
    from tgdt.cli import _add_model_arguments, _load_model

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_model_arguments(parser)  # --ckpt_path / --model / --device, as tgdt test takes them
    parser.add_argument("--tasks", type=int, nargs="+", default=None, help="training tasks (default: all)")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    if args.episodes < 1:
        sys.exit(f"--episodes must be positive, got {args.episodes}")

    from acceptance_report import config_target

    from tgdt.data.datamodule import with_data_returns
    from tgdt.evaluation import evaluate, write_result

    module = _load_model(args)
    module.eval()
    context = module.evaluation_context = with_data_returns(module.evaluation_context)
    benchmark = context["benchmark"]
    module.hparams["zero_shot_target"] = config_target(benchmark)
    todo = training_tasks_to_evaluate(module, args.tasks)
    result = evaluate(module.make_policy, module.evaluation_suite(), todo, args.episodes, args.seed,
                      max_envs=module.hparams.get("eval_max_envs"))

    data = {int(t): r for t, r in (context.get("data_returns") or {}).items()}
    headings_file = ROOT / "results" / "data_headings.json"
    quality = context.get("quality", "medium")
    headings = json.loads(headings_file.read_text()).get(quality, {}).get("tasks", {}) if benchmark == "ant_dir" and headings_file.exists() else {}
    rows = {}
    for t, entry in result["tasks"].items():
        row = {"mean_return": entry["mean_return"], "data_mean_return": data.get(int(t), {}).get("mean")}
        for key in ("heading_error_deg", "goal_angle_deg", "heading_deg", "goal_velocity", "mean_velocity", "direction_agreement",
                    "success_rate"):
            if key in entry:
                row[key] = entry[key]
        if t in headings:
            row["data_heading_error_deg"] = headings[t]["mean_error_deg"]
        rows[t] = row

    def mean(key):
        values = [r[key] for r in rows.values() if r.get(key) is not None]
        return float(np.mean(values)) if values else None

    summary = {
        "source": args.ckpt_path or args.model, "benchmark": benchmark, "quality": quality,
        "zero_shot_target": module.hparams["zero_shot_target"], "episodes_per_task": args.episodes, "seed": args.seed,
        "split": "training tasks (their own training descriptions)",
        "mean_return": mean("mean_return"), "data_mean_return": mean("data_mean_return"),
        "heading_error_deg": mean("heading_error_deg"), "data_heading_error_deg": mean("data_heading_error_deg"),
        "success_rate": mean("success_rate"),
        "tasks": rows,
    }
    write_result(summary, args.out)  # atomically
    print(json.dumps({k: v for k, v in summary.items() if k != "tasks"}, indent=2))


if __name__ == "__main__":
    try:
        main()
    except ValueError as err:  # a bad --model, --ckpt_path or --tasks: one line, nothing written
        sys.exit(f"train_task_eval: {err}")

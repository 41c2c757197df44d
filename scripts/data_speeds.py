"""How fast Cheetah-vel's datasets actually run: each task's goal velocity against its trajectories' mean speed.

    python scripts/data_speeds.py          # -> results/data_speeds.json

The speed of a trajectory is the mean of HalfCheetah-v5's forward velocity over its steps
(observation entry 8, qvel's x, after each step: within 0.002 m/s of the mean of the reward's
``x_velocity`` on a random rollout). Per quality and per split (training tasks, test tasks): each
task's goal, its trajectories' mean speed, and over the split the mean absolute error and the
correlation between goal and achieved speed, measured as the evaluation measures an agent's
(``tgdt.evaluation.aggregate``'s ``goal_following``: the task's mean over its episodes). The test
tasks' figures are of their stored datasets (what few-shot fine-tuning reads), for reference only:
nothing is trained or chosen on them.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FORWARD_VELOCITY = 8  # HalfCheetah-v5 (exclude_current_positions_from_observation): obs = qpos[1:] (8), qvel (9)


def speeds(episodes) -> np.ndarray:
    return np.array([float(e.observations[1:, FORWARD_VELOCITY].mean()) for e in episodes])


def split_report(suite, episodes_of: dict[int, list]) -> dict:
    tasks = {}
    for task, episodes in sorted(episodes_of.items()):
        got = speeds(episodes)
        tasks[int(task)] = {"goal_velocity": float(suite.parameters[task]), "mean_velocity": float(got.mean()),
                            "trajectory_mean_abs_error": float(np.abs(got - suite.parameters[task]).mean()),
                            "mean_return": float(np.mean([e.episode_return for e in episodes])), "trajectories": len(got)}
    asked = np.array([t["goal_velocity"] for t in tasks.values()])
    got = np.array([t["mean_velocity"] for t in tasks.values()])
    correlation = float(np.corrcoef(asked, got)[0, 1]) if len(tasks) > 1 else None
    return {"mean_absolute_error": float(np.abs(got - asked).mean()), "correlation": correlation, "tasks": tasks}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--qualities", nargs="+", default=["medium", "expert", "mixed"])
    p.add_argument("--out", default=str(ROOT / "results" / "data_speeds.json"))
    args = p.parse_args()

    from tgdt.data.datamodule import CheetahVelDataModule
    from tgdt.utils.io import write_text_atomic

    report = {}
    for quality in args.qualities:
        data = CheetahVelDataModule(quality=quality, collect_missing=False)
        data.setup("fit")
        test = {t: data.few_shot_episodes(t, 10**6) for t in data.suite.test_tasks}  # every stored episode
        report[quality] = {"train": split_report(data.suite, data.train_episodes), "test": split_report(data.suite, test)}
        for split in ("train", "test"):
            r = report[quality][split]
            print(f"{quality} {split}: goal vs mean speed over {len(r['tasks'])} tasks: "
                  f"MAE {r['mean_absolute_error']:.3f} m/s, r {r['correlation']:.3f}")
    write_text_atomic(Path(args.out), json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    try:
        main()
    except FileNotFoundError as err:  # a quality not collected: one line, nothing written
        sys.exit(f"data_speeds: {err}")

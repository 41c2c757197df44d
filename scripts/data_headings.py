"""Where Ant-dir's datasets actually walk: the heading of each trajectory against its task's goal.

    python scripts/data_headings.py          # -> results/data_headings.json

The heading of a trajectory is that of its mean torso velocity in the plane (observation entries
13 and 14 of Ant-v5 without contact forces: qvel's x and y); the error is the absolute angle between
it and the task's goal direction, in degrees. Per quality: every training task's goal, the headings
of its trajectories, their mean error and mean return; and the mean error over tasks. The test tasks'
trajectories (read through ``few_shot_episodes``, the one door to test-task data) are summed up apart
(``test_tasks``, ``test_mean_error_deg``): what a policy imitating that data would reach on them. It
describes the data and chooses nothing.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
VELOCITY = slice(13, 15)  # Ant-v5 (include_cfrc_ext_in_observation=False): obs = qpos[2:] (13), qvel (14)


def headings(episodes) -> np.ndarray:
    v = np.stack([e.observations[:, VELOCITY].mean(0) for e in episodes])
    return np.degrees(np.arctan2(v[:, 1], v[:, 0])) % 360


def summary(suite, task: int, episodes) -> dict:
    """One task's goal, its trajectories' headings, their mean error (degrees) and mean return."""
    goal = float(np.degrees(suite.parameters[task])) % 360
    got = headings(episodes)
    error = np.abs((got - goal + 180) % 360 - 180)
    return {"goal_deg": round(goal, 1), "headings_deg": [round(float(x), 1) for x in got],
            "mean_error_deg": float(error.mean()), "mean_return": float(np.mean([e.episode_return for e in episodes]))}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--qualities", nargs="+", default=["medium", "expert"])
    p.add_argument("--out", default=str(ROOT / "results" / "data_headings.json"))
    args = p.parse_args()

    from tgdt.data.datamodule import AntDirDataModule
    from tgdt.tasks import load_suite
    from tgdt.utils.io import write_text_atomic

    suite = load_suite("ant_dir")
    report = {}
    for quality in args.qualities:
        data = AntDirDataModule(quality=quality, collect_missing=False)
        data.setup("fit")
        tasks = {int(t): summary(suite, t, episodes) for t, episodes in sorted(data.train_episodes.items())}
        test = {int(t): summary(suite, t, data.few_shot_episodes(t, 10**6)) for t in suite.test_tasks}
        report[quality] = {"mean_error_deg": float(np.mean([t["mean_error_deg"] for t in tasks.values()])), "tasks": tasks,
                           "test_mean_error_deg": float(np.mean([t["mean_error_deg"] for t in test.values()])),
                           "test_tasks": test}
        print(f"{quality}: mean heading error over {len(tasks)} training tasks {report[quality]['mean_error_deg']:.1f} deg, "
              f"over the {len(test)} test tasks {report[quality]['test_mean_error_deg']:.1f} deg")
    write_text_atomic(Path(args.out), json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()

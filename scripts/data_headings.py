"""Where Ant-dir's datasets actually walk: the heading of each trajectory against its task's goal.

    python scripts/data_headings.py          # -> results/data_headings.json

The heading of a trajectory is that of its mean torso velocity in the plane (observation entries
13 and 14 of Ant-v5 without contact forces: qvel's x and y); the error is the absolute angle between
it and the task's goal direction, in degrees. Per quality: every training task's goal, the headings
of its trajectories, their mean error and mean return; and the mean error over tasks.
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
        tasks = {}
        for task, episodes in sorted(data.train_episodes.items()):
            goal = float(np.degrees(suite.parameters[task])) % 360
            got = headings(episodes)
            error = np.abs((got - goal + 180) % 360 - 180)
            tasks[int(task)] = {"goal_deg": round(goal, 1), "headings_deg": [round(float(x), 1) for x in got],
                                "mean_error_deg": float(error.mean()),
                                "mean_return": float(np.mean([e.episode_return for e in episodes]))}
        report[quality] = {"mean_error_deg": float(np.mean([t["mean_error_deg"] for t in tasks.values()])), "tasks": tasks}
        print(f"{quality}: mean heading error over {len(tasks)} training tasks {report[quality]['mean_error_deg']:.1f} deg")
    write_text_atomic(Path(args.out), json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()

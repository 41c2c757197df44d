"""Publish the behaviour policies into zoo/: choose each family's expert, medium and mixed checkpoints.

Reads the training runs (``runs/behaviour/<family>``, made by ``tgdt behaviour train``), re-measures
every checkpoint over all tasks, picks the qualities (tgdt.behaviour.select), copies the chosen
safetensors and the training log into ``zoo/behaviour/<family>/``, measures Meta-World noise
levels for the scripted expert, and writes ``zoo/registry.json`` plus ``zoo/behaviour/selection.json``
(every measurement behind the choice).

    python scripts/build_zoo.py --runs runs/behaviour --zoo zoo
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from tgdt.behaviour.select import (
    METAWORLD_MEDIUM_SUCCESS,
    measure_checkpoints,
    metaworld_noise_levels,
    publish_family,
    random_policy_return,
    write_registry,
)
from tgdt.tasks import load_suite
from tgdt.utils.io import write_text_atomic

# Episodes per task when re-measuring: 50-80 episodes per checkpoint in all.
MEASURE_EPISODES = {"cheetah_dir": 25, "cheetah_vel": 2, "ant_dir": 1}
TRAIN_COMMANDS = {
    "cheetah_dir": "tgdt behaviour train --family cheetah_dir --total-steps 200000 --eval-every 10000 --out runs/behaviour/cheetah_dir",
    "cheetah_vel": "tgdt behaviour train --family cheetah_vel --total-steps 300000 --eval-every 10000 --out runs/behaviour/cheetah_vel",
    "ant_dir": "tgdt behaviour train --family ant_dir --total-steps 1000000 --updates-per-step 0.5 --num-envs 8 --eval-every 25000 --out runs/behaviour/ant_dir",
}
METAWORLD_LEVELS = [0.3, 0.6, 1.0, 1.5]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("runs/behaviour"), help="folder of behaviour training runs")
    parser.add_argument("--zoo", type=Path, default=Path("zoo"), help="zoo folder to write")
    parser.add_argument("--families", nargs="*", default=list(TRAIN_COMMANDS), help="MuJoCo families to publish")
    parser.add_argument("--metaworld-goals", type=int, default=5, help="goals per ml10 training task when measuring noise")
    parser.add_argument("--skip-metaworld", action="store_true", help="keep the Meta-World entry of the existing registry")
    parser.add_argument("--metaworld-rates", type=Path, help="JSON {noise: success} measured before, instead of measuring again")
    args = parser.parse_args()

    selection_path = args.zoo / "behaviour" / "selection.json"
    selection = json.loads(selection_path.read_text()) if selection_path.exists() else {}
    additions = []
    missing = [f for f in args.families if not (args.runs / f / "log.jsonl").exists()]
    if missing:
        parser.error(f"no training run for {', '.join(missing)} under {args.runs}; pass --families to publish others")
    for family in args.families:
        run = args.runs / family
        n_tasks = len(load_suite(family).task_ids)
        random_return = random_policy_return(family, episodes=max(1, 100 // n_tasks))
        measured = measure_checkpoints(run, family, MEASURE_EPISODES[family])
        additions.append(publish_family(run, family, args.zoo, random_return, measured, TRAIN_COMMANDS[family]))
        selection[family] = {"random_return": random_return, "episodes_per_task": MEASURE_EPISODES[family], "checkpoints": measured}
        print(f"{family}: random {random_return:.1f}, chosen {additions[-1]['datasets'][family]}", flush=True)

    if not args.skip_metaworld:
        if args.metaworld_rates:
            rates = {float(k): v for k, v in json.loads(args.metaworld_rates.read_text()).items()}
        else:
            rates = metaworld_noise_levels("ml10", METAWORLD_LEVELS, goals=args.metaworld_goals)
        medium = min(rates, key=lambda n: abs(rates[n] - METAWORLD_MEDIUM_SUCCESS))
        additions.append({"datasets": {"metaworld": {
            "expert": {"sources": [{"noise": 0.0}]},
            "medium": {"sources": [{"noise": medium}]},
            "mixed": {"sources": [{"noise": round(n, 3)} for n in (0.0, medium / 2, medium, 1.5 * medium)]},
        }}})
        selection["metaworld"] = {"noise_success_ml10_train": {str(k): v for k, v in rates.items()}, "goals_per_task": args.metaworld_goals}

    write_registry(args.zoo, additions)
    write_text_atomic(selection_path, json.dumps(selection, indent=2, sort_keys=True) + "\n")
    print(f"wrote {args.zoo / 'registry.json'}")


if __name__ == "__main__":
    main()

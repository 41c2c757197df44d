"""Which return should a zero-shot episode ask for? Measured on a val_tasks checkpoint, never on test tasks.

For each held-out training task the description and the initial return-to-go quote a target built
from the *remaining* training tasks (inverse-distance weighted over the nearest, as
``infer_task_stats``): their expert mean (today's choice), or a statistic of the training data
itself (mean, 90th percentile, max). One JSON per checkpoint.

    python scripts/tuning_target.py runs/tuning/x/cheetah_vel/full/seed0/version_0/checkpoints/last.ckpt \
        --out results/tuning/target/cheetah_vel_seed0.json
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from pathlib import Path

from tgdt.model.checks import ZERO_SHOT_TARGETS as STATISTICS


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("ckpt")
    p.add_argument("--out", required=True)
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--statistics", nargs="+", default=list(STATISTICS), choices=STATISTICS)
    args = p.parse_args()

    from tgdt.data.datamodule import with_data_returns
    from tgdt.model.lightning import TGDTModule

    module = TGDTModule.from_checkpoint(args.ckpt)
    context = module.evaluation_context
    if not context.get("val_tasks"):
        raise SystemExit(f"{args.ckpt}: not a val_tasks checkpoint; targets are chosen on held-out training tasks only")
    context = module.evaluation_context = with_data_returns(context)
    out = {"ckpt": args.ckpt, "benchmark": context["benchmark"], "val_tasks": context["val_tasks"],
           "episodes": args.episodes, "results": {}}
    for name in args.statistics:
        res = module.zero_shot(episodes=args.episodes, seed=0, target=name)
        out["results"][name] = {"mean_return": res["mean_return"],
                                "tasks": {k: {"target": v["target_return"], "return": v["mean_return"]}
                                          for k, v in res["tasks"].items()}}
        if "success_rate" in res:
            out["results"][name]["success_rate"] = res["success_rate"]
        print(f"{name:12s} {res['mean_return']:9.1f}", flush=True)
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile("w", dir=path.parent, delete=False, suffix=".tmp") as f:
        json.dump(out, f, indent=1)
    os.replace(f.name, path)


if __name__ == "__main__":
    main()

"""Adapt the acceptance runs' TG-DT checkpoints to each test task: data sharing (K) and few-shot; one JSON per run.

    python scripts/adaptation_runs.py --benchmarks cheetah_vel --seeds 0 1 2
    python scripts/adaptation_report.py          # -> results/adaptation.{json,md}, results/figures/adaptation_*.png

For each benchmark, seed and setting (``share:K``: data sharing with K training trajectories, K = 0
being plain zero-shot; ``share-random:K``: the control, K training trajectories drawn at random;
``few-shot:N``: N test-task trajectories), ``tgdt.adaptation.adapt`` on the
last checkpoint of ``runs/acceptance/<benchmark>/full/seed<N>`` (``tgdt fit --config
conf/<benchmark>.yaml``, medium data), evaluated with the config's ``zero_shot_target``. Writes
``results/adaptation/runs/<benchmark>/seed<N>/<setting>.json``; a run whose JSON exists is skipped,
so the script resumes. The fine-tuning settings (steps, lr) are the ones chosen on val_tasks
(conf/README.md).
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
SETTINGS = ("share:0", "share:1", "share:2", "share:4", "share:8", "few-shot:1", "few-shot:5")
# few-shot's AdamW rate per benchmark, chosen on its val_tasks checkpoint (conf/README.md, "Adaptation
# settings"); data sharing and the others take --lr
LR = 1e-4
FEW_SHOT_LR = {"ant_dir": 5e-4}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", default=str(ROOT / "runs" / "acceptance"))
    p.add_argument("--out", default=str(ROOT / "results" / "adaptation" / "runs"))
    p.add_argument("--benchmarks", nargs="+", default=["cheetah_vel", "ant_dir", "ml10"])
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    p.add_argument("--settings", nargs="+", default=list(SETTINGS))
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--lr", type=float, default=None, help="AdamW rate (default: LR; few-shot: FEW_SHOT_LR where set)")
    p.add_argument("--target", default="model", help="what an adapted copy asks for (tgdt adapt --target)")
    p.add_argument("--quality", default=None, help="data the adaptation episodes come from (default: the model's)")
    p.add_argument("--rehearsal", type=float, default=0.0, help="few-shot: share of training-task segments (tgdt adapt --rehearsal)")
    p.add_argument("--share", type=int, default=0,
                   help="few-shot: training trajectories with the nearest descriptions added (tgdt adapt --share)")
    p.add_argument("--tune", default="decoder", choices=("decoder", "text"),
                   help="few-shot: what the episodes train (tgdt adapt --tune)")
    p.add_argument("--tag", default="", help="suffix of the JSON names (for comparing fine-tuning settings)")
    args = p.parse_args()
    for name, off in (("rehearsal", 0.0), ("share", 0), ("tune", "decoder"), ("quality", None)):
        if getattr(args, name) != off and not args.tag:  # its JSONs would take (and skip on) the default runs' names
            raise SystemExit(f"--{name} {getattr(args, name)} needs a --tag to name its results apart from the default's")

    import torch

    from acceptance_report import load_with_config_target
    from tgdt.adaptation import adapt
    from tgdt.evaluation import write_result

    for benchmark in args.benchmarks:
        for seed in args.seeds:
            ckpts = sorted((Path(args.runs) / benchmark / "full" / f"seed{seed}").glob("version_*/checkpoints/last.ckpt"))
            if not ckpts:
                print(f"skip {benchmark} seed {seed}: no finished acceptance run")
                continue
            module = None
            for setting in args.settings:
                strategy, n = setting.split(":")
                if strategy not in ("share", "share-random", "few-shot"):
                    raise SystemExit(f"unknown setting {setting!r}: share:K, share-random:K or few-shot:N")
                retrieval = "random" if strategy == "share-random" else "nearest"
                out = Path(args.out) / benchmark / f"seed{seed}" / f"{strategy}_{n}{'_' + args.tag if args.tag else ''}.json"
                if out.exists():
                    continue
                if module is None:
                    module = load_with_config_target(ckpts[-1])
                start = time.perf_counter()
                lr = args.lr if args.lr is not None else FEW_SHOT_LR.get(benchmark, LR) if strategy == "few-shot" else LR
                result = adapt(module, "few-shot" if strategy == "few-shot" else "share",
                               k=0 if strategy == "few-shot" else int(n), retrieval=retrieval,
                               episodes=int(n) if strategy == "few-shot" else 1, steps=args.steps, lr=lr,
                               seed=seed, target=args.target if strategy == "few-shot" or n != "0" else "model",
                               quality=args.quality, rehearsal=args.rehearsal if strategy == "few-shot" else 0.0,
                               share=args.share if strategy == "few-shot" else 0,
                               tune=args.tune if strategy == "few-shot" else "decoder")
                result.update(checkpoint=str(ckpts[-1]), wall_s=round(time.perf_counter() - start, 1),
                              machine=f"{platform.machine()}, {torch.get_num_threads()} torch threads, CPU")
                write_result(result, out)
                print(f"{benchmark} seed {seed} {setting}: {result['mean_return']:.1f} ({result['wall_s']:.0f} s)", flush=True)


if __name__ == "__main__":
    main()

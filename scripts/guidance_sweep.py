"""Zero-shot return of finished runs' last checkpoints under several classifier-free guidance weights.

``guidance`` (TGDTModule) changes only how an episode's actions are read from the decoder, never
what is trained, so one fit with ``model.text_dropout`` > 0 gives every weight's result from its last
checkpoint. Writes ``<run>/version_*/zero_shot/guidance_step<N>_w<w>.json`` per run and weight
(a weight already written is skipped, so a stopped sweep resumes; the fit's own weight takes the
fit's last evaluation, ``val_step<N>.json``, the same episodes), and with ``--out`` a summary of
the mean return per weight over the runs' seeds. The weight is chosen on ``val_tasks`` runs only.

    python scripts/guidance_sweep.py runs/tuning/text_dropout0.2/ant_dir --weights 0 0.5 1 2 \\
        --out results/tuning/guidance_ant_dir.json
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", help="a benchmark's folder of runs (<variant>/seed<N>/version_*/checkpoints/last.ckpt)")
    p.add_argument("--weights", type=float, nargs="+", required=True, help="guidance weights (0: none)")
    p.add_argument("--variant", default="full", help="the runs' variant folder (default: full)")
    p.add_argument("--out", type=Path, help="summary JSON (per weight: each seed's return, mean and std)")
    args = p.parse_args(argv)

    import json

    import torch

    from tgdt.evaluation import format_result, write_result
    from tgdt.model.lightning import TGDTModule
    from tgdt.utils.io import write_text_atomic
    from tgdt.utils.machine import cpu

    ckpts = sorted(Path(args.runs).glob(f"{args.variant}/seed*/version_*/checkpoints/last.ckpt"))
    if not ckpts:
        raise SystemExit(f"no {args.variant}/seed*/version_*/checkpoints/last.ckpt under {args.runs}")
    summary: dict = {}
    for ckpt in ckpts:
        run = ckpt.parents[2]
        if not (run / "done.json").exists():
            print(f"skip {run} (not finished)")
            continue
        step = int(torch.load(ckpt, map_location="cpu", weights_only=False)["global_step"])
        module = TGDTModule.from_checkpoint(ckpt)
        fitted_weight = float(module.hparams.get("guidance", 0.0))
        for w in args.weights:
            out = ckpt.parents[1] / "zero_shot" / f"guidance_step{step}_w{w:g}.json"
            own = ckpt.parents[1] / "zero_shot" / f"val_step{step}.json"  # the fit's last evaluation, at its own weight
            if out.exists():
                result = json.loads(out.read_text())
            elif w == fitted_weight and own.exists():
                result = json.loads(own.read_text())  # the same weights, episodes and seeds: not rolled out again
                result.update(checkpoint=str(ckpt), guidance=w, reused=own.name)
                write_result(result, out)
            else:
                try:  # a weight this model cannot take: one line
                    module.set_guidance(w)
                except ValueError as err:
                    raise SystemExit(f"{ckpt}: {err}") from None
                result = module.zero_shot()
                result.update(global_step=step, checkpoint=str(ckpt), guidance=w)
                write_result(result, out)
            print(f"{run} w={w:g}: " + format_result(result).splitlines()[-1], flush=True)
            summary.setdefault(f"{w:g}", {})[run.name] = result
    if args.out:
        table = {}
        for w, results in summary.items():
            returns = {seed: r["mean_return"] for seed, r in results.items()}
            table[w] = {"per_seed": returns, "mean": statistics.mean(returns.values()),
                        # population std over seeds, as scripts/acceptance_report.py tables it
                        "std": statistics.pstdev(returns.values()),
                        # requested vs achieved task quantity (speed, heading), where the benchmark has one
                        "goal_following": {seed: r["goal_following"] for seed, r in results.items() if "goal_following" in r}}
        report = {"runs": str(args.runs), "variant": args.variant, "cpu": cpu(), "weights": table}
        write_text_atomic(args.out, json.dumps(report, indent=2) + "\n")
        for w, row in table.items():
            print(f"w={w}: {row['mean']:.1f} +- {row['std']:.1f} ({', '.join(f'{v:.1f}' for v in row['per_seed'].values())})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

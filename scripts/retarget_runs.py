"""Re-evaluate finished runs' last checkpoints with another ``zero_shot_target``; one JSON per run.

The target only changes what a zero-shot episode asks for, never what is trained, so a run's last
checkpoint evaluated with a benchmark's newly chosen target (chosen on val_tasks,
``scripts/tuning_target.py``) is what ``tgdt fit`` with that config evaluates at its last step.
Checkpoints written before the training data's returns were kept in the evaluation context get
them from the same datasets (``OfflineDataModule.setup``). Writes
``<run>/version_*/zero_shot/retarget_step<N>_<target>.json``; ``acceptance_report.py`` reads it.

    python scripts/retarget_runs.py runs/acceptance/cheetah_vel --target data_mean
"""

from __future__ import annotations

import argparse
from pathlib import Path


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", help="a benchmark's folder of runs (<variant>/seed<N>/version_*/checkpoints/last.ckpt)")
    p.add_argument("--target", required=True)
    args = p.parse_args()

    import torch

    from tgdt.data.datamodule import with_data_returns
    from tgdt.evaluation import format_result, write_result
    from tgdt.model.lightning import TGDTModule

    for ckpt in sorted(Path(args.runs).glob("*/seed*/version_*/checkpoints/last.ckpt")):
        run = ckpt.parents[2]
        if not (run / "done.json").exists():
            print(f"skip {run} (not finished)")
            continue
        step = int(torch.load(ckpt, map_location="cpu", weights_only=False)["global_step"])
        out = ckpt.parents[1] / "zero_shot" / f"retarget_step{step}_{args.target}.json"
        if out.exists():
            print(f"skip {out} (done)")
            continue
        module = TGDTModule.from_checkpoint(ckpt)
        module.evaluation_context = with_data_returns(module.evaluation_context)
        result = module.zero_shot(target=args.target)
        result["global_step"] = step
        result["checkpoint"] = str(ckpt)
        print(f"{run}: " + format_result(result).splitlines()[-1], flush=True)
        write_result(result, out)


if __name__ == "__main__":
    main()

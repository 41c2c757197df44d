"""What a TG-DT fitted with ``model.goal_weight`` reads as the goal of a text it has not seen. No episodes.

    python scripts/goal_readout.py --runs runs/tuning/vel_variety_v2_goal/cheetah_vel/full

Each seed's last checkpoint reads, through its own goal head (the text's [CLS] token after the
trained text layers), the goal of the texts ``scripts/text_probe.py`` scores its reader on: the
split's val tasks' templated descriptions, fresh grammar sentences and the validation phrasings
of ``tgdt/tasks/val_phrasings.yaml`` (the test tasks' held-out phrasings are not read). Beside the
agent's achieved speed (``scripts/free_form_eval.py``), this tells whether a goal the agent misses
was already lost in the text space or only between the text and the actions. Writes
``results/diagnostics/goal_readout_<benchmark>[_<tag>].json`` (atomically).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
# text_probe's sets: the split's training tasks' grammar sentences and templates (what the head trained on), then the val tasks'
SETS = ("train", "val templated", "val grammar", "val phrasings")


def read_goal(module, texts: list[str]) -> np.ndarray:
    """What a fit's goal head reads from each text (N, G): the [CLS] token after the trained text layers."""
    states, mask, (index,) = module.text_encoder.unique(texts)
    with torch.no_grad():
        return module.goal_head(module.model.encoders.encode_text(states, mask)[0][index, 0]).numpy()


def main(argv=None) -> dict:
    from omegaconf import OmegaConf
    from text_probe import VAL_TASKS, goal_error, probe_texts

    from tgdt.model.lightning import TGDTModule
    from tgdt.utils.io import write_text_atomic

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--runs", type=Path, required=True, help="<runs>/<benchmark>/full: seed<N>/ folders of goal_weight fits")
    p.add_argument("--tag", default="")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    rows = []
    for seed_dir in sorted(args.runs.glob("seed*")):
        ckpts = sorted(seed_dir.glob("version_*/checkpoints/last.ckpt"))
        if not ckpts:
            continue
        module = TGDTModule.from_checkpoint(ckpts[-1]).eval()
        context, hp = module.evaluation_context, module.hparams
        benchmark = context["benchmark"]
        if module.goal_head is None:
            raise SystemExit(f"{ckpts[-1]}: not fitted with model.goal_weight > 0 (it has no goal head)")
        if list(context.get("val_tasks") or []) != VAL_TASKS[benchmark]:
            raise SystemExit(f"{ckpts[-1]}: trained on val_tasks {context.get('val_tasks')}, not the split "
                             f"{VAL_TASKS[benchmark]} whose texts this reads")
        seed = int(seed_dir.name[len("seed"):])
        config = OmegaConf.load(ckpts[-1].parents[1] / "config.yaml")
        grammar = OmegaConf.select(config, "data.init_args.text_grammar", default="v1") or "v1"
        sets = probe_texts(benchmark, 4, seed, grammar)  # the val sets, drawn with the grammar it trained on
        row = {"seed": seed, "checkpoint": str(ckpts[-1]), "goal_weight": hp.goal_weight, "text_grammar": grammar}
        for name in SETS:
            texts, params = [t for t, _ in sets[name]], np.array([q for _, q in sets[name]])
            row[name] = float(goal_error(benchmark, read_goal(module, texts), params).mean())
        rows.append(row)
        print(f"seed {seed}: " + ", ".join(f"{k} {row[k]:.3g}" for k in SETS))
    if not rows:
        raise SystemExit(f"no finished run with a checkpoint under {args.runs}")
    unit = "m/s" if benchmark == "cheetah_vel" else "degrees"
    out = {"benchmark": benchmark, "runs": str(args.runs), "unit": unit,
           "mean_abs_error": {k: float(np.mean([r[k] for r in rows])) for k in SETS},
           "seeds": rows, "machine": f"{platform.machine()}, CPU, torch {torch.__version__}"}
    path = ROOT / f"results/diagnostics/goal_readout_{benchmark}{'_' + args.tag if args.tag else ''}.json"
    write_text_atomic(path, json.dumps(out, indent=1))
    print(f"mean abs error ({unit}): {out['mean_abs_error']}; wrote {path}")
    return out


if __name__ == "__main__":
    main()

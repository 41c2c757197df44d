"""Write conf/baselines/<baseline>/<benchmark>.yaml from conf/<benchmark>.yaml: the same data, budget and evaluation.

    python scripts/baseline_configs.py          # rewrite them all (tests/test_baselines.py checks they are in sync)

Each baseline config keeps its benchmark's data module, trainer (steps, evaluation schedule) and the
model options every tgdt model shares (size, optimiser, evaluation, zero-shot target) and names the
baseline's class; runs go to runs/baselines/<baseline>/<benchmark>.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASELINES = {
    "prompt_dt": ("tgdt.baselines.prompt_dt.PromptDTModule", {"prompt_length": 5, "prompt_quality": "expert"}),
    "language_bc": ("tgdt.baselines.language_bc.LanguageBCModule", {"width": 256}),
    "oracle_dt": ("tgdt.baselines.oracle.OracleDTModule", {}),
}
SHARED = ("width", "layers", "heads", "dropout", "attention_dropout", "lr", "weight_decay", "warmup_steps",
          "lr_schedule", "min_lr_ratio", "eval_episodes", "eval_max_envs", "eval_precision", "zero_shot_target",
          "ema_decay")
NOT_IN = {"language_bc": ("heads", "attention_dropout")}  # an MLP has no attention


def configs() -> dict[Path, str]:
    from omegaconf import OmegaConf

    out = {}
    for source in sorted((ROOT / "conf").glob("*.yaml")):
        benchmark = source.stem
        base = OmegaConf.to_container(OmegaConf.load(source))
        for name, (class_path, own) in BASELINES.items():
            init = {k: base["model"][k] for k in SHARED if k in base["model"] and k not in NOT_IN.get(name, ())}
            init.update(own)
            if name == "oracle_dt":
                init["benchmark"] = benchmark
            run_dir = f"runs/baselines/{name}/{benchmark}"
            trainer = dict(base["trainer"], default_root_dir=run_dir)
            trainer["logger"] = {**trainer["logger"], "init_args": {**trainer["logger"]["init_args"], "save_dir": run_dir}}
            config = {"seed_everything": base["seed_everything"], "data": base["data"],
                      "model": {"class_path": class_path, "init_args": init}, "trainer": trainer}
            text = (f"# {name} on {benchmark}: written by scripts/baseline_configs.py from conf/{benchmark}.yaml (same data,\n"
                    f"# budget and evaluation). Run: tgdt fit --config conf/baselines/{name}/{benchmark}.yaml\n"
                    + OmegaConf.to_yaml(OmegaConf.create(config), sort_keys=False))
            out[ROOT / "conf" / "baselines" / name / f"{benchmark}.yaml"] = text
    return out


def main() -> None:
    from tgdt.utils.io import write_text_atomic

    for path, text in configs().items():
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(path, text)
        print(path.relative_to(ROOT))


if __name__ == "__main__":
    sys.exit(main())

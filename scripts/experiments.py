"""The paper's experiments on this project's data: every run one `tgdt fit` command, resumable, then the tables.

    python scripts/experiments.py table1 --list          # the command lines, for any scheduler (SLURM, GNU parallel)
    python scripts/experiments.py table1 --jobs 2        # run the missing ones here, 2 at a time, then report
    python scripts/experiments.py table3 table4 --report # only assemble the results of finished runs
    python scripts/experiments.py table3 table4 --report --readme  # and README's Tables 3 and 4

Experiments (3 seeds each, the benchmark's config: the same data, steps x batch and evaluation for
every method):
- ``table1``: medium data, all five benchmarks: TG-DT, Prompt-DT (privileged), language BC, the
  multi-task DT (text off), the task oracle; runs/acceptance -> results/tgdt_zero_shot.*;
- ``table3``: expert data, Cheetah-dir, Cheetah-vel, Ant-dir: TG-DT and TG-DT without TBC, TBM,
  both; runs/quality_expert -> results/quality_expert.*;
- ``table4``: expert and mixed data on the three MuJoCo families: TG-DT, Prompt-DT, language BC,
  multi-task DT; runs/quality_<q> -> results/quality_<q>.*; and TG-DT with the expert-data setting
  of the Cheetah families (``--model.weight_dt 10``, chosen on Cheetah-vel's val_tasks split,
  conf/README.md); runs/quality_expert_weight_dt10 -> results/quality_expert_weight_dt10.*;
- ``figure4``: the text-behaviour space (t-SNE and matched / mismatched cosines, ``tgdt plot
  embeddings``) of table1's TG-DT seed 0 on Cheetah-vel and Ant-dir -> results/figures/embeddings_*;
  no runs of its own: the run's checkpoint where it is here, else the zoo's ``<benchmark>-medium``
  (that run's inference weights, scripts/publish_model.py), so a fresh clone redraws it too.

Table 3's and table 4's expert runs share one folder, so TG-DT on expert data (the same command in
both) trains once, and results/quality_expert.* holds both tables' rows.

A run is ``scripts/acceptance_runs.sh <benchmark>:<variant>:<seed>`` (RUNS and EXTRA set), which
skips a run whose done.json exists (here in runs/, or its committed copy in results/runs/, so a fresh
clone resumes); the tables read results/runs/ after scripts/keep_runs.sh has copied runs/ there; the
learning curves (the paper's Figure 3) come with each table.
Run one copy of this script at a time: two would start the same missing runs.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"  # today's configs: the code's own, wherever the results are (tests move ROOT)
ALL = ("cheetah_dir", "cheetah_vel", "ant_dir", "ml10", "ml45")
MUJOCO = ("cheetah_dir", "cheetah_vel", "ant_dir")
SEEDS = (0, 1, 2)
# name -> [(runs folder, quality, benchmarks, variants)]
EXPERIMENTS = {
    "table1": [("acceptance", "medium", ALL, ("full", "text_off", "prompt_dt", "language_bc", "oracle_dt"))],
    "table3": [("quality_expert", "expert", MUJOCO, ("full", "no_tbc", "no_tbm", "neither"))],
    "table4": [(f"quality_{q}", q, MUJOCO, ("full", "prompt_dt", "language_bc", "text_off")) for q in ("expert", "mixed")]
    + [("quality_expert_weight_dt10", "expert", ("cheetah_dir", "cheetah_vel"), ("full",))],
    "figure4": [],  # reads table1's seed 0 (figure4())
}
FIGURE4 = ("cheetah_vel", "ant_dir")
EXTRA = {"quality_expert_weight_dt10": "--model.weight_dt 10"}  # runs folder -> options beyond the quality


def runs_of(name: str, seeds=SEEDS) -> list[tuple[str, str, str]]:
    """(runs folder, quality, spec) of every run of an experiment."""
    return [(folder, quality, f"{b}:{v}:{s}") for folder, quality, benchmarks, variants in EXPERIMENTS[name]
            for s in seeds for b in benchmarks for v in variants]


def command(folder: str, quality: str, spec: str) -> str:
    options = ([] if quality == "medium" else [f"--data.init_args.quality {quality}"]) + ([EXTRA[folder]] if folder in EXTRA else [])
    extra = f" EXTRA='{' '.join(options)}'" if options else ""
    return f"RUNS=runs/{folder}{extra} scripts/acceptance_runs.sh {spec}"


def finished(folder: str, spec: str) -> bool:
    """Done here (runs/, gitignored) or in a committed copy (results/runs/, scripts/keep_runs.sh): a fresh clone resumes."""
    benchmark, variant, seed = spec.split(":")
    run = Path(folder) / benchmark / variant / f"seed{seed}" / "done.json"
    return (ROOT / "runs" / run).exists() or (ROOT / "results" / "runs" / run).exists()


def missing(names, seeds=SEEDS) -> list[tuple[str, str, str]]:
    """The unfinished runs of the experiments ``names``, each once (tables 3 and 4 share expert runs)."""
    return list(dict.fromkeys(r for name in names for r in runs_of(name, seeds) if not finished(r[0], r[2])))


def figure4_sources() -> dict[str, list[str]]:
    """``tgdt plot embeddings``'s model options per benchmark: table1's TG-DT seed 0 checkpoint, or its zoo copy."""
    sources = {}
    for benchmark in FIGURE4:
        ckpt = ROOT / "runs" / "acceptance" / benchmark / "full" / "seed0" / "version_0" / "checkpoints" / "last.ckpt"
        sources[benchmark] = ["--ckpt_path", str(ckpt)] if ckpt.exists() else ["--model", f"zoo:{benchmark}-medium"]
    return sources


def figure4() -> None:
    for benchmark, source in figure4_sources().items():
        out = ROOT / "results" / "figures" / f"embeddings_{benchmark}.png"
        command = [sys.executable, "-m", "tgdt.cli", "plot", "embeddings", *source, "--output", str(out)]
        if subprocess.run(command, cwd=ROOT, check=False).returncode:
            sys.exit(f"experiments: the embeddings figure of {benchmark} failed (its message is above)")


def report(name: str, reported: set) -> None:
    if name == "figure4":
        figure4()
        return
    for folder, quality, _, _ in EXPERIMENTS[name]:
        if folder in reported:
            continue
        reported.add(folder)
        if not (ROOT / "results" / "runs" / folder).is_dir():
            print(f"{name}: no finished runs of {folder} yet")
            continue
        out = "tgdt_zero_shot.json" if folder == "acceptance" else f"{folder}.json"
        command = [sys.executable, str(ROOT / "scripts" / "acceptance_report.py"), "--runs", str(ROOT / "results" / "runs" / folder),
                   "--out", str(ROOT / "results" / out), "--quality", quality]
        if subprocess.run(command, check=False).returncode:
            sys.exit(f"experiments: the report of {folder} failed (its message is above)")


# Tables 3 and 4 in one README table per data quality: (results file, variant, column), in column order
QUALITY_COLUMNS = {
    "expert": [("quality_expert", "full", "TG-DT"), ("quality_expert", "no_tbc", "no TBC"), ("quality_expert", "no_tbm", "no TBM"),
               ("quality_expert", "neither", "neither (no alignment)"),
               ("quality_expert_weight_dt10", "full", "TG-DT, `weight_dt 10`"), ("quality_expert", "text_off", "text-off"),
               ("quality_expert", "language_bc", "language BC"), ("quality_expert", "prompt_dt", "Prompt-DT (dagger)")],
    "mixed": [("quality_mixed", "full", "TG-DT"), ("quality_mixed", "text_off", "text-off"),
              ("quality_mixed", "language_bc", "language BC"), ("quality_mixed", "prompt_dt", "Prompt-DT (dagger)")],
}


def config_steps(benchmark: str) -> int:
    """``trainer.max_steps`` of conf/<benchmark>.yaml: the budget every method of the benchmark trains for today."""
    from omegaconf import OmegaConf

    return int(OmegaConf.load(CONF / f"{benchmark}.yaml").trainer.max_steps)


def quality_tables() -> str:
    """README's Tables 3 and 4: the test tasks' mean +- std over seeds, from results/quality_*.json (a cell
    with fewer than 3 seeds says how many; an empty cell has none yet; a cell whose runs trained for another
    number of steps than the benchmark's config today says how many)."""
    import json

    lines = []
    for quality, columns in QUALITY_COLUMNS.items():
        files = {f: ROOT / "results" / f"{f}.json" for f, _, _ in columns}
        reports = {f: json.loads(path.read_text())["benchmarks"] for f, path in files.items() if path.exists()}
        lines += [f"**{quality.capitalize()} data** (test tasks; 3 seeds unless a cell says otherwise):", "",
                  "| benchmark | steps | " + " | ".join(c for _, _, c in columns) + f" | {quality} data |",
                  "|---|---|" + "---|" * (len(columns) + 1)]
        for benchmark in MUJOCO:
            cells, cell_steps, data = [], [], ""
            for folder, variant, _ in columns:
                b = reports.get(folder, {}).get(benchmark, {})
                v = b.get("variants", {}).get(variant)
                data = data or (f"{b['dataset'][quality]['mean_return']:.1f}" if quality in b.get("dataset", {}) else "")
                if not v:
                    cells.append("")
                    cell_steps.append([])
                    continue
                n = len(v["seeds"])
                cells.append(f"{v['mean']:.1f} +- {v['std']:.1f}" + (f" ({n} seeds)" if n == 2 else "") if n > 1
                             else f"{v['mean']:.1f} (seed {next(iter(v['seeds']))})")
                cell_steps.append(sorted({s["step"] for s in v["seeds"].values() if "step" in s}))
            # the steps the row's runs trained for, beside today's config: where the cells differ, each says its own
            today = config_steps(benchmark)
            distinct = sorted({n for steps in cell_steps for n in steps})
            if len(distinct) > 1:
                cells = [c + (f" ({' / '.join(map(str, st))} steps)" if st and st != [today] else "")
                         for c, st in zip(cells, cell_steps)]
            steps = "" if not distinct else (f"{distinct[0]}" if len(distinct) == 1 else "per cell") + (
                "" if distinct == [today] else f" (today {today})")
            lines.append(f"| {benchmark} | {steps} | " + " | ".join(cells) + f" | {data} |")
        lines.append("")
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("experiments", nargs="+", choices=sorted(EXPERIMENTS))
    p.add_argument("--seeds", nargs="+", type=int, default=list(SEEDS))
    p.add_argument("--list", action="store_true", help="print the missing runs' command lines and stop")
    p.add_argument("--jobs", type=int, default=2, help="runs at once here (one thread each)")
    p.add_argument("--report", action="store_true", help="only assemble the tables of finished runs")
    p.add_argument("--readme", action="store_true", help="also write Tables 3 and 4 into README.md, between its markers")
    args = p.parse_args()
    if args.jobs < 1:
        sys.exit(f"--jobs must be positive, got {args.jobs}")
    todo = missing(args.experiments, args.seeds)
    if args.list:  # one line per missing run, nothing at all when none is missing
        for r in todo:
            print(command(*r))
        return
    if not args.report:
        env = {**os.environ, "OMP_NUM_THREADS": "1"}

        def run(r):
            return subprocess.run(["bash", "-c", command(*r)], cwd=ROOT, env=env, check=False).returncode

        print(f"{len(todo)} runs to do, {args.jobs} at a time")
        with ThreadPoolExecutor(args.jobs) as pool:
            failed = [r for r, code in zip(todo, pool.map(run, todo)) if code]
        if failed:
            print("failed: " + ", ".join(r[2] for r in failed), file=sys.stderr)
    if (ROOT / "runs").is_dir():  # copy this machine's finished runs beside the committed ones; the tables read those
        subprocess.run(["bash", str(ROOT / "scripts" / "keep_runs.sh"), str(ROOT / "runs")], cwd=ROOT, check=True)
    reported: set = set()
    for name in args.experiments:
        report(name, reported)
    if args.readme:
        from tgdt.utils.io import fill_between_markers

        fill_between_markers(ROOT / "README.md", "experiments.py", quality_tables())


if __name__ == "__main__":
    main()

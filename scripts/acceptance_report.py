"""Collect the zero-shot results of scripts/acceptance_runs.sh into one JSON, a Markdown table and learning curves.

    pip install -e ".[plots]"   # matplotlib, for the learning curves
    python scripts/acceptance_report.py                       # runs/acceptance -> results/tgdt_zero_shot.{json,md,png}
    python scripts/acceptance_report.py --runs runs/tuning/lr5e-4_wu100 --out results/tuning/lr5e-4_wu100.json

For every benchmark and variant under --runs, each seed's *last* evaluation (the checkpoint the run
ends with: no step is chosen by its return) with the ``zero_shot_target`` of conf/<benchmark>.yaml
(where the fit evaluated with another target, scripts/retarget_runs.py's evaluation of the same last
checkpoint; the table names the target where it is not the expert mean): mean return over the evaluated tasks (the test tasks,
or the held-out training tasks of a val_tasks split), success rate on Meta-World, and TBM's
per-pair-type ranking accuracies averaged over the run's last 100 logged steps; then mean and
(population) std over seeds. Beside them: a uniform random policy through the same evaluation
(same tasks, seeds and episodes) and the offline datasets' own mean return on those tasks (read here
for the comparison only; no model ever sees test-task data); both are taken from --out's previous JSON
where its tasks match, so a report needs no dataset it already read. The learning curves (every evaluation
of every run, mean and std over seeds) go to a PNG beside the JSON, and one PNG per benchmark.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TBM_RANKS = ("tbm_rank_other_task_text", "tbm_rank_same_task_text", "tbm_rank_other_task_behaviour")


def dataset_return(benchmark: str, quality: str, tasks) -> dict:
    from tgdt import zoo
    from tgdt.data.store import load_task_dataset
    from tgdt.tasks import load_suite

    suite = load_suite(benchmark)
    version = zoo.registry_version(suite.family)
    data = [load_task_dataset(suite.family, quality, t, version) for t in tasks]
    out = {"mean_return": float(np.mean([d.returns.mean() for d in data]))}
    if suite.family == "metaworld":
        out["success_rate"] = float(np.mean([np.mean([bool(np.any(e.success)) for e in d.episodes]) for d in data]))
    return out


def random_return(benchmark: str, tasks, episodes: int, seed: int) -> dict:
    """A uniform random policy through tgdt.evaluation.evaluate: the same tasks, seeds and episodes as the models."""
    from tgdt.evaluation import reference_return
    from tgdt.tasks import load_suite

    result = reference_return(load_suite(benchmark), tasks, episodes, seed, "random")
    return {k: result[k] for k in ("mean_return", "success_rate") if k in result}


def tbm_ranks(run: Path) -> dict:
    """TBM's ranking accuracy per negative type over the run's last 100 logged steps (chance 0.5)."""
    files = sorted(run.glob("version_*/metrics.csv")) or sorted(run.glob("metrics.csv"))
    if not files:
        return {}
    with open(files[-1]) as f:
        rows = list(csv.DictReader(f))
    out = {}
    for key in (*TBM_RANKS, "train/tbm_accuracy", "train/loss_tbm", "train/tbm_loss_prior"):
        name = key if key.startswith("train/") else f"train/{key}"
        values = [float(r[name]) for r in rows if r.get(name) not in (None, "")]
        if values:
            out[name.removeprefix("train/")] = float(np.mean(values[-100:]))
    return out


def evaluations(run: Path) -> list[dict]:
    found = []
    # a run folder of runs/, or its copy in results/runs/ (the JSONs side by side)
    for path in [*run.glob("version_*/zero_shot/val_step*.json"), *run.glob("val_step*.json")]:
        result = json.loads(path.read_text())
        found.append(result)
    return sorted(found, key=lambda r: r["global_step"])


def config_target(benchmark: str) -> str:
    """The zero_shot_target of conf/<benchmark>.yaml (what its runs are evaluated with)."""
    from omegaconf import OmegaConf

    path = ROOT / "conf" / f"{benchmark}.yaml"
    model = OmegaConf.load(path).get("model", {}) if path.exists() else {}
    return model.get("zero_shot_target", "expert_mean")


def load_with_config_target(ckpt):
    """A run's checkpoint as its config evaluates it now: conf/<benchmark>.yaml's zero_shot_target, with
    the training data's returns that target needs (read from the datasets for checkpoints older than them)."""
    from tgdt.data.datamodule import with_data_returns
    from tgdt.model.lightning import TGDTModule

    module = TGDTModule.from_checkpoint(ckpt)
    module.evaluation_context = with_data_returns(module.evaluation_context)
    module.hparams["zero_shot_target"] = config_target(module.evaluation_context["benchmark"])
    return module


def final_evaluation(run: Path, evals: list[dict], target: str) -> dict | None:
    """The last step's evaluation with ``target``: the fit's own, or ``retarget_runs.py``'s of its last checkpoint."""
    last = evals[-1]
    if last.get("zero_shot_target", "expert_mean") == target:
        return last
    for path in [*run.glob("version_*/zero_shot/retarget_step*.json"), *run.glob("retarget_step*.json")]:
        result = json.loads(path.read_text())
        if result["global_step"] == last["global_step"] and result.get("zero_shot_target") == target:
            return result
    return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", default=str(ROOT / "runs" / "acceptance"))
    parser.add_argument("--out", default=str(ROOT / "results" / "tgdt_zero_shot.json"))
    parser.add_argument("--quality", default="medium", help="the dataset quality the runs trained on")
    parser.add_argument("--readme", action="store_true",
                        help="also put the table into README.md, between its results markers")
    parser.add_argument("--partial", action="store_true",
                        help="also runs that did not finish (stopped early): their last evaluation, marked stopped")
    args = parser.parse_args()

    from tgdt.utils.io import atomic_path

    out = Path(args.out)
    previous = json.loads(out.read_text()) if out.exists() else {}
    report = {"machine": f"{platform.machine()}, {os.cpu_count()} CPU cores, CPU only, {platform.python_version()}",
              "runs": str(Path(args.runs).resolve().relative_to(ROOT)) if Path(args.runs).resolve().is_relative_to(ROOT) else args.runs,
              "benchmarks": {}}
    lines = ["| benchmark | variant | seeds | step | return per seed | mean | std | success | TBM rank (other text / same-task text / other behaviour) | random | dataset | wall per run |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    curves = {}
    for bench_dir in sorted(p for p in Path(args.runs).iterdir() if p.is_dir()):
        benchmark = bench_dir.name
        entry, tasks, first = {"variants": {}}, None, None
        for variant_dir in sorted(p for p in bench_dir.iterdir() if p.is_dir()):
            seeds = {}
            for seed_dir in sorted(variant_dir.glob("seed*")):
                evals = evaluations(seed_dir)
                done = (seed_dir / "done.json").exists()
                if not evals or not (done or args.partial):
                    continue
                last = final_evaluation(seed_dir, evals, config_target(benchmark))
                if last is None:
                    print(f"skip {seed_dir}: not evaluated with conf/{benchmark}.yaml's zero_shot_target "
                          f"{config_target(benchmark)!r} (scripts/retarget_runs.py)")
                    continue
                first = first or last
                tasks = sorted(int(t) for t in last["tasks"])
                seeds[seed_dir.name.removeprefix("seed")] = {
                    "step": last["global_step"],
                    "zero_shot_target": last.get("zero_shot_target", "expert_mean"),
                    "retargeted": last is not evals[-1],
                    "mean_return": last["mean_return"],
                    **({"success_rate": last["success_rate"]} if "success_rate" in last else {}),
                    "per_task": {t: v["mean_return"] for t, v in last["tasks"].items()},
                    "tbm": tbm_ranks(seed_dir),
                    "wall_s": json.loads((seed_dir / "done.json").read_text()).get("wall_s") if done else None,
                    "stopped": not done,
                    "curve": [(r["global_step"], r["mean_return"]) for r in evals],
                }
                # the curve is what the fit measured, with the target it evaluated with then
                fit_target = evals[-1].get("zero_shot_target", "expert_mean")
                curves.setdefault(benchmark, {}).setdefault(f"{variant_dir.name}, target {fit_target}", []).append(
                    seeds[seed_dir.name.removeprefix("seed")]["curve"])
            if not seeds:
                continue
            returns = np.array([s["mean_return"] for s in seeds.values()])
            v = {"seeds": seeds, "mean": float(returns.mean()), "std": float(returns.std())}
            if all("success_rate" in s for s in seeds.values()):
                v["success_mean"] = float(np.mean([s["success_rate"] for s in seeds.values()]))
            entry["variants"][variant_dir.name] = v
        if not entry["variants"]:
            continue
        entry["tasks"] = tasks
        cached = previous.get("benchmarks", {}).get(benchmark, {})
        if cached.get("tasks") == tasks and "random" in cached:
            entry["random"] = cached["random"]
        else:
            entry["random"] = random_return(benchmark, tasks, first["episodes_per_task"], first["seed"])
        # the datasets' own returns, read once: a later report (or a machine without every dataset) reuses them
        qualities = (args.quality, "expert")
        if cached.get("tasks") == tasks and all(q in cached.get("dataset", {}) for q in qualities):
            entry["dataset"] = {q: cached["dataset"][q] for q in qualities}
        else:
            entry["dataset"] = {q: dataset_return(benchmark, q, tasks) for q in qualities}
        report["benchmarks"][benchmark] = entry
        for variant, v in entry["variants"].items():
            per_seed = ", ".join(f"{s['mean_return']:.1f}" for s in v["seeds"].values())
            steps = ",".join(sorted({str(s["step"]) for s in v["seeds"].values()}))
            success = f"{v['success_mean']:.0%}" if "success_mean" in v else ""
            ranks = [np.mean([s["tbm"].get(k, np.nan) for s in v["seeds"].values()]) for k in TBM_RANKS]
            rank_text = " / ".join(f"{r:.2f}" for r in ranks) if not np.isnan(ranks).all() else ""
            data = entry["dataset"][args.quality]
            data_text = f"{data['mean_return']:.1f}" + (f" ({data['success_rate']:.0%})" if "success_rate" in data else "")
            rnd = entry["random"]
            rnd_text = f"{rnd['mean_return']:.1f}" + (f" ({rnd['success_rate']:.0%})" if "success_rate" in rnd else "")
            walls = [s["wall_s"] for s in v["seeds"].values() if s.get("wall_s")]
            wall_text = f"{np.mean(walls) / 60:.0f} min" if walls else ""
            target = config_target(benchmark)
            name = benchmark if target == "expert_mean" else f"{benchmark} (target {target})"
            lines.append(f"| {name} | {variant} | {len(v['seeds'])} | {steps} | {per_seed} | {v['mean']:.1f} | {v['std']:.1f} "
                         f"| {success} | {rank_text} | {rnd_text} | {data_text} | {wall_text} |")
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as tmp:
        tmp.write_text(json.dumps(report, indent=2) + "\n")
    with atomic_path(out.with_suffix(".md")) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    plot_curves(curves, report, out.with_suffix(".png"))
    if args.readme:
        write_into_readme(lines)
    print("\n".join(lines))


def write_into_readme(lines: list[str]) -> None:
    """Replace the table between README.md's markers (the README quotes no hand-copied figure)."""
    from tgdt.utils.io import fill_between_markers

    fill_between_markers(ROOT / "README.md", "acceptance_report.py", "\n".join(lines))


def plot_curves(curves: dict, report: dict, path: Path) -> None:
    """Zero-shot return against training step: one panel per benchmark in ``path``, and one PNG per
    benchmark beside it (``<stem>_<benchmark>.png``); a variant's mean over seeds with a +-std band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tgdt.utils.io import atomic_path

    if not curves:
        return

    def draw(ax, benchmark, variants):
        for i, (variant, runs) in enumerate(sorted(variants.items())):
            by_step = {}
            for curve in runs:
                for step, value in curve:
                    by_step.setdefault(step, []).append(value)
            steps = sorted(by_step)
            mean = np.array([np.mean(by_step[t]) for t in steps])
            std = np.array([np.std(by_step[t]) for t in steps])
            ax.plot(steps, mean, marker="o", color=f"C{i}", label=f"{variant} ({len(runs)} seeds)")
            ax.fill_between(steps, mean - std, mean + std, color=f"C{i}", alpha=0.2)
        entry = report["benchmarks"][benchmark]
        for label, value, style in (("dataset", next(iter(entry["dataset"].values()))["mean_return"], "--"),
                                    ("random", entry["random"]["mean_return"], ":")):
            ax.axhline(value, color="grey", linestyle=style, label=label)
        ax.set_title(benchmark)
        ax.set_xlabel("training step")
        ax.set_ylabel("zero-shot return")
        ax.legend(fontsize=7)

    def save(fig, target):
        fig.tight_layout()
        with atomic_path(target) as tmp:
            fig.savefig(tmp, dpi=110, format="png")
        plt.close(fig)

    fig, axes = plt.subplots(1, len(curves), figsize=(4.2 * len(curves), 3.4), squeeze=False)
    for ax, (benchmark, variants) in zip(axes[0], curves.items()):
        draw(ax, benchmark, variants)
    save(fig, path)
    for benchmark, variants in curves.items():
        fig, ax = plt.subplots(figsize=(5.2, 3.8))
        draw(ax, benchmark, variants)
        save(fig, path.with_name(f"{path.stem}_{benchmark}.png"))


if __name__ == "__main__":
    try:
        main()
    except FileNotFoundError as missing:  # the data row needs the datasets: one line that says which to collect
        sys.exit(f"acceptance_report: {missing}")

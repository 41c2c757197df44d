"""Table and plots of scripts/adaptation_runs.py: zero-shot vs data sharing (K) vs few-shot, 3 seeds.

    python scripts/adaptation_report.py   # -> results/adaptation.{json,md}, results/figures/adaptation_<benchmark>.png

Per benchmark and setting: mean and (population) std over seeds of the mean test return (success
rate on Meta-World), each test task's mean return over seeds (``task_means``), the return the adapted copies asked for (``--target``: with ``episodes_max``, the best
return among the episodes fine-tuned on, per test task; the mean over tasks and seeds), and whether
few-shot beats zero-shot by more than both seed stds.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", default=str(ROOT / "results" / "adaptation" / "runs"))
    p.add_argument("--out", default=str(ROOT / "results" / "adaptation.json"))
    p.add_argument("--figures", default=str(ROOT / "results" / "figures"))
    p.add_argument("--readme", action="store_true", help="also put the table into README.md, between its markers")
    args = p.parse_args()
    from tgdt.utils.io import write_text_atomic

    report, lines = {}, ["| benchmark | setting | lr, steps | seeds | return per seed | mean | std | target asked | success |",
                         "|---|---|---|---|---|---|---|---|---|"]
    for bench_dir in sorted(p for p in Path(args.runs).iterdir() if p.is_dir()):
        settings: dict[str, dict[int, dict]] = {}
        for path in sorted(bench_dir.glob("seed*/*.json")):
            r = json.loads(path.read_text())
            settings.setdefault(path.stem, {})[int(path.parent.name.removeprefix("seed"))] = r
        entry = {}
        for name in sorted(settings, key=_order):
            runs = settings[name]
            returns = np.array([r["mean_return"] for r in runs.values()])
            v = {"seeds": {s: r["mean_return"] for s, r in sorted(runs.items())}, "mean": float(returns.mean()),
                 "std": float(returns.std()), "adaptation": next(iter(runs.values()))["adaptation"]}
            targets = [[t.get("target_return") for t in r.get("tasks", {}).values()] for r in runs.values()]
            if all(t and None not in t for t in targets):  # what the adapted copies asked for, task by task
                v["target_mean"] = float(np.mean([np.mean(t) for t in targets]))
            tasks = sorted(next(iter(runs.values())).get("tasks", {}), key=int)
            if tasks and all(sorted(r.get("tasks", {}), key=int) == tasks for r in runs.values()):  # each test task, over seeds
                v["task_means"] = {t: float(np.mean([r["tasks"][t]["mean_return"] for r in runs.values()])) for t in tasks}
            if all("success_rate" in r for r in runs.values()):
                v["success_mean"] = float(np.mean([r["success_rate"] for r in runs.values()]))
            entry[name] = v
            per_seed = ", ".join(f"{x:.1f}" for x in v["seeds"].values())
            success = f"{v['success_mean']:.0%}" if "success_mean" in v else ""
            asked = f"{v['target_mean']:.1f}" if "target_mean" in v else ""
            a = v["adaptation"]
            tuning = "" if name == "share_0" else f"{a['lr']:g}, {a['steps']}"
            lines.append(f"| {bench_dir.name} | {_label(name)} | {tuning} | {len(runs)} | {per_seed} | {v['mean']:.1f} "
                         f"| {v['std']:.1f} | {asked} | {success} |")
        zero = entry.get("share_0")
        for name, v in entry.items():
            if name.startswith("few-shot") and zero:
                v["beats_zero_shot_by_more_than_both_stds"] = bool(v["mean"] - zero["mean"] > max(v["std"], zero["std"]))
        report[bench_dir.name] = entry
        plot(bench_dir.name, entry, Path(args.figures) / f"adaptation_{bench_dir.name}.png")
    out = Path(args.out)
    write_text_atomic(out, json.dumps(report, indent=2) + "\n")
    write_text_atomic(out.with_suffix(".md"), "\n".join(lines) + "\n")
    if args.readme:
        from tgdt.utils.io import fill_between_markers

        fill_between_markers(ROOT / "README.md", "adaptation_report.py", "\n".join(lines))
    print("\n".join(lines))


def _order(name: str):
    strategy, n = name.split("_")[:2]
    return ({"share": 0, "share-random": 1}.get(strategy, 2), int(n), name)


def _label(name: str) -> str:
    strategy, n, *tag = name.split("_")
    if tag:
        return _label(f"{strategy}_{n}") + f" ({'_'.join(tag)})"
    if strategy == "share":
        return "zero-shot" if n == "0" else f"data sharing K={n}"
    if strategy == "share-random":
        return f"data sharing K={n}, random trajectories (control)"
    return f"few-shot, {n} episode{'s' if n != '1' else ''}"


def plot(benchmark: str, entry: dict, path: Path) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed (pip install -e '.[plots]'): no figure")
        return
    # the untagged settings (tagged ones compare fine-tuning options: table only)
    share = sorted(((int(k.split("_")[1]), v) for k, v in entry.items() if k.split("_")[0] == "share" and k.count("_") == 1),
                   key=lambda x: x[0])
    fig, ax = plt.subplots(figsize=(5, 3.5))
    if share:
        ks = [k for k, _ in share]
        ax.errorbar(ks, [v["mean"] for _, v in share], [v["std"] for _, v in share], marker="o", capsize=3,
                    label="data sharing (K = 0: zero-shot)")
    few = sorted((k for k in entry if k.startswith("few-shot") and k.count("_") == 1), key=_order)
    for i, (k, v) in enumerate((k, entry[k]) for k in few):
        ax.axhline(v["mean"], color=f"C{i + 1}", linestyle="--", label=f"{_label(k)}: {v['mean']:.1f} +- {v['std']:.1f}")
    ax.set_xlabel("K (training trajectories shared)")
    ax.set_ylabel("mean test return")
    ax.set_title(f"{benchmark}: adaptation (mean +- std over seeds)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=120)
    tmp.replace(path)
    plt.close(fig)


if __name__ == "__main__":
    main()

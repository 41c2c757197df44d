"""Zero-shot from free-form text: templated vs held-out free-form descriptions, same checkpoint, same target.

    python scripts/free_form_eval.py --runs runs/acceptance/cheetah_vel    # every finished seed of TG-DT
    python scripts/free_form_eval.py --runs runs/acceptance/ant_dir --episodes 30
    python scripts/free_form_eval.py --runs runs/variety/cheetah_vel --text_off runs/acceptance/cheetah_vel/text_off

For every seed's last checkpoint (``<runs>/full/seed<N>``): the test tasks' templated descriptions
(as ``tgdt test``), then each held-out phrasing of ``tests/data/free_form.yaml`` (written apart from
the training grammar, never trained on) with the same target return as the task's templated
description; goal-following (achieved speed / heading against the goal) for both. The text-off
control's return (``<runs>/text_off/seed<N>``'s final evaluation, or ``--text_off``'s: the control reads
no text, so one trained without text variety serves) measures how much of the
templated gain free-form text keeps: ``gap = (templated - free-form) / (templated - text-off)``.
Results merge into ``results/free_form.json`` (one entry per benchmark and training ``text_variety``)
and ``results/free_form.md``.

A tuning checkpoint (trained with ``data.val_tasks``) is evaluated on its held-out *training* tasks,
which the held-out phrasing set does not cover (it is kept for the test tasks, for reporting only):
there, the validation phrasings of ``tgdt/tasks/val_phrasings.yaml`` (written apart from the grammar
and from the held-out set, for the ``val_tasks`` splits of conf/README.md) take the held-out set's
place where they cover the split's tasks, ``--grammar`` sentences beside them, and the results go to
``--out`` (e.g. results/tuning/free_form_<name>.json) under ``--name``, never into results/free_form.*:

    python scripts/free_form_eval.py --runs runs/tuning/variety0.5/cheetah_vel --grammar --name variety0.5 \
        --out results/tuning/free_form_variety0.5.json --text_off none

Seeds fitted on different machines (``runs/`` is not kept): ``--keep_scored`` keeps the seeds already in ``--out``'s
entry of the same name that have no checkpoint here, if they were scored with the same episodes, phrasings and
training text (``text_variety``, ``text_grammar``, ``return_free``) and model options; a seed that has its checkpoint here
is always scored again. The model options a run changed from ``conf/<benchmark>.yaml`` (e.g. ``goal_weight``,
``text_trainable_layers``) are recorded in the entry (``model_options``) and named in its default name.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
HELD_OUT = ROOT / "tests" / "data" / "free_form.yaml"
VALIDATION = ROOT / "tgdt" / "tasks" / "val_phrasings.yaml"  # the val_tasks splits' own free-form set


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", required=True, help="<runs>/<benchmark>: full/seed<N> and text_off/seed<N> folders")
    p.add_argument("--text_off", default=None,
                   help="the text-off control's seed<N> folders (default: <runs>/text_off; 'none': no control)")
    p.add_argument("--grammar", action="store_true",
                   help="also sentences of the training grammar (tgdt.tasks.phrasing) for the test tasks: "
                        "tells a phrasing the model never met from a goal it cannot read")
    p.add_argument("--episodes", type=int, default=50, help="episodes per test task, for each kind of text")
    p.add_argument("--out", default=str(ROOT / "results" / "free_form.json"))
    p.add_argument("--readme", action="store_true", help="also put the table into README.md, between its markers")
    p.add_argument("--name", default=None,
                   help="the entry's name in --out (default: the benchmark, its text_variety and a grammar other than v1)")
    p.add_argument("--keep_scored", action="store_true",
                   help="keep the seeds of --out's entry of the same name that have no checkpoint here now (runs/ is "
                        "not kept between machines), if they were scored with the same episodes, phrasings and training text")
    args = p.parse_args()

    from omegaconf import OmegaConf

    from acceptance_report import config_target, evaluations, final_evaluation, load_with_config_target
    from tgdt.utils.io import write_text_atomic

    runs = Path(args.runs)
    benchmark = runs.name
    held = OmegaConf.to_container(OmegaConf.load(HELD_OUT))[benchmark]
    validation = OmegaConf.to_container(OmegaConf.load(VALIDATION)).get(benchmark, {})
    off_root = None if args.text_off == "none" else Path(args.text_off) if args.text_off else runs / "text_off"
    # every finished seed's training text, from its config, before anything is scored: refusals come first
    finished = []
    for seed_dir in sorted((runs / "full").glob("seed*")):
        ckpts = sorted(seed_dir.glob("version_*/checkpoints/last.ckpt"))
        if ckpts and (seed_dir / "done.json").exists():
            finished.append((seed_dir, ckpts[-1], OmegaConf.load(ckpts[-1].parents[1] / "config.yaml")))
    if not finished:
        sys.exit(f"{runs}: no finished seed with a checkpoint (full/seed<N>/version_*/checkpoints/last.ckpt) to score")
    varieties = {float(OmegaConf.select(c, "data.init_args.text_variety", default=0.0) or 0.0) for *_, c in finished}
    grammars = {OmegaConf.select(c, "data.init_args.text_grammar", default="v1") or "v1" for *_, c in finished}
    splits = {bool(OmegaConf.select(c, "data.init_args.val_tasks", default=None)) for *_, c in finished}
    frees = {float(OmegaConf.select(c, "data.init_args.return_free", default=0.0) or 0.0) for *_, c in finished}
    if len(varieties) > 1 or len(grammars) > 1 or len(splits) > 1 or len(frees) > 1:
        sys.exit(f"{runs}: its seeds were trained with different text_variety / text_grammar / val_tasks / return_free "
                 f"({sorted(varieties)}, {sorted(grammars)}, {sorted(splits)}, {sorted(frees)}); give one setting's runs")
    variety, grammar_name, val_split, return_free = varieties.pop(), grammars.pop(), splits.pop(), frees.pop()
    overrides = {json.dumps(_model_overrides(c, benchmark), sort_keys=True) for *_, c in finished}
    if len(overrides) > 1:
        sys.exit(f"{runs}: its seeds were trained with different model options ({', '.join(sorted(overrides))}); "
                 "give one setting's runs")
    overrides = json.loads(overrides.pop())
    if val_split and (args.out == p.get_default("out") or args.readme):
        sys.exit(f"{finished[0][1]} was trained with val_tasks: the held-out phrasings cover test tasks only; evaluate "
                 "its val tasks (validation phrasings, --grammar) into a tuning file (--out results/tuning/..., no --readme)")
    name = args.name or (benchmark if variety == 0 else f"{benchmark}, text_variety {variety:g}"
                         + ("" if grammar_name == "v1" else f", grammar {grammar_name}")
                         + (f", return_free {return_free:g}" if return_free else "")
                         + "".join(f", {k} {v}" for k, v in overrides.items()))
    phrasings_file = str((VALIDATION if val_split else HELD_OUT).relative_to(ROOT))
    out = Path(args.out)
    report = json.loads(out.read_text()) if out.exists() else {}
    kept = {}
    if args.keep_scored:
        before = report.get(name, {})
        kept = {s: v for s, v in before.get("seeds", {}).items() if s not in {d.name for d, *_ in finished}}
        same = (before.get("episodes_per_task") == args.episodes and before.get("free_form_phrasings") == phrasings_file
                and before.get("text_variety") == variety and before.get("text_grammar", "v1") == grammar_name
                and before.get("return_free", 0.0) == return_free and before.get("model_options", {}) == overrides)
        if kept and not same:
            sys.exit(f"--keep_scored: {out}'s {name!r} was scored with other settings (episodes "
                     f"{before.get('episodes_per_task')}, {before.get('free_form_phrasings')}, model options "
                     f"{before.get('model_options', {})}); score its seeds again")

    seeds = {}
    for seed_dir, ckpt, _ in finished:
        module = load_with_config_target(ckpt)
        suite, templated = module.evaluation_suite(), module.zero_shot_tasks()
        base = module.zero_shot(episodes=args.episodes)
        phrasings = validation if val_split else held  # the test tasks' held-out set is never read for a split
        free = None
        if all(t.task in phrasings for t in templated):
            free = _phrased(module, suite, templated, {t.task: phrasings[t.task] for t in templated}, args.episodes)
        grammar = None
        if args.grammar:  # the training grammar's own kind of sentence, drawn afresh for the test tasks
            grammar = _phrased(module, suite, templated, _grammar_sentences(module, suite, templated, grammar_name),
                               args.episodes)
        text_off = None
        off_dir = off_root / seed_dir.name if off_root is not None else None
        if off_dir is not None and (off_dir / "done.json").exists():
            final = final_evaluation(off_dir, evaluations(off_dir), config_target(benchmark))
            text_off = final["mean_return"] if final else None
        seeds[seed_dir.name] = {"templated": _summary(base), "text_off": text_off,
                                **({"free_form": _summary(free)} if free else {}),
                                **({"grammar": _summary(grammar)} if grammar else {}),
                                "checkpoint": str(ckpt)}
        s = seeds[seed_dir.name]
        print(f"{benchmark} {seed_dir.name}: " + ", ".join(f"{k} {s[k]['mean_return']:.1f}" for k in ("templated", "free_form", "grammar")
                                                           if k in s) + f", text-off {text_off}", flush=True)
    for seed in kept:
        print(f"{benchmark} {seed}: no checkpoint here; kept as scored in {out} ({name!r})", flush=True)
    seeds = dict(sorted({**seeds, **kept}.items()))
    entry = {"benchmark": benchmark, "text_variety": variety, "text_grammar": grammar_name,
             **({"return_free": return_free} if return_free else {}),
             **({"model_options": overrides} if overrides else {}),
             "tasks": "val_tasks" if val_split else "test",
             "free_form_phrasings": phrasings_file, "seeds": seeds, "episodes_per_task": args.episodes, "zero_shot_target": config_target(benchmark),
             "machine": f"{platform.machine()}, CPU"}
    for kind in ("templated", "free_form", "grammar"):
        if not all(kind in s for s in seeds.values()):
            continue
        values = [s[kind]["mean_return"] for s in seeds.values()]
        entry[kind] = {"mean": float(np.mean(values)), "std": float(np.std(values))}
    offs = [s["text_off"] for s in seeds.values() if s["text_off"] is not None]
    if len(offs) == len(seeds) and seeds and not val_split:
        gaps = [(s["templated"]["mean_return"] - s["free_form"]["mean_return"]) / (s["templated"]["mean_return"] - s["text_off"])
                for s in seeds.values()]
        entry["gap_relative_to_text_off"] = {"per_seed": gaps, "mean": float(np.mean(gaps))}
    report[name] = entry
    write_text_atomic(out, json.dumps(report, indent=2) + "\n")
    write_text_atomic(out.with_suffix(".md"), _table(report))
    if args.readme:
        from tgdt.utils.io import fill_between_markers

        fill_between_markers(ROOT / "README.md", "free_form_eval.py", _table(report))
    print(_table(report))


def _model_overrides(config, benchmark: str) -> dict:
    """The training options of a run's model that differ from conf/<benchmark>.yaml (over TGDTModule's defaults):
    what tells, say, a goal-loss run from a plain one. Evaluation options (``eval_*``) are left out."""
    import inspect

    from omegaconf import OmegaConf

    from tgdt.model.lightning import TGDTModule

    shipped = {k: v.default for k, v in inspect.signature(TGDTModule.__init__).parameters.items()
               if v.default is not inspect.Parameter.empty}
    path = ROOT / "conf" / f"{benchmark}.yaml"
    shipped.update(OmegaConf.to_container(OmegaConf.load(path)).get("model", {}) if path.exists() else {})
    trained = OmegaConf.to_container(config).get("model", {})
    trained = trained.get("init_args", trained)
    return {k: v for k, v in sorted(trained.items())
            if not k.startswith("eval_") and k in shipped and v != shipped[k]}


GRAMMAR_SENTENCES = 4  # per test task, drawn with seeds (99, task, i): not the training draws' (seed, task, episode, i)


def _grammar_sentences(module, suite, templated, grammar: str = "v1") -> dict[int, list[str]]:
    from tgdt.tasks import TaskStats, infer_task_stats
    from tgdt.tasks.phrasing import varied_description

    stats = {int(t): TaskStats(**s) for t, s in module.evaluation_context["train_stats"].items()}
    return {t.task: [varied_description(suite, t.task, infer_task_stats(suite, t.task, stats), t.target_return,
                                        np.random.default_rng([99, t.task, i]), grammar=grammar)
                for i in range(GRAMMAR_SENTENCES)]
            for t in templated}


def _phrased(module, suite, templated, phrasings_of: dict[int, list[str]], episodes: int) -> dict:
    """Every test task from its phrasings (each a share of the episodes; episode i of task j keeps the seed
    it has in the templated evaluation), at the templated target return."""
    from tgdt.evaluation import ZeroShotTask, aggregate, evaluate
    from tgdt.policy import TGDTPolicy

    per_task = {}
    for j, task in enumerate(templated):
        shares = np.array_split(np.arange(episodes), len(phrasings_of[task.task]))
        # fewer episodes than phrasings: the last phrasings get none and are not scored
        phrasings = [text for text, share in zip(phrasings_of[task.task], shares) if len(share)]
        parts = []
        for text, share in zip(phrasings, shares):
            r = evaluate(lambda texts, targets: TGDTPolicy(module, texts, targets), suite,
                         [ZeroShotTask(task.task, text, task.target_return)], len(share),
                         j * episodes + int(share[0]), max_envs=module.hparams.get("eval_max_envs"))
            parts.append(r["tasks"][str(task.task)])
        per_task[str(task.task)] = _merge(parts, phrasings)
    return aggregate(suite, per_task, episodes, 0)


def _merge(parts: list[dict], phrasings: list[str]) -> dict:
    """One task's entry from its phrasings' entries (episodes pooled)."""
    returns = [x for p in parts for x in p["returns"]]
    entry = {"descriptions": phrasings, "target_return": parts[0]["target_return"], "mean_return": float(np.mean(returns)),
             "std_return": float(np.std(returns)), "returns": returns,
             "per_phrasing": [{"description": t, "mean_return": p["mean_return"]} for t, p in zip(phrasings, parts)]}
    weights = np.array([len(p["returns"]) for p in parts], dtype=float)
    for key in ("mean_velocity", "heading_error_deg", "speed_along_goal", "success_rate", "direction_agreement"):
        if key in parts[0]:
            entry[key] = float(np.average([p[key] for p in parts], weights=weights))
    for key in ("goal_velocity", "goal_angle_deg", "goal_direction"):
        if key in parts[0]:
            entry[key] = parts[0][key]
    if "goal_angle_deg" in parts[0]:
        headings = np.radians([p["heading_deg"] for p in parts])
        entry["heading_deg"] = float(np.degrees(np.arctan2(np.average(np.sin(headings), weights=weights),
                                                           np.average(np.cos(headings), weights=weights))) % 360)
    return entry


def _summary(result: dict) -> dict:
    out = {"mean_return": result["mean_return"], "per_task": {t: v["mean_return"] for t, v in result["tasks"].items()}}
    for key in ("success_rate", "goal_following"):
        if key in result:
            out[key] = result[key]
    return out


def _table(report: dict) -> str:
    lines = ["| benchmark | seeds | templated | free-form (held out) | grammar sentences | text-off "
             "| gap / (templated - text-off) | goal following, templated / free-form / grammar (mean of seeds) |",
             "|---|---|---|---|---|---|---|---|"]
    for name, e in report.items():
        seeds = list(e["seeds"].values())
        offs = [s["text_off"] for s in seeds if s["text_off"] is not None]
        gap = f"{e['gap_relative_to_text_off']['mean']:.0%}" if "gap_relative_to_text_off" in e else ""
        follow = " / ".join(_follow([s[k].get("goal_following", {}) for s in seeds]) if k in e else "-"
                            for k in ("templated", "free_form", "grammar"))  # "-": not evaluated
        off = f"{np.mean(offs):.1f}" if offs else ""
        grammar, free = (f"{e[k]['mean']:.1f} +- {e[k]['std']:.1f}" if k in e else "" for k in ("grammar", "free_form"))
        lines.append(f"| {name} | {len(seeds)} | {e['templated']['mean']:.1f} +- {e['templated']['std']:.1f} "
                     f"| {free} | {grammar} | {off} | {gap} | {follow} |")
    return "\n".join(lines) + "\n"


def _follow(per_seed: list[dict]) -> str:
    """Goal following averaged over seeds (a seed whose correlation is undefined is left out of r)."""
    g = per_seed[0] if per_seed else {}
    if "correlation" in g:
        corrs = [x["correlation"] for x in per_seed if x.get("correlation") is not None]
        corr = f"{np.mean(corrs):.2f}" if corrs else "n/a"
        return f"r {corr}, MAE {np.mean([x['mean_absolute_error'] for x in per_seed]):.2f} m/s"
    if "mean_heading_error_deg" in g:
        return f"heading error {np.mean([x['mean_heading_error_deg'] for x in per_seed]):.0f} deg"
    if "direction_agreement" in g:
        return f"direction {np.mean([x['direction_agreement'] for x in per_seed]):.0%}"
    return ""


if __name__ == "__main__":
    main()

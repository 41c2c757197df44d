"""Which words of a Cheetah-vel description a TG-DT follows: the speed it states, or its return figures.

    python scripts/text_shortcut.py --runs runs/tuning/vel_variety_v2_goal_dt/cheetah_vel/full --tag split_v2_goal1_dt
    python scripts/text_shortcut.py --model zoo:cheetah_vel-medium --tag zoo
    python scripts/text_shortcut.py --data runs/tuning/vel_template_split/cheetah_vel/full/seed0 --tag data

In the template every training task quotes its own typical return ("an expected return of -12.2") and
every trajectory its return, and on Cheetah-vel both figures rise and fall with the speed the task
asks for: a model can tell the tasks apart by those figures without reading the speed. A zero-shot
description's figures are interpolated from the nearest training tasks (``infer_task_stats``), so they
still carry the goal; a person's words quote none. This script asks each checkpoint which one it
follows. The zero-shot tasks' templated descriptions (the split's val tasks for a checkpoint trained
with ``data.val_tasks``, else the test tasks) are rolled out three ways, at each task's own target
return-to-go:

- ``as written``;
- ``speed swapped``: task j's speed words replaced by those of a partner task (the tasks in order of
  speed, each paired with the one half the list away), its return figures kept;
- ``returns swapped``: the partner's return figures written into task j's description, its speed kept.

For each, the achieved mean forward velocity per task against the speed the text states and against
the partner's (mean absolute error, correlation across tasks), and, for a fit with ``model.goal_weight``,
what its goal head reads from the same texts. ``--data`` instead measures, on a run's training data (its
config's data module), how well a trajectory's return alone names its task's speed. Nothing is chosen on
these numbers. Writes ``results/diagnostics/text_shortcut_cheetah_vel[_<tag>].json`` (atomically).
"""

from __future__ import annotations

import argparse
import json
import platform
import re
import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
SPEED = re.compile(r"velocity of around (\d+(?:\.\d+)?) m/s")
RETURN = re.compile(r"return of (-?\d+(?:\.\d+)?)")
CONDITIONS = ("as written", "speed swapped", "returns swapped")


def partners(goals: list[float]) -> list[int]:
    """Each task's partner: in order of goal, the task half the list further on (cyclically)."""
    order = list(np.argsort(goals))
    shift = max(1, len(order) // 2)
    partner = [0] * len(order)
    for rank, j in enumerate(order):
        partner[j] = int(order[(rank + shift) % len(order)])
    return partner


def swapped(text: str, donor: str, pattern: re.Pattern) -> str:
    """``text`` with each of ``pattern``'s figures replaced, in order, by ``donor``'s."""
    mine, theirs = pattern.findall(text), pattern.findall(donor)
    if not mine or len(mine) != len(theirs):
        raise SystemExit(f"a description does not read as the paper's template ({pattern.pattern!r} found "
                         f"{len(mine)} and {len(theirs)} times): {text[:120]}...")
    figures = iter(theirs)
    return pattern.sub(lambda m: m.group(0).replace(m.group(1), next(figures)), text)


def conditions(tasks) -> tuple[dict[str, list[str]], list[int]]:
    """The three texts of every task, and each task's partner."""
    goals = [float(SPEED.findall(t.description)[0]) if SPEED.findall(t.description) else np.nan for t in tasks]
    partner = partners(goals)
    texts = {"as written": [t.description for t in tasks],
             "speed swapped": [swapped(t.description, tasks[p].description, SPEED) for t, p in zip(tasks, partner)],
             "returns swapped": [swapped(t.description, tasks[p].description, RETURN) for t, p in zip(tasks, partner)]}
    return texts, partner


def score(module, episodes: int) -> dict:
    from goal_readout import read_goal
    from tgdt.evaluation import ZeroShotTask, evaluate
    from tgdt.policy import TGDTPolicy

    suite, tasks = module.evaluation_suite(), module.zero_shot_tasks()
    if suite.family != "cheetah_vel":
        raise SystemExit(f"text_shortcut reads Cheetah-vel's speeds; this checkpoint is {suite.family!r}")
    texts, partner = conditions(tasks)
    goals = np.array([float(suite.parameters[t.task]) for t in tasks])
    row = {"tasks": [t.task for t in tasks], "goal": goals.tolist(), "partner": [tasks[p].task for p in partner],
           "episodes_per_task": episodes}
    for name in CONDITIONS:
        asked = goals if name != "speed swapped" else goals[partner]  # the speed the text states
        quoted = goals[partner] if name == "returns swapped" else goals  # the task whose return figures it quotes
        r = evaluate(lambda t, g: TGDTPolicy(module, t, g), suite,
                     [ZeroShotTask(t.task, text, t.target_return) for t, text in zip(tasks, texts[name])], episodes, 0,
                     max_envs=module.hparams.get("eval_max_envs"))
        got = np.array([r["tasks"][str(t.task)]["mean_velocity"] for t in tasks])
        entry = {"achieved": got.round(4).tolist(), "mean_return": r["mean_return"],
                 "against_stated_speed": _fit(asked, got), "against_quoted_returns_task": _fit(quoted, got)}
        if getattr(module, "goal_head", None) is not None:
            read = read_goal(module, texts[name])[:, 0]
            entry["goal_head"] = {"read": read.round(4).tolist(), "against_stated_speed": _fit(asked, read),
                                  "against_quoted_returns_task": _fit(quoted, read)}
        row[name] = entry
        print(f"  {name}: achieved {np.round(got, 2).tolist()}, MAE to stated {entry['against_stated_speed']['mae']:.2f}, "
              f"to the returns' task {entry['against_quoted_returns_task']['mae']:.2f}", flush=True)
    return row


def _fit(target: np.ndarray, got: np.ndarray) -> dict:
    corr = float(np.corrcoef(target, got)[0, 1]) if got.std() > 0 and target.std() > 0 else None
    return {"mae": float(np.abs(got - target).mean()), "correlation": corr}


def data_figures(run: Path) -> dict:
    """How well the training trajectories' returns name their tasks' speeds, in a run's own training data."""
    import importlib

    from omegaconf import OmegaConf

    configs = sorted(run.glob("version_*/config.yaml"))
    if not configs:
        raise SystemExit(f"no version_*/config.yaml under {run}")
    data = OmegaConf.to_container(OmegaConf.load(configs[-1]))["data"]
    module_name, class_name = data["class_path"].rsplit(".", 1)
    datamodule = getattr(importlib.import_module(module_name), class_name)(**data["init_args"])
    datamodule.setup("fit")
    speeds, returns = [], []
    for task, episodes in datamodule.train_episodes.items():
        for episode in episodes:
            speeds.append(float(datamodule.suite.parameters[task]))
            returns.append(float(episode.episode_return))
    speeds, returns = np.array(speeds), np.array(returns)
    by_return = speeds[np.argsort(returns)]
    # the speed of the trajectory whose return is next to each one's (its neighbour below, the lowest's above)
    neighbour = np.concatenate([by_return[1:2], by_return[:-1]])
    return {"run": str(run), "trajectories": len(speeds), "correlation_return_speed": float(np.corrcoef(returns, speeds)[0, 1]),
            "nearest_return_speed_error": float(np.abs(neighbour - by_return).mean()),
            "chance_speed_error": float(np.abs(speeds[:, None] - speeds[None]).mean())}


def main(argv=None) -> dict:
    from acceptance_report import load_with_config_target
    from tgdt.model.lightning import TGDTModule
    from tgdt.utils.io import write_text_atomic

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--runs", type=Path, help="<runs>/<benchmark>/full: its seed<N>/ folders' last checkpoints")
    which.add_argument("--model", help="a pretrained model, zoo:NAME or a folder")
    which.add_argument("--data", type=Path, help="a run's folder (seed<N>): its training data's returns against speeds")
    p.add_argument("--episodes", type=int, default=10, help="episodes per task and condition")
    p.add_argument("--tag", default="")
    args = p.parse_args(argv)
    if args.episodes < 1:
        raise SystemExit(f"--episodes must be >= 1, got {args.episodes}")
    torch.set_num_threads(1)
    path = ROOT / f"results/diagnostics/text_shortcut_cheetah_vel{'_' + args.tag if args.tag else ''}.json"
    if args.data:
        out = {"benchmark": "cheetah_vel", "unit": "m/s", "data": data_figures(args.data)}
        write_text_atomic(path, json.dumps(out, indent=1) + "\n")
        print(f"{out['data']}; wrote {path}")
        return out
    models = []
    if args.model:
        models.append((args.model, TGDTModule.from_pretrained(args.model.removeprefix("zoo:"))))
    else:
        for seed_dir in sorted(args.runs.glob("seed*")):
            ckpts = sorted(seed_dir.glob("version_*/checkpoints/last.ckpt"))
            if ckpts:
                models.append((str(ckpts[-1]), load_with_config_target(ckpts[-1])))
        if not models:
            raise SystemExit(f"no checkpoint under {args.runs}/seed*/version_*/checkpoints/last.ckpt")
    rows = []
    for source, module in models:
        print(source, flush=True)
        rows.append({"source": source, **score(module.eval(), args.episodes)})
    summary = {name: {kind: float(np.mean([r[name][kind]["mae"] for r in rows]))
                      for kind in ("against_stated_speed", "against_quoted_returns_task")} for name in CONDITIONS}
    out = {"benchmark": "cheetah_vel", "unit": "m/s", "mean_abs_error": summary, "runs": rows,
           "machine": f"{platform.machine()}, CPU, torch {torch.__version__}"}
    write_text_atomic(path, json.dumps(out, indent=1) + "\n")
    print(f"mean abs error (m/s): {summary}; wrote {path}")
    return out


if __name__ == "__main__":
    main()

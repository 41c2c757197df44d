"""Which goal does a description point to in the text space? Templated vs held-out free-form, no episodes.

    python scripts/free_form_retrieval.py --models cheetah_vel-medium ant_dir-medium

For each test task of a zoo model (or a checkpoint, ``--models path/last.ckpt``), its templated
description (as ``tgdt test`` builds it) and each held-out phrasing of ``tests/data/free_form.yaml``
are matched to the *training* task whose templated description is nearest, in two spaces:

* ``trained``: TBC's normalised [CLS] feature, the space data sharing and the target inference of
  :func:`tgdt.retrieval.retrieved_target_returns` retrieve in;
* ``minilm``: the frozen MiniLM's own sentence embedding (mean-pooled token states, L2-normalised),
  the space before any training.

The nearest training task's goal is compared with the text's: speed error (Cheetah-vel, m/s) or
angle error (Ant-dir, degrees). It tells whether a text's goal is there to be read at all before the
decoder reads it: a phrasing that retrieves a far goal in both spaces is one the text encoder does
not place near its meaning. ``chance`` is the error of a training task drawn at random. No environment
is stepped; seconds on a CPU. Writes ``results/diagnostics/free_form_retrieval.json`` (atomically).
The held-out phrasings cover the test tasks only, so a ``val_tasks`` checkpoint is refused.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HELD_OUT = ROOT / "tests" / "data" / "free_form.yaml"
GOAL_ERRORS = {"cheetah_vel": ("m/s", lambda a, b: abs(a - b)),
               "ant_dir": ("deg", lambda a, b: abs((math.degrees(a - b) + 180.0) % 360.0 - 180.0))}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="+", default=["cheetah_vel-medium", "ant_dir-medium"],
                   help="zoo names or checkpoint paths (benchmarks with a numeric goal: " + ", ".join(GOAL_ERRORS) + ")")
    p.add_argument("--out", default=str(ROOT / "results" / "diagnostics" / "free_form_retrieval.json"))
    args = p.parse_args()

    import torch
    import yaml

    from tgdt.model.lightning import TGDTModule
    from tgdt.retrieval import text_features
    from tgdt.tasks import TaskStats, describe_trajectory
    from tgdt.utils.io import write_text_atomic

    held_out = yaml.safe_load(HELD_OUT.read_text())
    out = {"machine": f"{platform.machine()}, CPU", "held_out": str(HELD_OUT.relative_to(ROOT)), "models": {}}
    for name in args.models:
        module = (TGDTModule.from_checkpoint(name) if name.endswith(".ckpt") else TGDTModule.from_pretrained(name))
        module.eval()
        suite = module.evaluation_suite()
        if module.evaluation_context.get("val_tasks"):
            raise SystemExit(f"{name}: trained with val_tasks; the held-out phrasings cover the test tasks only")
        if suite.name not in GOAL_ERRORS:
            raise SystemExit(f"{name}: benchmark {suite.name!r} has no numeric goal to compare; "
                             f"allowed: {', '.join(GOAL_ERRORS)}")
        unit, error = GOAL_ERRORS[suite.name]
        goal = suite.parameters
        targets = module.training_targets()
        stats = {int(t): TaskStats(**s) for t, s in module.evaluation_context["train_stats"].items()}
        train = sorted(stats)
        train_texts = [describe_trajectory(suite, t, stats[t], targets[t]).text for t in train]

        @torch.no_grad()
        def minilm(texts: list[str]) -> torch.Tensor:
            return module.text_encoder.sentence_embeddings(texts).float()

        spaces = {"trained": lambda texts: text_features(module, texts), "minilm": minilm}
        bank = {s: f(train_texts) for s, f in spaces.items()}

        def nearest(texts: list[str]) -> dict[str, list[int]]:
            return {s: [train[i] for i in (f(texts) @ bank[s].t()).argmax(1).tolist()] for s, f in spaces.items()}

        templated = {z.task: z.description for z in module.zero_shot_tasks()}
        rows, summary = [], {}
        for task in suite.test_tasks:
            kinds = [("templated", templated[task])] + [("free_form", x) for x in held_out[suite.name][task]]
            found = nearest([text for _, text in kinds])
            for j, (kind, text) in enumerate(kinds):
                row = {"task": task, "goal": float(goal[task]), "kind": kind, "text": text}
                for s in spaces:
                    u = found[s][j]
                    row[s] = {"nearest_task": u, "goal": float(goal[u]), "error": error(float(goal[u]), float(goal[task]))}
                rows.append(row)
        for kind in ("templated", "free_form"):
            for s in spaces:
                errs = [r[s]["error"] for r in rows if r["kind"] == kind]
                summary[f"{kind}/{s}"] = sum(errs) / len(errs)
        # chance: a training task drawn at random, averaged over the test tasks
        summary["chance"] = sum(error(float(goal[u]), float(goal[t])) for t in suite.test_tasks for u in train) / (
            len(suite.test_tasks) * len(train))
        out["models"][name] = {"benchmark": suite.name, "unit": unit, "mean_error": summary, "texts": rows}
        print(name, unit, {k: round(v, 3) for k, v in summary.items()}, flush=True)

    write_text_atomic(args.out, json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

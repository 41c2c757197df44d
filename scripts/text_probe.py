"""Can a reader trained on the phrasing grammar find the goal in text it has not seen? A probe, no episodes.

    python scripts/text_probe.py --benchmark cheetah_vel --seeds 0 1 2

TG-DT's decoder has to read the goal (a speed, a heading) out of the frozen text encoder's token
states. This asks the same of a small reader with nothing else to learn, on Cheetah-vel's or
Ant-dir's ``val_tasks`` split (the held-out *training* tasks that choices are made on):

* training texts: ``--per_task`` grammar sentences (:func:`tgdt.tasks.phrasing.varied_description`,
  as ``data.text_variety`` draws them) and the template, of the split's training tasks;
* the reader: a learned query attends over the token states (attention pooling), an MLP maps the
  pooled state to the goal (speed in m/s; for Ant-dir the heading's (cos, sin)), trained with MSE;
  ``ridge`` beside it is a linear map of MiniLM's mean-pooled sentence embedding;
* scored on the val tasks: their templated descriptions, fresh grammar sentences, and the
  validation phrasings of ``tgdt/tasks/val_phrasings.yaml`` (written apart from the grammar and
  from the test tasks' held-out set), as the mean absolute goal error (m/s, or degrees).

``--grammar v2`` trains (and draws the val tasks' grammar sentences) with the broader grammar
(``data.text_grammar``). ``--numbers`` appends ``model.text_numbers``' number features to the token states,
``--angles`` ``model.text_angles``' (Ant-dir's config has them on). The test tasks'
held-out phrasings (``tests/data/free_form.yaml``) are not read: what this script measures may
choose things. Every quoted return is drawn at random around the family's typical returns (the
probe reads the goal, and returns are the numbers that sit beside it). Seconds to minutes on a CPU.
Writes ``results/diagnostics/text_probe_<benchmark>[_<tag>].json`` (atomically).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
from pathlib import Path

import numpy as np
import torch
import yaml
from torch import nn

ROOT = Path(__file__).resolve().parents[1]
VAL_TASKS = {"cheetah_vel": [4, 12, 20, 30, 37], "ant_dir": [3, 14, 27, 35, 46]}  # conf/README.md's splits
RETURNS = {"cheetah_vel": (-250.0, -30.0), "ant_dir": (-50.0, 400.0)}  # where the quoted returns are drawn


def goal_target(benchmark: str, parameter: float) -> list[float]:
    """What the reader regresses: the speed, or the heading as (cos, sin) so 359 and 1 degree are close."""
    return [parameter] if benchmark == "cheetah_vel" else [math.cos(parameter), math.sin(parameter)]


def goal_error(benchmark: str, predicted: np.ndarray, parameter: np.ndarray) -> np.ndarray:
    """Absolute error per text: m/s, or degrees between the predicted and the true heading."""
    if benchmark == "cheetah_vel":
        return np.abs(predicted[:, 0] - parameter)
    diff = np.arctan2(predicted[:, 1], predicted[:, 0]) - parameter
    return np.degrees(np.abs(np.arctan2(np.sin(diff), np.cos(diff))))


def probe_texts(benchmark: str, per_task: int, seed: int, grammar_name: str = "v1") -> dict[str, list[tuple[str, float]]]:
    """(text, goal parameter) pairs: grammar + template of the training tasks; three sets of the val tasks."""
    from tgdt.tasks import TaskStats, describe_trajectory, load_suite
    from tgdt.tasks.phrasing import varied_description

    suite = load_suite(benchmark).validation_split(VAL_TASKS[benchmark])
    rng = np.random.default_rng(seed)
    low, high = RETURNS[benchmark]

    def stats() -> tuple[TaskStats, float]:
        return TaskStats(suite.episode_length, float(rng.uniform(low, high))), float(rng.uniform(low, high))

    def grammar(task: int, n: int) -> list[tuple[str, float]]:
        out = []
        for _ in range(n):
            s, r = stats()
            out.append((varied_description(suite, task, s, r, rng, grammar=grammar_name), suite.parameters[task]))
        return out

    def template(task: int) -> tuple[str, float]:
        s, r = stats()
        return describe_trajectory(suite, task, s, r).text, suite.parameters[task]

    train = [x for t in suite.train_tasks for x in grammar(t, per_task) + [template(t) for _ in range(per_task // 4)]]
    phrasings = yaml.safe_load((ROOT / "tgdt/tasks/val_phrasings.yaml").read_text(encoding="utf-8"))[benchmark]
    return {
        "train": train,
        "val templated": [template(t) for t in suite.test_tasks for _ in range(4)],
        "val grammar": [x for t in suite.test_tasks for x in grammar(t, 20)],
        "val phrasings": [(text, suite.parameters[int(t)]) for t, texts in phrasings.items() for text in texts],
    }


class AttentionReader(nn.Module):
    """A learned query attends over token states; an MLP maps the pooled state to the goal."""

    def __init__(self, width: int, out: int, hidden: int = 128):
        super().__init__()
        self.key = nn.Linear(width, hidden)
        self.query = nn.Parameter(torch.zeros(hidden))
        self.head = nn.Sequential(nn.LayerNorm(width), nn.Linear(width, hidden), nn.GELU(), nn.Linear(hidden, out))

    def forward(self, states: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:  # (B, L, D), (B, L) -> (B, out)
        scores = (torch.tanh(self.key(states)) @ self.query).masked_fill(~mask, float("-inf"))  # (B, L)
        pooled = (scores.softmax(-1)[..., None] * states).sum(1)  # (B, D)
        return self.head(pooled)


def encode(encoder, texts: list[str]) -> tuple[torch.Tensor, torch.Tensor]:
    encoder.precompute(texts)
    states, mask = encoder(texts)
    return states.float(), mask


def train_reader(benchmark, encoder, train, seed: int, steps: int, batch: int = 64) -> AttentionReader:
    torch.manual_seed(seed)
    states, mask = encode(encoder, [t for t, _ in train])
    y = torch.tensor([goal_target(benchmark, p) for _, p in train], dtype=torch.float32)
    reader = AttentionReader(states.shape[-1], y.shape[-1])
    opt = torch.optim.AdamW(reader.parameters(), lr=1e-3, weight_decay=1e-4)
    g = torch.Generator().manual_seed(seed)
    for _ in range(steps):
        i = torch.randint(len(train), (batch,), generator=g)
        loss = nn.functional.mse_loss(reader(states[i], mask[i]), y[i])
        opt.zero_grad()
        loss.backward()
        opt.step()
    return reader.eval()


def ridge(benchmark, encoder, train, alpha: float = 1e-2):
    """Least squares from the mean-pooled, unit-norm sentence embedding (with a bias) to the goal."""
    x = encoder.sentence_embeddings([t for t, _ in train]).float()
    x = torch.cat([x, torch.ones(len(x), 1)], 1)
    y = torch.tensor([goal_target(benchmark, p) for _, p in train], dtype=torch.float32)
    w = torch.linalg.solve(x.T @ x + alpha * torch.eye(x.shape[1]), x.T @ y)

    def predict(texts):
        z = encoder.sentence_embeddings(texts).float()
        return torch.cat([z, torch.ones(len(z), 1)], 1) @ w

    return predict


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--benchmark", choices=sorted(VAL_TASKS), default="cheetah_vel")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--per_task", type=int, default=40, help="grammar sentences per training task")
    p.add_argument("--steps", type=int, default=1500, help="reader training steps (batches of 64)")
    p.add_argument("--numbers", action="store_true", help="append model.text_numbers' number features")
    p.add_argument("--angles", action="store_true", help="append model.text_angles' angle features")
    p.add_argument("--grammar", default="v1", help="the phrasing grammar of the training sentences (v1, v2)")
    p.add_argument("--tag", default="", help="suffix of the output file")
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args(argv)
    from tgdt.model.text_encoder import PretrainedTextEncoder
    from tgdt.utils.io import write_text_atomic

    torch.set_num_threads(1)
    encoder = PretrainedTextEncoder(numbers=args.numbers, angles=args.angles).eval()
    runs = []
    for seed in args.seeds:
        sets = probe_texts(args.benchmark, args.per_task, seed, args.grammar)
        reader = train_reader(args.benchmark, encoder, sets["train"], seed, args.steps)
        linear = ridge(args.benchmark, encoder, sets["train"])
        row = {"seed": seed, "train_texts": len(sets["train"])}
        for name, pairs in sets.items():
            texts, params = [t for t, _ in pairs], np.array([q for _, q in pairs])
            with torch.no_grad():
                states, mask = encode(encoder, texts)
                read = reader(states, mask).numpy()
                lin = linear(texts).numpy()
            row[name] = {"reader": float(goal_error(args.benchmark, read, params).mean()),
                         "ridge": float(goal_error(args.benchmark, lin, params).mean())}
            if name == "val phrasings":
                row["per phrasing"] = [{"text": t, "goal": float(q), "reader": float(v)} for t, q, v in
                                       zip(texts, params, goal_target_readout(args.benchmark, read))]
        runs.append(row)
        print(f"seed {seed}: " + ", ".join(f"{k} {row[k]['reader']:.3g} (ridge {row[k]['ridge']:.3g})"
                                          for k in sets))
    names = list(sets)
    summary = {k: {m: float(np.mean([r[k][m] for r in runs])) for m in ("reader", "ridge")} for k in names}
    unit = "m/s" if args.benchmark == "cheetah_vel" else "degrees"
    out = {"benchmark": args.benchmark, "val_tasks": VAL_TASKS[args.benchmark], "unit": unit,
           "numbers": args.numbers, "angles": args.angles, "grammar": args.grammar, "per_task": args.per_task, "steps": args.steps,
           "chance": chance(args.benchmark), "mean_abs_error": summary, "runs": runs,
           "machine": f"{platform.machine()}, CPU, torch {torch.__version__}"}
    path = args.out or ROOT / f"results/diagnostics/text_probe_{args.benchmark}{'_' + args.tag if args.tag else ''}.json"
    write_text_atomic(path, json.dumps(out, indent=1))
    print(f"mean abs error ({unit}): " + ", ".join(f"{k} {v['reader']:.3g} (ridge {v['ridge']:.3g})"
                                                   for k, v in summary.items()) + f"; wrote {path}")
    return out


def goal_target_readout(benchmark: str, predicted: np.ndarray) -> list[float]:
    """The goal a reader's output names: m/s, or degrees in [0, 360)."""
    if benchmark == "cheetah_vel":
        return predicted[:, 0].tolist()
    return (np.degrees(np.arctan2(predicted[:, 1], predicted[:, 0])) % 360).tolist()


def chance(benchmark: str) -> float:
    """The error of guessing a training task's goal at random, averaged over the val tasks."""
    from tgdt.tasks import load_suite

    suite = load_suite(benchmark).validation_split(VAL_TASKS[benchmark])
    train = np.array([suite.parameters[t] for t in suite.train_tasks])
    errors = [goal_error(benchmark, np.array([goal_target(benchmark, q) for q in train]), np.full(len(train), suite.parameters[t]))
              for t in suite.test_tasks]
    return float(np.mean([e.mean() for e in errors]))


if __name__ == "__main__":
    main()

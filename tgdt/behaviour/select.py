"""Choose which behaviour checkpoints make each dataset quality, and publish them to the zoo.

Qualities follow the normalised score ``(R - R_random) / (R_expert - R_random)`` of a checkpoint's
mean return R over all tasks of the family, re-measured here with more episodes than the
training log's quick evaluations:

* expert: the best checkpoint;
* medium: the checkpoint whose score is nearest 0.5, and it must lie in [0.3, 0.7];
* mixed: five checkpoints nearest scores 0, 0.25, 0.5, 0.75 and 1, low to high.

Meta-World has no checkpoints: its qualities are action-noise levels on the scripted expert,
medium being the level whose success rate over the suite's training tasks is nearest 55%.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np

MEDIUM_RANGE = (0.3, 0.7)
MIXED_SCORES = (0.0, 0.25, 0.5, 0.75, 1.0)
METAWORLD_MEDIUM_SUCCESS = 0.55


def random_policy_return(family: str, episodes: int, seed: int = 0) -> float:
    """Mean return over all tasks of uniform-random actions (the 0 of the normalised score)."""
    from tgdt.data.collect import collect_task, random_source
    from tgdt.tasks import load_suite

    suite = load_suite(family)
    act_dim = suite.make_env(suite.task_ids[0]).action_space.shape[0]
    returns = [
        e.episode_return
        for task in suite.task_ids
        for e in collect_task(suite, task, [random_source(act_dim)], episodes, seed, "random")
    ]
    return float(np.mean(returns))


def measure_checkpoints(run_dir: Path, family: str, episodes: int, seed: int = 12345) -> dict[str, dict]:
    """Per checkpoint: mean return over all tasks and per task, with ``episodes`` per task."""
    from tgdt.behaviour.policy import load_actor
    from tgdt.behaviour.sac import evaluate

    out = {}
    paths = sorted((run_dir / "checkpoints").glob("step_*.safetensors"))
    if not paths:
        raise ValueError(f"no checkpoints in {run_dir / 'checkpoints'}; train with `tgdt behaviour train --out {run_dir}` first")
    for path in paths:
        actor, _ = load_actor(path)
        per_task = evaluate(actor, family, episodes, seed)
        out[path.stem] = {
            "mean_return": float(np.mean([np.mean(r) for r in per_task.values()])),
            "per_task": {str(t): float(np.mean(r)) for t, r in per_task.items()},
        }
    return out


def choose(measured: dict[str, dict], random_return: float) -> dict[str, list[str]]:
    if not measured:
        raise ValueError("no checkpoints to choose from")
    names = list(measured)
    returns = np.array([measured[n]["mean_return"] for n in names])
    expert = names[int(np.argmax(returns))]
    span = returns.max() - random_return
    if span <= 0:
        raise ValueError(f"the best checkpoint ({expert}, {returns.max():.1f}) does not beat the random policy ({random_return:.1f})")
    scores = (returns - random_return) / span
    medium = names[int(np.argmin(np.abs(scores - 0.5)))]
    medium_score = scores[names.index(medium)]
    if not MEDIUM_RANGE[0] <= medium_score <= MEDIUM_RANGE[1]:
        raise ValueError(f"no checkpoint scores within {MEDIUM_RANGE} (nearest: {medium} at {medium_score:.2f}); save checkpoints more often")
    mixed = []
    for target in MIXED_SCORES:
        for i in np.argsort(np.abs(scores - target)):
            if names[i] not in mixed:
                mixed.append(names[i])
                break
    mixed.sort(key=lambda n: measured[n]["mean_return"])
    return {"expert": [expert], "medium": [medium], "mixed": mixed}


def publish_family(run_dir: Path, family: str, zoo: Path, random_return: float, measured: dict, trained_by: str) -> dict:
    """Copy the chosen checkpoints and the training log into ``zoo``; return the registry additions."""
    chosen = choose(measured, random_return)
    best = max(m["mean_return"] for m in measured.values())
    files, sources = {}, {}
    (zoo / "behaviour" / family).mkdir(parents=True, exist_ok=True)
    shutil.copyfile(run_dir / "log.jsonl", zoo / "behaviour" / family / "train_log.jsonl")
    qualities_of = {n: [q for q, ns in chosen.items() if n in ns] for ns in chosen.values() for n in ns}
    for old in (zoo / "behaviour" / family).glob("step_*.safetensors"):  # no file the registry will not list
        if old.stem not in qualities_of:
            old.unlink()
    for quality, names in chosen.items():
        sources[quality] = {"sources": []}
        for name in names:
            key = f"behaviour/{family}/{name}"
            rel = f"{key}.safetensors"
            shutil.copyfile(run_dir / "checkpoints" / f"{name}.safetensors", zoo / rel)
            m = measured[name]
            files[key] = {
                "file": rel,
                "sha256": hashlib.sha256((zoo / rel).read_bytes()).hexdigest(),
                "kind": "behaviour_policy",
                "family": family,
                "qualities": qualities_of[name],
                "step": int(name.removeprefix("step_")),
                "mean_return": round(m["mean_return"], 2),
                "normalised_score": round((m["mean_return"] - random_return) / (best - random_return), 3),
                "trained_by": trained_by,
                "train_log": f"behaviour/{family}/train_log.jsonl",
            }
            sources[quality]["sources"].append({"policy": key})
    sources["random_return"] = round(random_return, 2)
    return {"files": files, "datasets": {family: sources}}


def metaworld_noise_levels(benchmark: str, levels: list[float], goals: int, seed: int = 0) -> dict[float, float]:
    """Success rate of the noisy scripted expert over the suite's training tasks, per noise level."""
    from tgdt.data.collect import _noisy_expert, collect_task
    from tgdt.envs.meta_world import ScriptedExpert
    from tgdt.tasks import load_suite

    suite = load_suite(benchmark)
    out = {}
    for noise in levels:
        rates = []
        for task in suite.train_tasks:
            source = _noisy_expert(ScriptedExpert(task), noise)
            episodes = collect_task(suite, task, [source], goals, seed, "probe")
            rates.append(np.mean([e.success.max() for e in episodes]))
        out[noise] = float(np.mean(rates))
        print(f"noise {noise:.2f}: success {out[noise]:.2f}", flush=True)
    return out


def write_registry(zoo: Path, additions: list[dict]) -> None:
    """Merge ``additions`` into ``zoo/registry.json``: a family's entry is replaced whole."""
    from tgdt.utils.io import write_text_atomic

    path = zoo / "registry.json"
    registry = json.loads(path.read_text()) if path.exists() else {"files": {}, "datasets": {}}
    for add in additions:
        for family in add.get("datasets", {}):
            registry["files"] = {k: v for k, v in registry["files"].items() if v.get("family") != family}
        registry["files"].update(add.get("files", {}))
        registry["datasets"].update(add.get("datasets", {}))
    write_text_atomic(path, json.dumps(registry, indent=2, sort_keys=True) + "\n")

"""Collect a benchmark's offline datasets from the zoo's behaviour: ``tgdt data collect``.

Per task, a pool of environments runs its episodes in rounds with one batched policy call per
step. MuJoCo behaviour is a zoo SAC actor with sampled actions; Meta-World behaviour is the
scripted expert (on the privileged observation) plus Gaussian action noise of the registry's
level. A quality with several sources (``mixed``) gives each source an equal share of the rounds.
Every random draw is seeded from (seed, task, episode): the same seed writes the same bytes.

Descriptions are filled here and stored with each episode: a task's statistics are those of its
expert data (collected first when missing), and each episode quotes its own return.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from tgdt.data.store import Episode, QUALITIES, data_root, dataset_id, load_task_dataset, write_task_dataset
from tgdt.tasks import TaskStats, TaskSuite, describe_trajectory, load_suite

EPISODES_PER_TASK = {"cheetah_dir": 100, "cheetah_vel": 100, "ant_dir": 100, "metaworld": 50}
POOL_SIZE = {"cheetah_dir": 20, "cheetah_vel": 20, "ant_dir": 20, "metaworld": 5}  # Meta-World envs cost ~0.5 s to build


@dataclass(frozen=True)
class Source:
    """One behaviour: ``act(obs, privileged_obs, generator) -> actions`` for a batch of one task."""

    name: str
    act: Callable[[np.ndarray, np.ndarray | None, torch.Generator], np.ndarray]


def behaviour_sources(suite: TaskSuite, quality: str, task: int) -> list[Source]:
    from tgdt import zoo

    specs = zoo.behaviour_sources(suite.family, quality)
    if suite.family == "metaworld":
        from tgdt.envs.meta_world import ScriptedExpert

        expert = ScriptedExpert(task)
        return [_noisy_expert(expert, float(s["noise"])) for s in specs]
    from tgdt.behaviour.policy import load_actor

    return [actor_source(s["policy"], load_actor(zoo.resolve(s["policy"]))[0], suite, task) for s in specs]


def actor_source(name: str, actor, suite: TaskSuite, task: int) -> Source:
    """A behaviour actor told ``task``'s features, sampling its actions."""
    from tgdt.behaviour.policy import task_features

    features = torch.as_tensor(task_features(suite.family, suite.parameters[task]))

    def act(obs, _privileged, generator):
        x = torch.cat([torch.as_tensor(obs, dtype=torch.float32), features.expand(len(obs), -1)], -1)
        with torch.no_grad():
            return actor.sample(x, generator)[0].numpy()

    return Source(name, act)


def random_source(act_dim: int) -> Source:
    """Uniform-random actions: the zero of the normalised score."""

    def act(obs, _privileged, generator):
        return (2 * torch.rand((len(obs), act_dim), generator=generator) - 1).numpy()

    return Source("uniform-random", act)


def _noisy_expert(expert, noise: float) -> Source:
    def act(_obs, privileged, generator):
        actions = np.stack([expert(p) for p in privileged])
        if noise > 0:
            actions = actions + noise * torch.randn(actions.shape, generator=generator, dtype=torch.float64).numpy()
        return np.clip(actions, -1.0, 1.0).astype(np.float32)

    return Source(f"metaworld-scripted-expert+noise{noise:g}", act)


def collect_task(suite: TaskSuite, task: int, sources: list[Source], episodes: int, seed: int, quality: str, on_episode=None) -> list[Episode]:
    """Run ``episodes`` episodes of ``task``, sources sharing the rounds equally; no descriptions yet."""
    pool_size = min(POOL_SIZE[suite.family], episodes)
    envs = [suite.make_env(task) for _ in range(pool_size)]
    metaworld = suite.family == "metaworld"
    # Each source gets an equal share of the episodes (the first ones one more when it does not
    # divide), run in rounds of at most pool_size; round r draws its noise from seed (seed, task, r).
    shares = [episodes // len(sources) + (i < episodes % len(sources)) for i in range(len(sources))]
    rounds, first_id = [], 0
    for source, share in zip(sources, shares):
        for start in range(first_id, first_id + share, pool_size):
            rounds.append((source, list(range(start, min(start + pool_size, first_id + share)))))
        first_id += share
    out: list[Episode] = []
    for r, (source, ids) in enumerate(rounds):
        live = envs[: len(ids)]
        generator = torch.Generator().manual_seed(_mix(seed, task, r))
        seeds = [_mix(seed, task, 10_000 + e) % (2**31) for e in ids]
        first = [
            env.reset(seed=s, options={"goal": e % 50} if metaworld else None)[0] for env, s, e in zip(live, seeds, ids)
        ]
        obs = [[o] for o in first]
        acts, rews, terms, truncs, succ = ([[] for _ in ids] for _ in range(5))
        running = list(range(len(ids)))
        current = np.stack(first)
        while running:
            privileged = np.stack([live[k].unwrapped.privileged_observation() for k in running]) if metaworld else None
            actions = source.act(current[running], privileged, generator)
            for a, k in zip(actions, list(running)):
                o, rew, term, trunc, info = live[k].step(a)
                obs[k].append(o)
                acts[k].append(a)
                rews[k].append(rew)
                terms[k].append(term)
                truncs[k].append(trunc)
                succ[k].append(float(info.get("success", 0.0)))
                current[k] = o
                if term or trunc:
                    running.remove(k)
        for k, e in enumerate(ids):
            out.append(
                Episode(
                    observations=np.asarray(obs[k], dtype=np.float32),
                    actions=np.asarray(acts[k], dtype=np.float32),
                    rewards=np.asarray(rews[k], dtype=np.float64),
                    terminations=np.asarray(terms[k], dtype=bool),
                    truncations=np.asarray(truncs[k], dtype=bool),
                    success=np.asarray(succ[k]) if metaworld else None,
                    seed=seeds[k],
                    meta={
                        "task": task,
                        "task_parameter": suite.parameters[task],
                        "goal": e % 50 if metaworld else None,  # Meta-World goal variation
                        "quality": quality,
                        "policy": source.name,
                    },
                )
            )
            if on_episode:
                on_episode()
    for env in envs:
        env.close()
    return out


def collect(
    benchmark: str,
    quality: str,
    seed: int = 0,
    episodes: int | None = None,
    tasks: list[int] | None = None,
    force: bool = False,
    root: Path | None = None,
    progress: bool = True,
) -> list[Path]:
    """Create ``quality`` datasets of every task of ``benchmark`` that has none (all with ``force``)."""
    from tgdt import zoo

    if quality not in QUALITIES:
        raise ValueError(f"unknown quality {quality!r}; qualities: {', '.join(QUALITIES)}")
    suite = load_suite(benchmark)
    if episodes is not None and (isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1):
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    if tasks is not None:
        if not tasks:
            raise ValueError(f"tasks must be None (every task) or a non-empty list of task ids, got {tasks!r}")
        tasks = [suite.check_task(t) for t in tasks]
    root = root or data_root()
    version = zoo.registry_version(suite.family)
    episodes = EPISODES_PER_TASK[suite.family] if episodes is None else episodes
    todo = [t for t in (suite.task_ids if tasks is None else tasks) if force or not _complete(suite, quality, t, version, root)]
    if quality != "expert" and todo:  # descriptions quote the expert data's statistics
        collect(benchmark, "expert", seed, episodes, todo, False, root, progress)
    written = []
    with _progress(progress and bool(todo)) as bar:
        job = bar.add_task(f"{benchmark} {quality}", total=len(todo) * episodes)
        for task in todo:
            sources = behaviour_sources(suite, quality, task)
            new = collect_task(suite, task, sources, episodes, seed, quality, on_episode=lambda: bar.advance(job))
            expert = new if quality == "expert" else load_task_dataset(suite.family, "expert", task, version, root=root).episodes
            stats = TaskStats.from_episodes([e.episode_return for e in expert], [e.length for e in expert])
            for e in new:
                e.meta["return"] = e.episode_return
                e.meta["description"] = describe_trajectory(suite, task, stats, e.episode_return).text
            written.append(
                write_task_dataset(
                    suite.family, quality, task, new, suite.env_id, {"task": task}, version,
                    algorithm=" + ".join(sorted({s.name for s in sources})), root=root,
                )
            )
    return written


def _complete(suite: TaskSuite, quality: str, task: int, version: str, root: Path) -> bool:
    try:
        load_task_dataset(suite.family, quality, task, version, root=root)
        return True
    except (FileNotFoundError, ValueError):  # missing, stale or damaged: (re)collect it
        return False


def _mix(*values: int) -> int:
    """A stable seed from several integers (Python's hash() of ints is stable too, but this is explicit)."""
    return int(np.random.SeedSequence(list(values)).generate_state(1, dtype=np.uint64)[0] % (2**63))


class _NoBar:
    def add_task(self, *_, **__):
        return 0

    def advance(self, *_):
        pass


def _progress(enabled: bool):
    import contextlib

    if not enabled:
        return contextlib.nullcontext(_NoBar())
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), TimeRemainingColumn())


__all__ = ["collect", "collect_task", "dataset_id", "EPISODES_PER_TASK"]

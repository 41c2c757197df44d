"""One LightningDataModule per benchmark: (description, trajectory segment) pairs from training tasks.

Every sample is a segment of ``context_length`` steps of one training trajectory with its own
description, the DT way: return-to-go (scaled per family), normalised states, actions, timesteps
and a mask that is False on the left padding of segments that start near the episode's end.
Tasks are balanced: a batch cycles through the training tasks in a shuffled order, so its
negatives come mostly from other tasks, and each sample carries its task id, quality and episode
return for the losses that need positives, plus ``same_task_negative``: the description of another
trajectory of the same task with a different return, TBM's same-task hard negative.

State normalisation statistics come from the training tasks' data only; they are part of the
module's ``state_dict`` (and so of a Lightning checkpoint), so a model can be evaluated without the
dataset. Test tasks never reach the training set; their data is reachable only through
:meth:`OfflineDataModule.few_shot_episodes`.
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar, Iterator

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, IterableDataset, get_worker_info

from tgdt.data.normalisation import ACTION_LIMIT, normalise_states, state_statistics
from tgdt.data.store import FAMILY_DIMS, QUALITIES, Episode, load_task_dataset
from tgdt.tasks import load_suite, with_trajectory_return

# Return-to-go is divided by this before it enters the model (Prompt-DT's scale for MuJoCo).
RTG_SCALE = {"cheetah_dir": 500.0, "cheetah_vel": 500.0, "ant_dir": 500.0, "metaworld": 1000.0}

def _global_rank() -> int:
    import torch.distributed as dist

    return dist.get_rank() if dist.is_available() and dist.is_initialized() else 0


class SegmentStream(IterableDataset):
    """Task-balanced random segments, ``samples`` per pass (an epoch); every pass draws new ones.

    Seeded: pass n of a single process draws from (seed, n); a DataLoader worker draws from
    (seed, the worker's per-epoch torch seed), which Lightning's seed_everything makes repeatable.
    In multi-process training (DDP) rank r > 0 draws from (seed, n, r): every rank its own
    segments, ``samples`` per pass each (the batch size is per process).
    """

    def __init__(self, episodes: dict[int, list[Episode]], context_length: int, state_mean: np.ndarray,
                 state_std: np.ndarray, rtg_scale: float, quality: str, seed: int, samples: int = 16_000,
                 segments_per_trajectory: int = 1, negative_gap: float | None = None,
                 variants: dict[int, list[list[str]]] | None = None, text_variety: float = 0.0,
                 start_share: float = 0.0, task_weights: dict[int, float] | None = None,
                 return_free_variants: dict[int, list[list[str]]] | None = None, return_free: float = 0.0):
        self.episodes = episodes
        self.tasks = sorted(episodes)
        # None: task-balanced (each pass over the tasks a permutation of them); else each trajectory
        # draw picks its task with these probabilities (few-shot rehearsal: see tgdt.adaptation)
        self.task_p = None
        if task_weights is not None:
            if sorted(task_weights) != self.tasks or any(not w >= 0 for w in task_weights.values()):
                raise ValueError(f"task_weights must give every task {self.tasks} a weight >= 0, got {task_weights}")
            w = np.array([task_weights[t] for t in self.tasks], dtype=np.float64)
            if not w.sum() > 0:
                raise ValueError(f"task_weights must not all be 0, got {task_weights}")
            self.task_p = w / w.sum()
        self.k = context_length
        self.state_mean, self.state_std = state_mean.astype(np.float32), state_std.astype(np.float32)
        self.rtg_scale = rtg_scale
        self.quality_index = QUALITIES.index(quality)
        self.seed = seed
        self.samples = samples
        self.segments_per_trajectory = segments_per_trajectory
        # text variety: with probability text_variety a trajectory draw reads one of its grammar
        # sentences (variants[task][episode]) instead of its templated description, for all its segments
        self.variants, self.text_variety = variants, float(text_variety)
        if self.text_variety > 0 and not variants:
            raise ValueError("text_variety > 0 needs the trajectories' grammar sentences (variants)")
        # of those draws, the share that reads the same sentence without its return clauses
        self.return_free_variants, self.return_free = return_free_variants, float(return_free)
        if self.return_free > 0 and not (self.text_variety > 0 and return_free_variants):
            raise ValueError("return_free > 0 needs text_variety > 0 and the sentences without returns (return_free_variants)")
        # the share of segments whose window opens at the episode's first step (see the data module)
        self.start_share = float(start_share)
        self._passes = 0
        self.negative_gap = float(0.2 * rtg_scale if negative_gap is None else negative_gap)
        if not self.negative_gap > 0:
            raise ValueError(f"negative_gap must be positive, got {negative_gap}")
        # each task's episode returns, sorted, for the same-task negatives
        self._sorted_returns = {}
        for t, eps in episodes.items():
            r = np.array([e.episode_return for e in eps], dtype=np.float64)
            order = np.argsort(r, kind="stable")
            self._sorted_returns[t] = (r[order], order)
        # return-to-go of every episode, computed once
        self._rtg = {t: [np.cumsum(e.rewards[::-1])[::-1].astype(np.float32) for e in eps] for t, eps in episodes.items()}

    def __iter__(self) -> Iterator[dict]:
        info = get_worker_info()
        rank = _global_rank()
        if info is None:
            rng, count = np.random.default_rng([self.seed, self._passes] + ([rank] if rank else [])), self.samples
            self._passes += 1
        else:  # the worker seed already differs by rank (Lightning seeds workers with the global rank)
            rng = np.random.default_rng([self.seed, info.seed % 2**32] + ([rank] if rank else []))
            count = self.samples // info.num_workers + (info.id < self.samples % info.num_workers)
        produced = 0
        while produced < count:
            order = rng.permutation(self.tasks) if self.task_p is None else rng.choice(self.tasks, len(self.tasks), p=self.task_p)
            for task in order:
                episode_index = int(rng.integers(len(self.episodes[int(task)])))
                variant = None
                if self.text_variety > 0 and rng.random() < self.text_variety:
                    variant = int(rng.integers(len(self.variants[int(task)][episode_index])))
                    # no extra draw when return_free is 0: the stream is then the one it always was
                    if self.return_free > 0 and rng.random() < self.return_free:
                        variant = -1 - variant  # the same sentence without its returns
                for _ in range(min(self.segments_per_trajectory, count - produced)):
                    yield self.segment(int(task), rng, episode_index, variant)
                    produced += 1
                if produced == count:
                    break

    def segment(self, task: int, rng: np.random.Generator, episode_index: int | None = None,
                variant: int | None = None) -> dict:
        """One segment; ``variant`` None reads the templated description, v >= 0 grammar sentence v,
        and -1 - v that sentence without its return clauses."""
        if episode_index is None:
            episode_index = int(rng.integers(len(self.episodes[task])))
        episode = self.episodes[task][episode_index]
        # no extra draw when start_share is 0: the stream is then the one it always was
        opens = self.start_share > 0 and rng.random() < self.start_share
        start = 0 if opens else int(rng.integers(episode.length))
        end = min(start + self.k, episode.length)
        n, pad = end - start, self.k - (end - start)
        obs_dim, act_dim = episode.observations.shape[1], episode.actions.shape[1]
        states = normalise_states(episode.observations[start:end], self.state_mean, self.state_std)
        actions = np.clip(episode.actions[start:end], -ACTION_LIMIT, ACTION_LIMIT)
        return {
            # left padding, as in the Decision Transformer: the newest step is always last
            "states": torch.from_numpy(np.concatenate([np.zeros((pad, obs_dim), np.float32), states])),
            "actions": torch.from_numpy(np.concatenate([np.zeros((pad, act_dim), np.float32), actions])),
            "returns_to_go": torch.from_numpy(
                np.concatenate([np.zeros(pad, np.float32), self._rtg[task][episode_index][start:end] / self.rtg_scale])[:, None]
            ),
            "timesteps": torch.from_numpy(np.concatenate([np.zeros(pad, np.int64), np.arange(start, end)])),
            "mask": torch.from_numpy(np.concatenate([np.zeros(pad, bool), np.ones(n, bool)])),
            "task": task,
            "quality": self.quality_index,
            "episode_return": float(episode.episode_return),
            "description": (episode.meta["description"] if variant is None else self.variants[task][episode_index][variant]
                            if variant >= 0 else self.return_free_variants[task][episode_index][-1 - variant]),
            # what identifies the trajectory for TBC's positives, whichever sentence the sample reads
            "trajectory_description": episode.meta["description"],
            # a hard negative for TBM: the same task's description of a trajectory of another return
            "same_task_negative": self._other_return_description(task, episode_index, rng),
        }

    def _other_return_description(self, task: int, episode_index: int, rng: np.random.Generator) -> str:
        """TBM's same-task hard negative: a description of ``task`` quoting a visibly different return.

        "Visibly": at least ``negative_gap`` (return units) from this trajectory's return, so that a
        20-step window, whose returns-to-go reveal the return only roughly, can tell them apart
        (512.3 against 498.1 it cannot). A real trajectory of the task that far away when there is
        one (mixed data), drawn at random; otherwise (a single episode, or medium / expert data
        whose returns are close together) this trajectory's own description with its return moved
        at least ``negative_gap`` up or down, at random, to a multiple of ``negative_gap / 2``: a
        small set of texts per task that the frozen text encoder caches up front
        (:meth:`negative_descriptions`). Never the trajectory's own description.
        """
        own = float(self.episodes[task][episode_index].episode_return)
        low, high, far = self._far_returns(task, own)
        if far:
            order = self._sorted_returns[task][1]
            j = int(rng.integers(far))
            other = int(order[j] if j < low else order[high + j - low])
            return self.episodes[task][other].meta["description"]
        return with_trajectory_return(self.episodes[task][episode_index].meta["description"],
                                      self._moved_return(own, bool(rng.integers(2))))

    def _far_returns(self, task: int, own: float) -> tuple[int, int, int]:
        """Sorted episodes [:low] and [high:] of ``task`` are ``negative_gap`` or more from ``own``; and their count."""
        returns = self._sorted_returns[task][0]
        low = int(np.searchsorted(returns, own - self.negative_gap, side="right"))
        high = int(np.searchsorted(returns, own + self.negative_gap, side="left"))
        return low, high, low + len(returns) - high

    def _moved_return(self, value: float, up: bool) -> float:
        step = self.negative_gap / 2
        return (np.ceil((value + self.negative_gap) / step) if up else np.floor((value - self.negative_gap) / step)) * step

    def negative_descriptions(self) -> list[str]:
        """Every moved-return negative :meth:`_other_return_description` can produce."""
        out = set()
        for task, episodes in self.episodes.items():
            for e in episodes:
                if self._far_returns(task, float(e.episode_return))[2]:
                    continue  # it gets a real trajectory's description
                for up in (False, True):
                    out.add(with_trajectory_return(e.meta["description"], self._moved_return(float(e.episode_return), up)))
        return sorted(out)


class OfflineDataModule(L.LightningDataModule):
    """Shared base; subclasses fix ``benchmark``."""

    benchmark: ClassVar[str]

    def __init__(
        self,
        quality: str = "medium",
        context_length: int = 20,
        batch_size: int = 16,
        batch_size_per_task: int | None = None,
        segments_per_trajectory: int = 1,
        negative_gap: float | None = None,
        steps_per_epoch: int = 1000,
        num_workers: int = 0,
        seed: int = 0,
        data_root: str | None = None,
        collect_missing: bool = True,
        val_tasks: list[int] | None = None,
        goal_words: str = "paper",
        text_variety: float = 0.0,
        text_variants: int = 4,
        text_grammar: str = "v1",
        return_free: float = 0.0,
        start_share: float = 0.0,
    ):
        """
        Args:
            quality: dataset quality, one of expert, medium, mixed.
            context_length: steps per segment (the paper's K = 20).
            batch_size: segments per batch, cycling through the training tasks.
            batch_size_per_task: if set, every batch holds this many segments of every training task
                (batch_size is then ignored): the Prompt-DT reference code's batching, 16 per task.
            segments_per_trajectory: consecutive samples cut from one trajectory. Its description is
                then shared, so the text layers run once for several segments (a 2-core speed-up);
                TBC counts a description's own segments as positives, so no false negatives arise.
            negative_gap: how far (in return) TBM's same-task negative description is from the
                trajectory's own return (default: 0.2 x the family's return-to-go scale, 100 on
                MuJoCo, 200 on Meta-World), so that a 20-step window can tell them apart.
            steps_per_epoch: batches per epoch; each epoch draws new random segments.
            num_workers: DataLoader workers (0 on 2 cores: sampling is cheap).
            seed: seed of the segment stream.
            data_root: dataset root; default ``$TGDT_DATA``, ``$MINARI_DATASETS_PATH`` or ``~/.cache/tgdt/datasets``.
            collect_missing: ``prepare_data`` creates missing datasets from the zoo.
            val_tasks: training tasks to hold out: the model trains on the other training tasks and
                the validation loop evaluates these zero-shot (descriptions inferred from the rest).
                For choosing hyperparameters without ever reading a test task's return.
            goal_words: how descriptions say the goal: "paper" (0.1 m/s, 5 degrees, as the paper) or
                "fine" (0.01 m/s, 1 degree: no two tasks share an intent). Test descriptions follow.
            text_variety: the share of trajectory draws whose segments read a sentence of the
                phrasing grammar (:mod:`tgdt.tasks.phrasing`) instead of the paper's template
                (0: the template only, the paper's setting).
            text_variants: grammar sentences per trajectory (drawn once, seeded, and cached by the
                frozen text encoder with the templated descriptions).
            text_grammar: which phrasing grammar writes them (:data:`tgdt.tasks.phrasing.GRAMMARS`):
                "v1", the first (a few sentence frames and number formats), or "v2", a broader one
                (requests, questions and terse notes; number words, fractions, km/h and mph, hedges).
            return_free: the share of text-variety draws that read their grammar sentence without its
                return clauses (the same draw, the clauses dropped); needs ``text_variety > 0``. Not
                in the paper. The grammar alone quotes a return in 85% of its sentences, and with
                text variety a model finds the task from the figures (each training task quotes its
                own typical return), not from the goal words (``scripts/text_shortcut.py``): people
                rarely quote one. The returns-to-go still carry the target. 0: the grammar's own mix.
            start_share: the share of segments whose window opens at the episode's first step (the
                rest start anywhere, uniformly, as in the Decision Transformer). In an episode's
                first steps the description is all the agent has to go on: the history does not
                show yet which way it is going. Uniform windows put ~1/200 of their first positions
                there. 0 (the reference's sampling) is every config's: 0.2 lost on Ant-dir's
                val_tasks split (conf/README.md).
        """
        super().__init__()
        _check_data_options(locals())  # every bad value in one line, before any data is read or collected
        self.save_hyperparameters()
        self.suite = load_suite(self.benchmark).with_goal_words(goal_words)
        if val_tasks is not None:
            self.suite = self.suite.validation_split(val_tasks)
        self.root = Path(data_root) if data_root else None
        self.rtg_scale = RTG_SCALE[self.suite.family]
        if batch_size_per_task is not None:
            self.hparams.batch_size = batch_size_per_task * len(self.suite.train_tasks)
        self.state_mean: np.ndarray | None = None
        self.state_std: np.ndarray | None = None
        self.train_episodes: dict[int, list[Episode]] = {}
        # how often each task of train_episodes is drawn (None: task-balanced); set by few-shot rehearsal
        self.task_weights: dict[int, float] | None = None
        self.train_stats: dict[int, dict] | None = None
        self.data_returns: dict[int, dict] | None = None

    # ---- data -----------------------------------------------------------------------------
    @property
    def context_length(self) -> int:
        return self.hparams.context_length

    @property
    def state_dim(self) -> int:
        return FAMILY_DIMS[self.suite.family][0]

    @property
    def act_dim(self) -> int:
        return FAMILY_DIMS[self.suite.family][1]

    def _fitting(self) -> bool:
        """Only fitting reads the datasets; validate / test run on a checkpoint's evaluation context."""
        trainer = getattr(self, "trainer", None)  # LightningDataModule.trainer (there is no _trainer)
        return trainer is None or trainer.state.fn in (None, "fit")

    def prepare_data(self) -> None:
        if self.hparams.collect_missing and self._fitting():
            from tgdt.data.collect import collect

            collect(self.benchmark, self.hparams.quality, root=self.root, progress=True)

    def setup(self, stage: str | None = None) -> None:
        if self.train_episodes or stage not in (None, "fit"):
            return
        self.train_episodes = {t: self._load(t, self.hparams.quality).episodes for t in self.suite.train_tasks}
        if self.state_mean is None:  # a restored state_dict keeps the statistics it was trained with
            observations = np.concatenate([e.observations for eps in self.train_episodes.values() for e in eps])
            self.state_mean, self.state_std = state_statistics(observations)
        if self.train_stats is None:
            self.train_stats = self._training_task_stats()
        if self.data_returns is None:
            self.data_returns = {t: return_statistics([e.episode_return for e in eps]) for t, eps in self.train_episodes.items()}
        if self.suite.goal_words != "paper":
            self._redescribe()

    def _redescribe(self) -> None:
        """Training descriptions with the goal in the suite's ``goal_words`` (the datasets store the paper's).

        The statistics are those the collection quoted: each task's expert data (tested to give the
        stored texts back with the paper's words).
        """
        from tgdt.tasks import TaskStats, describe_trajectory

        for task, episodes in self.train_episodes.items():
            stats = TaskStats(**self.train_stats[task])
            for e in episodes:
                e.meta["description"] = describe_trajectory(self.suite, task, stats, e.episode_return).text

    def _training_task_stats(self) -> dict[int, dict]:
        """Each training task's statistics, from its expert data: what test descriptions are inferred from."""
        from tgdt.tasks import TaskStats

        stats = {}
        for t in self.suite.train_tasks:
            data = self.train_episodes[t] if self.hparams.quality == "expert" else self._load(t, "expert").episodes
            s = TaskStats.from_episodes([e.episode_return for e in data], [e.length for e in data])
            stats[t] = {"episode_length": s.episode_length, "expected_return": s.expected_return}
        return stats

    def evaluation_context(self) -> dict | None:
        """What a model needs to act on test tasks without this data: see TGDTModule's checkpoints."""
        if self.state_mean is None or self.train_stats is None:
            return None
        return {
            "benchmark": self.benchmark,
            "state_mean": [float(x) for x in self.state_mean],
            "state_std": [float(x) for x in self.state_std],
            "rtg_scale": self.rtg_scale,
            "train_stats": {int(t): dict(s) for t, s in self.train_stats.items()},
            # each training task's returns in the data trained on: what model.zero_shot_target may ask for
            "data_returns": {int(t): dict(s) for t, s in (self.data_returns or {}).items()} or None,
            # held-out training tasks that stand in for the test tasks (None: the real test tasks)
            "val_tasks": list(self.suite.test_tasks) if self.hparams.val_tasks is not None else None,
            "goal_words": self.suite.goal_words,
            "quality": self.hparams.quality,  # the data it trained on (adaptation reads the same by default)
            "statistics_from": f"{self.benchmark} training tasks' {self.hparams.quality} data (states) and expert "
                               f"data (task statistics); tasks {list(self.suite.train_tasks)}",
        }

    def _load(self, task: int, quality: str):
        from tgdt import zoo

        return load_task_dataset(self.suite.family, quality, task, zoo.registry_version(self.suite.family), root=self.root)

    def train_dataloader(self) -> DataLoader:
        return DataLoader(self._stream(), batch_size=self.hparams.batch_size, num_workers=self.hparams.num_workers)

    def _stream(self) -> SegmentStream:
        variety, free = self.hparams.get("text_variety", 0.0), self.hparams.get("return_free", 0.0)
        return SegmentStream(self.train_episodes, self.hparams.context_length, self.state_mean, self.state_std,
                             self.rtg_scale, self.hparams.quality, self.hparams.seed,
                             samples=self.hparams.steps_per_epoch * self.hparams.batch_size,
                             segments_per_trajectory=self.hparams.segments_per_trajectory,
                             negative_gap=self.hparams.negative_gap,
                             variants=self.text_variants() if variety > 0 else None, text_variety=variety,
                             start_share=self.hparams.get("start_share", 0.0),
                             task_weights=self.task_weights,
                             return_free_variants=self.text_variants(returns=False) if free > 0 else None, return_free=free)

    def text_variants(self, returns: bool = True) -> dict[int, list[list[str]]]:
        """Each training trajectory's grammar sentences: ``text_variants`` of them, seeded by (seed, task, index).

        ``returns`` False: the same draws without their return clauses (``return_free``).
        """
        name = "_variants" if returns else "_variants_return_free"
        cached = getattr(self, name, None)
        if cached is None or cached[0] is not self.train_episodes:  # (re)drawn for these episodes
            from tgdt.tasks import TaskStats
            from tgdt.tasks.phrasing import varied_description

            n, grammar = self.hparams.get("text_variants", 4), self.hparams.get("text_grammar", "v1")
            setattr(self, name, (self.train_episodes, {
                task: [[varied_description(self.suite, task, TaskStats(**self.train_stats[task]), e.episode_return,
                                           np.random.default_rng([self.hparams.seed, task, i, v]), grammar=grammar,
                                           returns=returns)
                        for v in range(n)]
                       for i, e in enumerate(episodes)]
                for task, episodes in self.train_episodes.items()
            }))
        return getattr(self, name)[1]

    def descriptions(self, negatives: bool = True) -> list[str]:
        """Every distinct text training reads: the descriptions, and TBM's moved-return negatives.

        A frozen text encoder caches them up front, once, instead of a few per step. ``negatives``
        False: the descriptions only (for a model without TBM, e.g. language BC).
        """
        own = {e.meta["description"] for eps in self.train_episodes.values() for e in eps}
        if self.hparams.get("text_variety", 0.0) > 0:
            own |= {x for per_task in self.text_variants().values() for per_episode in per_task for x in per_episode}
        if self.hparams.get("return_free", 0.0) > 0:
            own |= {x for per_task in self.text_variants(returns=False).values() for per_episode in per_task for x in per_episode}
        return sorted(own | set(self._stream().negative_descriptions())) if negatives else sorted(own)

    def val_dataloader(self) -> DataLoader:
        """One batch: the test tasks, all evaluated at once by the module's zero-shot rollout."""
        return DataLoader([list(self.suite.test_tasks)], batch_size=None)

    def test_dataloader(self) -> DataLoader:
        return self.val_dataloader()

    def few_shot_episodes(self, task: int, episodes: int, quality: str | None = None) -> list[Episode]:
        """The explicit, only way to test-task data: ``episodes`` episodes of a test task.

        Evenly spaced over the dataset, so a mixed dataset gives every behaviour its share. Their
        descriptions are rewritten to quote statistics inferred from the training tasks' expert
        data, as the test task's own description does: the stored ones quote the test task's own
        expert data, which a few-shot learner would not have.
        """
        from tgdt.tasks import TaskStats, describe_trajectory, infer_task_stats

        if task not in self.suite.test_tasks:
            raise ValueError(f"task {task} is not a test task of {self.benchmark}; test tasks: {list(self.suite.test_tasks)}")
        data = self._load(task, quality or self.hparams.quality).episodes
        picked = [data[i] for i in np.unique(np.linspace(0, len(data) - 1, num=min(episodes, len(data))).round().astype(int))]
        if self.train_stats is not None:  # the same expert statistics, already at hand (or a checkpoint's)
            train_stats = {int(t): TaskStats(**s) for t, s in self.train_stats.items()}
        else:
            train_stats = {}
            for t in self.suite.train_tasks:
                expert = self._load(t, "expert")
                train_stats[t] = TaskStats.from_episodes(expert.returns.tolist(), expert.lengths.tolist())
        stats = infer_task_stats(self.suite, task, train_stats)
        for e in picked:
            e.meta["description"] = describe_trajectory(self.suite, task, stats, e.episode_return).text
        return picked

    def demonstrations(self, task: int, quality: str = "expert") -> list[Episode]:
        """The episodes of a *training* task at ``quality`` (Prompt-DT's prompts); test tasks: few_shot_episodes."""
        if task not in self.suite.train_tasks:
            raise ValueError(f"task {task} is not a training task of {self.benchmark}; training tasks: {list(self.suite.train_tasks)}")
        return self._load(task, quality).episodes

    # ---- what a checkpoint keeps ------------------------------------------------------------
    def state_dict(self) -> dict:
        """The evaluation context (so a Lightning checkpoint restores the statistics it trained with)."""
        return self.evaluation_context() or {}

    def load_state_dict(self, state: dict) -> None:
        if state:
            self.state_mean = np.asarray(state["state_mean"], dtype=np.float32)
            self.state_std = np.asarray(state["state_std"], dtype=np.float32)
            self.rtg_scale = state["rtg_scale"]
            self.train_stats = {int(t): dict(v) for t, v in state["train_stats"].items()}
            if state.get("data_returns"):
                self.data_returns = {int(t): dict(v) for t, v in state["data_returns"].items()}


class CheetahDirDataModule(OfflineDataModule):
    benchmark = "cheetah_dir"


class CheetahVelDataModule(OfflineDataModule):
    benchmark = "cheetah_vel"


class AntDirDataModule(OfflineDataModule):
    benchmark = "ant_dir"


class ML10DataModule(OfflineDataModule):
    benchmark = "ml10"


class ML45DataModule(OfflineDataModule):
    benchmark = "ml45"


DATAMODULES = {m.benchmark: m for m in (CheetahDirDataModule, CheetahVelDataModule, AntDirDataModule, ML10DataModule, ML45DataModule)}


def datamodule_from_context(context: dict, quality: str | None = None, setup: bool = True, **options) -> OfflineDataModule:
    """The data module of a trained model's benchmark, with the statistics its evaluation context holds.

    ``quality`` defaults to what the model was trained on; ``options`` are the data module's (e.g.
    ``batch_size``, ``seed``, ``data_root``). ``setup``: read the training episodes now. Nothing is collected.
    """
    data = DATAMODULES[context["benchmark"]](
        quality=quality or context.get("quality", "medium"), val_tasks=context.get("val_tasks"),
        goal_words=context.get("goal_words", "paper"), collect_missing=False, **options)
    data.load_state_dict(context)  # the trained statistics: setup then only reads the episodes
    if setup:
        data.setup("fit")
    return data


def with_data_returns(context: dict, data_root=None) -> dict:
    """``context`` with its training data's returns, read from the datasets when it lacks them.

    For checkpoints saved before evaluation contexts kept them (``zero_shot_target`` needs them):
    the same numbers a fit of today computes, from the same training tasks' data.
    """
    if context.get("data_returns"):
        return context
    quality = context.get("quality", "medium")
    data = datamodule_from_context(context, quality, data_root=data_root)
    return {**context, "quality": quality, "data_returns": data.evaluation_context()["data_returns"]}


def return_statistics(returns) -> dict[str, float]:
    """A task's episode returns summarised: mean, 75th and 90th percentiles, max (``zero_shot_target``'s choices)."""
    r = np.asarray(returns, dtype=np.float64)
    return {"mean": float(r.mean()), "q75": float(np.quantile(r, 0.75)), "q90": float(np.quantile(r, 0.9)),
            "max": float(r.max())}


def _check_data_options(options: dict) -> None:
    """Refuse a bad :class:`OfflineDataModule` option in one line that names its value and what is allowed."""
    import numbers

    from tgdt.data.store import data_root
    from tgdt.utils.io import check_folder

    def integer(x) -> bool:
        return isinstance(x, numbers.Integral) and not isinstance(x, bool)

    if options["quality"] not in QUALITIES:
        raise ValueError(f"unknown quality {options['quality']!r}; qualities: {', '.join(QUALITIES)}")
    for name in ("context_length", "batch_size", "batch_size_per_task", "segments_per_trajectory", "steps_per_epoch"):
        value = options[name]
        if not (value is None and name == "batch_size_per_task") and not (integer(value) and value > 0):
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    for name in ("num_workers", "seed"):
        if not (integer(options[name]) and options[name] >= 0):
            raise ValueError(f"{name} must be an integer >= 0, got {options[name]!r}")
    gap = options["negative_gap"]
    if gap is not None and not (isinstance(gap, numbers.Real) and not isinstance(gap, bool) and 0 < gap < float("inf")):
        raise ValueError(f"negative_gap must be a positive number of return (or null: 0.2 x the return scale), got {gap!r}")
    val = options["val_tasks"]
    if val is not None and not (isinstance(val, (list, tuple)) and val and all(integer(t) for t in val)):
        raise ValueError(f"val_tasks must be null or a non-empty list of training task ids, got {val!r}")
    variety = options.get("text_variety", 0.0)
    if not (isinstance(variety, numbers.Real) and not isinstance(variety, bool) and 0 <= variety <= 1):
        raise ValueError(f"text_variety must be a share in [0, 1] (0: the paper's template only), got {variety!r}")
    free = options.get("return_free", 0.0)
    if not (isinstance(free, numbers.Real) and not isinstance(free, bool) and 0 <= free <= 1):
        raise ValueError(f"return_free must be a share in [0, 1] (0: the grammar's own mix), got {free!r}")
    if free > 0 and not variety > 0:
        raise ValueError(f"return_free {free!r} needs text_variety > 0: it drops the return clauses of grammar sentences")
    share = options.get("start_share", 0.0)
    if not (isinstance(share, numbers.Real) and not isinstance(share, bool) and 0 <= share <= 1):
        raise ValueError(f"start_share must be a share in [0, 1] (0: windows start anywhere, as the reference), got {share!r}")
    n = options.get("text_variants", 4)
    if not (integer(n) and n > 0):
        raise ValueError(f"text_variants must be a positive integer, got {n!r}")
    from tgdt.tasks.phrasing import GRAMMARS

    grammar = options.get("text_grammar", "v1")
    if grammar not in GRAMMARS:
        raise ValueError(f"text_grammar must be one of {', '.join(GRAMMARS)}, got {grammar!r}")
    if not isinstance(options["collect_missing"], bool):
        raise ValueError(f"collect_missing must be true or false, got {options['collect_missing']!r}")
    if options["data_root"]:
        check_folder(options["data_root"], f"data_root {options['data_root']}", "give the folder of the datasets")
    else:
        data_root()  # $TGDT_DATA / $MINARI_DATASETS_PATH naming a file: refused now, not at the first read

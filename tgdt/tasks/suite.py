"""Benchmark task suites: the tasks of one benchmark, their parameters and the train/test split.

A suite is data, one YAML file per benchmark in ``tgdt/tasks/suites/``; this module loads and
checks it. Every other part of tgdt (environments, descriptions, datasets, evaluation) asks the
suite which tasks exist, so a task table lives in exactly one place.

    >>> suite = load_suite("cheetah_vel")
    >>> suite.test_tasks
    (2, 7, 15, 23, 26)
    >>> suite.parameters[2]
    0.225
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from importlib import resources
from typing import Any, Literal, Mapping

from omegaconf import OmegaConf

Family = Literal["cheetah_dir", "cheetah_vel", "ant_dir", "metaworld"]
FAMILIES: tuple[str, ...] = ("cheetah_dir", "cheetah_vel", "ant_dir", "metaworld")
GOAL_WORDS: tuple[str, ...] = ("paper", "fine")  # see TaskSuite.goal_words

_SUITE_DIR = resources.files("tgdt.tasks") / "suites"
_METAWORLD_ALL = "metaworld_mt50"  # suite value: the parameters are MT50's task names
_METAWORLD_SPLIT_PREFIX = "metaworld_"  # suite value: a split taken from metaworld.env_dict


@dataclass(frozen=True)
class SuiteText:
    """The family-level pieces of a task description (see :mod:`tgdt.tasks.descriptions`)."""

    task_name: str | None  # None: the task's own name (Meta-World)
    intent: str | None  # template with a ``{goal}`` slot; None: per-task intents (Meta-World)
    environment: str


@dataclass(frozen=True)
class TaskSuite:
    """One benchmark: which tasks it has, what each task's goal is, and how they are split."""

    name: str  # benchmark name, e.g. "cheetah_vel"
    family: str  # environment family, one of FAMILIES
    env_id: str  # gymnasium id; ``gymnasium.make(env_id, task=i)`` builds task i
    episode_length: int  # time limit of every episode, in environment steps
    parameter_name: str  # what a task's parameter is: "direction", "goal_velocity", "env_name", ...
    parameter_unit: str  # unit of the parameter ("" where it has none)
    parameters: Mapping[int, Any]  # task id -> parameter (float, or a Meta-World task name)
    train_tasks: tuple[int, ...]
    test_tasks: tuple[int, ...]
    text: SuiteText
    # How the goal reads in a description: "paper" (default) rounds as the paper does, 0.1 m/s and
    # 5 degrees, so neighbouring tasks may share an intent; "fine" says 0.01 m/s and 1 degree, enough
    # to tell every task of the suite apart. Meta-World's goals are task types: no difference.
    goal_words: str = "paper"

    @property
    def task_ids(self) -> tuple[int, ...]:
        return tuple(sorted(self.parameters))

    @property
    def has_goal_vector(self) -> bool:
        """Whether a task's goal is a quantity (:meth:`goal_vector`): not Meta-World's task types."""
        return self.parameter_name in ("goal_velocity", "direction", "goal_angle")

    def goal_vector(self, task: int) -> list[float]:
        """Task ``task``'s goal as numbers: the speed (m/s), the direction (+-1), or the heading as (cos, sin),
        so that 359 and 1 degree lie close. A one-line ``ValueError`` where the goal is a task type (Meta-World)."""
        value = self.parameters[self.check_task(task)]
        if self.parameter_name == "goal_angle":
            return [math.cos(value), math.sin(value)]
        if not self.has_goal_vector:
            raise ValueError(f"{self.name}'s tasks are {self.parameter_name!r} values, not a goal quantity "
                             "(a speed, a direction or a heading)")
        return [float(value)]

    def check_task(self, task: int) -> int:
        """Return ``task`` if this suite has it; else raise a one-line ``ValueError`` naming the choices."""
        if isinstance(task, bool) or not isinstance(task, int) or task not in self.parameters:
            raise ValueError(f"task {task!r} is not in benchmark {self.name!r}; tasks: {_ranges(self.task_ids)}")
        return task

    def split_of(self, task: int) -> str:
        """'train', 'test' or 'train+test' (Cheetah-dir trains and tests on the same two tasks)."""
        self.check_task(task)
        return "+".join(s for s, ids in (("train", self.train_tasks), ("test", self.test_tasks)) if task in ids)

    def with_goal_words(self, goal_words: str) -> TaskSuite:
        """This suite with its descriptions' goals in ``goal_words`` precision ("paper" or "fine")."""
        if goal_words not in GOAL_WORDS:
            raise ValueError(f"goal_words must be one of {', '.join(GOAL_WORDS)}, got {goal_words!r}")
        return dataclasses.replace(self, goal_words=goal_words)

    def validation_split(self, val_tasks) -> TaskSuite:
        """This suite with ``val_tasks`` (training tasks) held out as its test tasks, trained on the rest.

        Hyperparameters are chosen on such a split, never on the real test tasks' returns.
        """
        val = tuple(sorted({self.check_task(int(t)) for t in val_tasks}))
        outside = [t for t in val if t not in self.train_tasks]
        if not val or outside:
            raise ValueError(f"val_tasks must be training tasks of {self.name!r}; got {list(val_tasks)!r}, "
                             f"training tasks: {_ranges(self.train_tasks)}")
        train = tuple(t for t in self.train_tasks if t not in val)
        if not train:
            raise ValueError(f"val_tasks {list(val)} leave no training task of {self.name!r} to train on")
        return dataclasses.replace(self, train_tasks=train, test_tasks=val)

    def make_env(self, task: int, **kwargs: Any):
        """``gymnasium.make`` this suite's environment for ``task`` with the suite's episode length."""
        import gymnasium

        import tgdt.envs  # noqa: F401  (registers the tgdt/ ids)

        kwargs.setdefault("max_episode_steps", self.episode_length)
        return gymnasium.make(self.env_id, task=self.check_task(task), **kwargs)


def available_suites() -> tuple[str, ...]:
    """Names of every benchmark suite shipped with tgdt."""
    return tuple(sorted(p.name.removesuffix(".yaml") for p in _SUITE_DIR.iterdir() if p.name.endswith(".yaml")))


@functools.lru_cache(maxsize=None)
def load_suite(name: str) -> TaskSuite:
    """Load and check the suite of benchmark ``name`` (see :func:`available_suites`)."""
    names = available_suites()
    if name not in names:
        raise ValueError(f"unknown benchmark {name!r}; available: {', '.join(names)}")
    source = _SUITE_DIR / f"{name}.yaml"
    raw = OmegaConf.to_container(OmegaConf.create(source.read_text()), resolve=True)
    try:
        return _build_suite(raw)
    except (KeyError, TypeError, ValueError) as err:
        raise ValueError(f"malformed suite file {name}.yaml: {err}") from err


def _build_suite(raw: dict) -> TaskSuite:
    family = raw["family"]
    if family not in FAMILIES:
        raise ValueError(f"family {family!r} is not one of {', '.join(FAMILIES)}")
    values = raw["parameter"]["values"]
    if values == _METAWORLD_ALL:
        all_params = dict(enumerate(_metaworld_task_names()))
    elif isinstance(values, list) and values:
        all_params = dict(enumerate(values))
    else:
        raise ValueError(f"parameter.values must be a non-empty list or {_METAWORLD_ALL!r}, got {values!r}")

    test = _split(raw["test_tasks"], "test")
    train = _split(raw["train_tasks"], "train") if raw.get("train_tasks") is not None else None
    if train is None:  # omitted: every task that is not a test task
        train = tuple(t for t in all_params if t not in test)
    for split, ids in (("train", train), ("test", test)):
        unknown = [t for t in ids if t not in all_params]
        if unknown or not ids or len(set(ids)) != len(ids):
            raise ValueError(f"{split}_tasks {list(ids)} must be distinct ids in 0..{len(all_params) - 1}")
    if family == "metaworld":  # a Meta-World suite holds only the tasks its split names
        all_params = {t: all_params[t] for t in sorted({*train, *test})}

    text = raw["text"]
    suite = TaskSuite(
        name=raw["name"],
        family=family,
        env_id=raw["env_id"],
        episode_length=int(raw["episode_length"]),
        parameter_name=raw["parameter"]["name"],
        parameter_unit=raw["parameter"].get("unit", ""),
        parameters=all_params,
        train_tasks=tuple(sorted(train)),
        test_tasks=tuple(sorted(test)),
        text=SuiteText(task_name=text.get("task_name"), intent=text.get("intent"), environment=text["environment"]),
    )
    if suite.episode_length <= 0:
        raise ValueError(f"episode_length must be positive, got {suite.episode_length}")
    return suite


def _split(value: Any, which: str) -> tuple[int, ...]:
    """A split is a list of task ids or ``metaworld_<BENCHMARK>`` (Meta-World's own split, by name)."""
    if isinstance(value, str) and value.startswith(_METAWORLD_SPLIT_PREFIX):
        import metaworld.env_dict

        benchmark = getattr(metaworld.env_dict, value.removeprefix(_METAWORLD_SPLIT_PREFIX))
        order = _metaworld_task_names()
        return tuple(sorted(order.index(n) for n in benchmark[which]))
    if not isinstance(value, list) or not all(isinstance(t, int) for t in value):
        raise ValueError(f"{which}_tasks must be a list of task ids, got {value!r}")
    return tuple(value)


@functools.lru_cache(maxsize=1)
def _metaworld_task_names() -> tuple[str, ...]:
    """MT50's task names in the library's own order: Meta-World task ids index this."""
    import metaworld.env_dict

    return tuple(metaworld.env_dict.ALL_V3_ENVIRONMENTS)


def _ranges(ids: tuple[int, ...]) -> str:
    """'0-39' for a contiguous run, else the ids themselves, so error messages stay one line."""
    if ids == tuple(range(ids[0], ids[-1] + 1)):
        return f"{ids[0]}-{ids[-1]}"
    return ", ".join(map(str, ids))

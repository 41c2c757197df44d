"""Templated natural-language task descriptions, the only task information TG-DT gets.

Every description fills one template (the paper's)::

    This is the [task_name] task, which targets [task_intent]. Its corresponding environment is
    [environment_description]. Good demonstrations typically have an episode length of
    [episode_length], and yield an expected return of [expected_return]. This demonstration yields
    a return of [return].

* A **training description** belongs to one trajectory: the task's statistics (typical episode
  length, expected return over the task's training data) and the trajectory's own return.
* A **test description** belongs to a held-out task, which has no data. Its statistics are
  inferred from *training tasks only*: :func:`describe_test_task` receives nothing but a mapping of
  training-task statistics and refuses one that holds a task outside the training split. Its
  ``return`` slot is the inferred expected return: the return we ask the agent to reach.

The intent carries the goal the way a person would say it ("around 2.3 m/s", "around 135
degrees"), never the exact hidden parameter. Descriptions are deterministic: the same inputs
give the same text. Anything that takes a description also takes free-form text (:func:`as_text`).
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass
from decimal import ROUND_HALF_UP, Decimal
from importlib import resources
from pathlib import Path
from typing import Mapping, Sequence

from omegaconf import OmegaConf

from tgdt.tasks.suite import TaskSuite

TEMPLATE = (
    "This is the {task_name} task, which targets {task_intent}. Its corresponding environment is "
    "{environment_description}. Good demonstrations typically have an episode length of {episode_length}, "
    "and yield an expected return of {expected_return}. This demonstration yields a return of {trajectory_return}."
)

# How many training tasks a test task's statistics are interpolated from (the nearest ones by
# task parameter). Two brackets a test velocity or angle between its neighbours.
NEAREST_TRAINING_TASKS = 2


@dataclass(frozen=True)
class TaskStats:
    """What good demonstrations of a task look like: the statistics a description quotes."""

    episode_length: float  # mean episode length, in steps
    expected_return: float  # mean episode return

    @classmethod
    def from_episodes(cls, returns: Sequence[float], lengths: Sequence[int]) -> TaskStats:
        if len(returns) == 0 or len(returns) != len(lengths):
            raise ValueError(f"need as many returns as lengths, at least one; got {len(returns)} and {len(lengths)}")
        return cls(episode_length=float(sum(lengths)) / len(lengths), expected_return=float(sum(returns)) / len(returns))


@dataclass(frozen=True)
class TaskDescription:
    """The filled template's fields; ``text`` is what the text encoder reads."""

    task_name: str
    task_intent: str
    environment_description: str
    episode_length: int
    expected_return: float
    trajectory_return: float

    @property
    def text(self) -> str:
        return TEMPLATE.format(
            task_name=self.task_name,
            task_intent=self.task_intent,
            environment_description=self.environment_description,
            episode_length=self.episode_length,
            expected_return=_format_return(self.expected_return),
            trajectory_return=_format_return(self.trajectory_return),
        )

    def __str__(self) -> str:
        return self.text


def as_text(description: str | TaskDescription) -> str:
    """The text of a templated description, or free-form text as it is (stripped, non-empty)."""
    if isinstance(description, TaskDescription):
        return description.text
    if not isinstance(description, str) or not description.strip():
        raise ValueError(f"a description must be non-empty text or a TaskDescription, got {description!r}")
    return description.strip()


def task_intent(suite: TaskSuite, task: int) -> str:
    """What ``task`` asks for, with its goal in words."""
    param = suite.parameters[suite.check_task(task)]
    if suite.family == "metaworld":
        return _metaworld_intents()[param]
    return suite.text.intent.format(goal=_GOAL_IN_WORDS[suite.family](param, suite.goal_words == "fine"))


def task_name(suite: TaskSuite, task: int) -> str:
    if suite.text.task_name is not None:
        return suite.text.task_name
    return str(suite.parameters[suite.check_task(task)]).removesuffix("-v3")  # Meta-World: "drawer-open"


def describe_trajectory(suite: TaskSuite, task: int, stats: TaskStats, trajectory_return: float) -> TaskDescription:
    """The description of one training trajectory of ``task`` that earned ``trajectory_return``."""
    return _describe(suite, task, stats, trajectory_return)


def describe_test_task(suite: TaskSuite, task: int, train_stats: Mapping[int, TaskStats]) -> TaskDescription:
    """The description of held-out ``task``, built from training-task statistics alone."""
    if task not in suite.test_tasks:
        raise ValueError(f"task {task!r} is not a test task of {suite.name!r}; test tasks: {list(suite.test_tasks)}")
    stats = infer_task_stats(suite, task, train_stats)
    return _describe(suite, task, stats, stats.expected_return)


def infer_task_stats(suite: TaskSuite, task: int, train_stats: Mapping[int, TaskStats]) -> TaskStats:
    """Estimate a task's statistics from the training tasks nearest to it in task parameter.

    Inverse-distance weighting over the ``NEAREST_TRAINING_TASKS`` nearest training tasks (a task
    at distance 0, e.g. Cheetah-dir whose test tasks are its training tasks, takes its own
    statistics). Meta-World task parameters are names with no distance: the mean over all
    training tasks is used.
    """
    suite.check_task(task)
    check_training_only(suite, train_stats)
    if not train_stats:
        raise ValueError(f"no training-task statistics given for {suite.name!r}")
    distance = _DISTANCE.get(suite.family)
    if distance is None:
        weights = {t: 1.0 for t in train_stats}
    else:
        target = suite.parameters[task]
        by_distance = sorted(train_stats, key=lambda t: (distance(suite.parameters[t], target), t))
        nearest = by_distance[:NEAREST_TRAINING_TASKS]
        exact = [t for t in nearest if distance(suite.parameters[t], target) == 0]
        weights = {exact[0]: 1.0} if exact else {t: 1.0 / distance(suite.parameters[t], target) for t in nearest}
    total = sum(weights.values())
    return TaskStats(
        episode_length=sum(w * train_stats[t].episode_length for t, w in weights.items()) / total,
        expected_return=sum(w * train_stats[t].expected_return for t, w in weights.items()) / total,
    )


def check_training_only(suite: TaskSuite, train_stats: Mapping[int, TaskStats]) -> None:
    """Refuse statistics of any task outside the training split: test data must not leak into text."""
    leaked = sorted(t for t in train_stats if t not in suite.train_tasks)
    if leaked:
        raise ValueError(
            f"statistics given for task(s) {leaked} of {suite.name!r}, which are not training tasks "
            f"({list(suite.train_tasks)}): test descriptions may only use training-task statistics"
        )


def load_task_stats(path: str | Path, suite: TaskSuite) -> dict[int, TaskStats]:
    """Read training-task statistics from JSON ``{"benchmark": ..., "tasks": {"<id>": {...}}}``."""
    try:
        data = json.loads(Path(path).read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{path}: not a JSON file ({err})") from err
    if not isinstance(data, dict) or data.get("benchmark") != suite.name:
        found = data.get("benchmark") if isinstance(data, dict) else None
        raise ValueError(f"{path}: statistics are for benchmark {found!r}, not {suite.name!r}")
    try:
        stats = {
            suite.check_task(int(t)): TaskStats(float(s["episode_length"]), float(s["expected_return"]))
            for t, s in data["tasks"].items()
        }
    except (KeyError, TypeError, AttributeError) as err:
        raise ValueError(
            f"{path}: expected {{'tasks': {{'<task id>': {{'episode_length': ..., 'expected_return': ...}}}}}}, "
            f"missing or malformed {err}"
        ) from err
    check_training_only(suite, stats)
    return stats


def _describe(suite: TaskSuite, task: int, stats: TaskStats, trajectory_return: float) -> TaskDescription:
    return TaskDescription(
        task_name=task_name(suite, task),
        task_intent=task_intent(suite, task),
        environment_description=suite.text.environment,
        episode_length=int(_round_half_up(stats.episode_length, 0)),
        expected_return=stats.expected_return,
        trajectory_return=float(trajectory_return),
    )


def _round_half_up(x: float, places: int) -> Decimal:
    """Round as a person does (2.25 -> 2.3), not as binary floats do (round(2.25, 1) == 2.2)."""
    return Decimal(repr(float(x))).quantize(Decimal(1).scaleb(-places), rounding=ROUND_HALF_UP)


_TRAJECTORY_RETURN = "This demonstration yields a return of "


def with_trajectory_return(text: str, trajectory_return: float) -> str:
    """A templated training description with its last slot (the trajectory's return) set to another value."""
    head, found, tail = text.rpartition(_TRAJECTORY_RETURN)
    if not found or not tail.endswith("."):
        raise ValueError(f"not a templated training description (no {_TRAJECTORY_RETURN.strip()!r} clause): {text[:80]!r}")
    return f"{head}{_TRAJECTORY_RETURN}{_format_return(trajectory_return)}."


def _format_return(x: float) -> str:
    return str(_round_half_up(x, 1))


def _direction_in_words(direction: float, fine: bool = False) -> str:
    return "forward" if direction > 0 else "backward"


def _velocity_in_words(velocity: float, fine: bool = False) -> str:
    return str(_round_half_up(velocity, 2 if fine else 1))  # 2.325 m/s -> "2.3" (fine: "2.33")


def _angle_in_words(angle: float, fine: bool = False) -> str:
    step = 1 if fine else 5  # nearest 5 degrees (fine: nearest degree)
    degrees = int(_round_half_up(math.degrees(angle) / step, 0)) * step % 360
    return str(degrees)


_GOAL_IN_WORDS = {"cheetah_dir": _direction_in_words, "cheetah_vel": _velocity_in_words, "ant_dir": _angle_in_words}


def _angular_distance(a: float, b: float) -> float:
    d = abs(a - b) % (2 * math.pi)
    return min(d, 2 * math.pi - d)


_DISTANCE = {
    "cheetah_dir": lambda a, b: abs(a - b),
    "cheetah_vel": lambda a, b: abs(a - b),
    "ant_dir": _angular_distance,
}


@functools.lru_cache(maxsize=1)
def _metaworld_intents() -> dict[str, str]:
    text = (resources.files("tgdt.tasks") / "metaworld_intents.yaml").read_text()
    return OmegaConf.to_container(OmegaConf.create(text))

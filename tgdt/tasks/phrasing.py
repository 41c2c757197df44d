"""Descriptions in a person's words: a grammar of the ways people vary a task description.

TG-DT's paper trains on one template; a model trained on it reads the template's slots, not the
language. This grammar writes the same facts the way people vary them, for training
(``data.text_variety``: the share of training samples that read a grammar sentence instead of the
template). Per description it draws, independently:

* **the goal** in one of several number formats and units: Cheetah-vel "1.8 m/s", "1.80 m/s",
  "1.8 metres per second", "6.5 km/h", "one point eight metres per second"; Ant-dir "135 degrees",
  "135°", "a bearing of 135 degrees", or a compass word ("north-west") where the angle is one;
  Cheetah-dir "forward" / "ahead" / "towards the front" (and their backward twins); Meta-World the
  task's intent as the suite says it, or reworded with another verb frame;
* **the intent frame**: one of several sentences around the goal (``_FRAMES``), with synonyms
  for the action ("run", "move", "travel", "head");
* **the clauses**: the robot (full, short or omitted), the typical episode length (or omitted), and
  the return (this trajectory's, the typical one, both, or omitted: a sentence that quotes none
  leaves the target to :func:`tgdt.retrieval.retrieved_target_returns`), in a random order after the
  intent, or before it.

Everything is drawn from an explicit ``numpy`` generator: the same seed, the same sentence.
Numbers follow the suite's ``goal_words`` rounding (0.1 m/s and 5 degrees as the paper, or 0.01 and
1). The held-out phrasings that free-form evaluation uses (``tests/data/free_form.yaml``) are written
apart from this grammar and never produced by it (tested).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from tgdt.tasks.descriptions import TaskStats, _format_return, _round_half_up, task_intent
from tgdt.tasks.suite import TaskSuite

_ONES = ["zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine"]


def _number_in_words(x: str) -> str:
    """ "1.8" -> "one point eight" (digits after the point read one by one)."""
    whole, _, frac = x.partition(".")
    words = [_ONES[int(d)] for d in whole] if len(whole) == 1 else [whole]
    if frac:
        words += ["point"] + [_ONES[int(d)] for d in frac]
    return " ".join(words)


def _velocity_phrases(v: float, fine: bool) -> list[str]:
    places = 2 if fine else 1
    s = str(_round_half_up(v, places))
    s2 = str(_round_half_up(v, 2))
    kmh = str(_round_half_up(v * 3.6, 1))
    return [f"{s} m/s", f"{s2} m/s", f"{s} metres per second", f"{s} meters per second", f"{kmh} km/h",
            f"{_number_in_words(s)} metres per second", f"{s} m s^-1"]


# 0 degrees is +x (east), 90 is +y (north): the eight compass points, one per 45 degrees
_COMPASS = ["east", "north-east", "north", "north-west", "west", "south-west", "south", "south-east"]


def _angle_phrases(angle: float, fine: bool) -> list[str]:
    step = 1 if fine else 5
    d = int(_round_half_up(math.degrees(angle) / step, 0)) * step % 360
    phrases = [f"{d} degrees", f"{d}°", f"a bearing of {d} degrees", f"an angle of {d} degrees from the x-axis",
               f"{d} degrees counter-clockwise from straight ahead"]
    if d % 45 == 0:
        phrases.append(f"the {_COMPASS[d // 45]}")
    return phrases


def _direction_phrases(direction: float, fine: bool) -> list[str]:
    if direction > 0:
        return ["forward", "forwards", "ahead", "towards the front", "in the positive x direction"]
    return ["backward", "backwards", "in reverse", "towards the back", "in the negative x direction"]


_GOALS: dict[str, Callable[[float, bool], list[str]]] = {
    "cheetah_vel": _velocity_phrases, "ant_dir": _angle_phrases, "cheetah_dir": _direction_phrases,
}
_MOVE = ["run", "move", "travel", "go"]

# the intent sentences per family; {goal} and {move} are filled from the lists above
_FRAMES = {
    "cheetah_vel": ["{Move} forward at {goal}.", "Keep a steady forward speed of {goal}.", "The goal: {move} forward at about {goal}.",
                    "Hold a pace of roughly {goal} going forward.", "Target velocity {goal}, forward.",
                    "{Move} ahead, keeping the speed near {goal}."],
    "cheetah_dir": ["{Move} {goal}.", "The goal is to {move} {goal} as fast as possible.", "Direction: {goal}.",
                    "Keep moving {goal}.", "{Move} {goal}, quickly."],
    "ant_dir": ["Walk in the direction of {goal}.", "{Move} towards {goal}.", "Heading: {goal}.",
                "The goal is to walk at {goal}.", "Keep walking along {goal}."],
    "metaworld": ["The task: {intent}.", "Your job is {intent}.", "Goal: {intent}.", "The robot arm should be {intent}.",
                  "Work on {intent}."],
}
_ROBOT_SHORT = {"cheetah_vel": "a half-cheetah robot", "cheetah_dir": "a half-cheetah robot", "ant_dir": "a four-legged ant robot",
                "metaworld": "a Sawyer robot arm at a table"}
_ROBOT = ["The robot is {robot}.", "You control {robot}.", "This uses {robot}."]
_LENGTH = ["Episodes last about {n} steps.", "An episode is {n} steps long.", "It runs for {n} steps."]
_RETURN = ["This trajectory scored {r}.", "Aim for a return of about {r}.", "The return here is {r}.", "Target return: {r}."]
_TYPICAL = ["Good runs score around {e}.", "The expected return is {e}.", "Typical return: {e}."]


def varied_description(suite: TaskSuite, task: int, stats: TaskStats, trajectory_return: float,
                       rng: np.random.Generator) -> str:
    """One grammar sentence set for a trajectory of ``task`` with return ``trajectory_return``."""

    def pick(options):
        return options[int(rng.integers(len(options)))]

    fine = suite.goal_words == "fine"
    family = suite.family
    if family == "metaworld":
        intent = task_intent(suite, task)
        first = pick(_FRAMES["metaworld"]).format(intent=intent)
    else:
        move = pick(_MOVE)
        first = pick(_FRAMES[family]).format(goal=pick(_GOALS[family](suite.parameters[task], fine)),
                                            move=move, Move=move.capitalize())
    clauses = []
    if rng.random() < 0.6:
        clauses.append(pick(_ROBOT).format(robot=_ROBOT_SHORT[family]))
    if rng.random() < 0.4:
        clauses.append(pick(_LENGTH).format(n=int(_round_half_up(stats.episode_length, 0))))
    which = rng.random()  # the return: this trajectory's (half), the typical one, both, or none
    if which < 0.5 or 0.7 <= which < 0.85:
        clauses.append(pick(_RETURN).format(r=_format_return(trajectory_return)))
    if 0.5 <= which < 0.85:
        clauses.append(pick(_TYPICAL).format(e=_format_return(stats.expected_return)))
    order = rng.permutation(len(clauses))
    clauses = [clauses[i] for i in order]
    if clauses and rng.random() < 0.2:  # the intent last, now and then
        return " ".join(clauses + [first])
    return " ".join([first] + clauses)

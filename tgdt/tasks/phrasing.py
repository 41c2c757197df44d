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
1).

There are two grammars (``GRAMMARS``; ``varied_description(..., grammar=...)``). The above is **v1**,
the default; its sentences stay the same for the same draws, for the runs recorded with it. **v2**
varies what many different people vary, every statement of the goal true of it:

* **the goal**, Cheetah-vel: the speed in m/s (exact digits at 1, 2 or 3 decimals, "1" where the
  goal is close to a whole number, rounded to 0.1, 0.25 or 0.5), cm/s, km/h (x 3.6) and mph
  (x 2.23694) at 2, 1 or 0 decimals; as digits, words ("one point five", "nought point nine seven
  five", "twelve point six") or fractions ("half a metre per second", "three-eighths of a metre per
  second", "two and a quarter miles an hour", "3/8 m/s"; thirds, fifths, eighths and tenths below
  2 m/s); units spelled many ways ("m s⁻¹", "metres a second", "meters per sec", "kph", "kilometres
  an hour", "miles per hour", ...); a range now and then ("between 0.9 and 1 m/s"). A bare number
  is a rounding within 0.05 m/s; anything rounder is hedged, and every hedge is true: symmetric ones
  ("about", "roughly", "~", "≈", "or so") within 0.1 m/s (5% above 2 m/s), "just under" / "nearly" /
  "not quite" only where the goal is below the number (the "just"/"slightly" ones only within half
  that), "just over" / "a bit more than" only where it is above. A quality word goes with a number,
  never alone ("at a brisk 1.8 m/s", "Nice and slow.", "steadily, at ...");
* Ant-dir: degrees anticlockwise from east (whole, one decimal, or rounded to 5 or 10 with a hedge
  that is true; "°", "deg", in words; with the convention said now and then), negative or clockwise
  from east above 180, radians (2 or 1 decimals, "3π/4"), compass points of 8 and 16 winds
  ("north-east", "NNE", "in a north-easterly direction"), "between north and north-east", offsets
  from a cardinal point ("20 degrees north of east", "a little south of west"), compass bearings
  (clockwise from north, ``(90 - angle) mod 360``, always called a bearing or "clockwise from north";
  "N 20° E"), clock-face directions (12 o'clock north), the axes ("the +y direction"), and pairs
  ("north-east (about 50°)"). Each one only where it is within 10 degrees of the goal (3 at
  ``fine``), hedged where it is more than 4 off;
* Cheetah-dir: many ways to say forward ("ahead", "nose first", "in the positive x direction") and
  backward ("in reverse", "the other way", "tail first", "back up"), with or without "as fast as
  possible" in many words ("flat out", "at top speed"); Meta-World: the suite's intent as a gerund
  ("Your job is opening a drawer.") or turned into a command ("Could you open a drawer?");
* **the intent frame**: commands, requests ("Could you ...?", "Please ...", "I'd like ..."), questions,
  statements and terse notes ("forward, ~1 m/s", "dir: NNE"), the robot named in several ways ("the
  half-cheetah", "the robot", "it") or not at all, with synonyms for the motion picked to suit the speed;
* **the clauses** as v1 (robot, episode length, the return: this trajectory's, the typical one, both or
  none, with v1's shares), in varied words and number forms ("minus 95.4", "about -95"), in a random
  order, in notes separated by ";", "," or "|"; a lower-case start now and then.

The held-out phrasings that free-form evaluation uses (``tests/data/free_form.yaml``) are written
apart from this grammar and never produced by it (tested).
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass
from decimal import Decimal
from typing import Callable

import numpy as np

from tgdt.tasks.descriptions import TaskStats, _format_return, _round_half_up, task_intent
from tgdt.tasks.suite import TaskSuite

GRAMMARS: tuple[str, ...] = ("v1", "v2")  # see varied_description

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
                       rng: np.random.Generator, grammar: str = "v1", returns: bool = True) -> str:
    """One grammar sentence set for a trajectory of ``task`` with return ``trajectory_return``.

    ``grammar`` is one of :data:`GRAMMARS`: "v1" (the narrow grammar, unchanged for recorded runs) or
    "v2" (the broad one, :func:`_varied_description_v2`). ``returns`` False: the same draw with its
    return clauses dropped (everything up to the return clauses is drawn as with them; the clause
    order and what follows may differ), for ``data.return_free``.
    """
    if grammar not in GRAMMARS:
        raise ValueError(f"unknown grammar {grammar!r}; grammars: {', '.join(GRAMMARS)}")
    if not isinstance(returns, bool):
        raise ValueError(f"returns must be true or false, got {returns!r}")
    if grammar == "v2":
        return _varied_description_v2(suite, task, stats, trajectory_return, rng, returns)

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
    which = rng.random() if returns else 1.0  # the return: this trajectory's (half), the typical one, both, or none
    if which < 0.5 or 0.7 <= which < 0.85:
        clauses.append(pick(_RETURN).format(r=_format_return(trajectory_return)))
    if 0.5 <= which < 0.85:
        clauses.append(pick(_TYPICAL).format(e=_format_return(stats.expected_return)))
    order = rng.permutation(len(clauses))
    clauses = [clauses[i] for i in order]
    if clauses and rng.random() < 0.2:  # the intent last, now and then
        return " ".join(clauses + [first])
    return " ".join([first] + clauses)


# ------------------------------------------------------------------------------------------------
# Grammar v2: the same facts in the many ways different people write them (see the module docstring).
# Its tables and functions are its own: v1 above draws exactly as it always did.


def _pick(rng: np.random.Generator, options):
    return options[int(rng.integers(len(options)))]


def _weighted(rng: np.random.Generator, options: list[tuple[object, float]]):
    """One of ``options`` ((value, weight) pairs), by weight."""
    total = sum(w for _, w in options)
    x, acc = rng.random() * total, 0.0
    for value, w in options:
        acc += w
        if x < acc:
            return value
    return options[-1][0]


def _tidy(text: str) -> str:
    """Collapse the gaps an empty slot leaves ("run  at" -> "run at", "fast ." -> "fast.")."""
    text = re.sub(r"\s+", " ", text).strip()
    text = re.sub(r" ([,.?;:!)])(?=\s|$)", r"\1", text)
    return re.sub(r",([,.?;:!])", r"\1", text)


def _cap(text: str) -> str:
    return text[:1].upper() + text[1:]


_TEENS = ["ten", "eleven", "twelve", "thirteen", "fourteen", "fifteen", "sixteen", "seventeen", "eighteen", "nineteen"]
_TENS = ["", "", "twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety"]


def _int_words(n: int) -> str:
    """12 -> "twelve", 345 -> "three hundred and forty-five" (0..999)."""
    if n < 10:
        return _ONES[n]
    if n < 20:
        return _TEENS[n - 10]
    if n < 100:
        tens, ones = divmod(n, 10)
        return _TENS[tens] + (f"-{_ONES[ones]}" if ones else "")
    hundreds, rest = divmod(n, 100)
    return f"{_ONES[hundreds]} hundred" + (f" and {_int_words(rest)}" if rest else "")


def _decimal_words(digits: str, rng: np.random.Generator) -> str:
    """ "0.975" -> "zero point nine seven five" / "nought point nine seven five" / "point nine seven five"."""
    whole, _, frac = digits.partition(".")
    if not frac:
        return _int_words(int(whole))
    tail = "point " + " ".join(_ONES[int(d)] for d in frac)
    if int(whole) == 0:
        return _pick(rng, ["zero " + tail, "zero " + tail, "nought " + tail, tail])
    return f"{_int_words(int(whole))} {tail}"


def _strip_zeros(digits: str) -> str:
    return digits.rstrip("0").rstrip(".") if "." in digits else digits


# fractions a person says in words: (numerator, denominator) -> spellings
_FRACTION_WORDS = {
    (1, 2): ["a half"], (1, 4): ["a quarter", "one quarter"], (3, 4): ["three quarters", "three-quarters"],
    (1, 3): ["a third", "one third"], (2, 3): ["two thirds", "two-thirds"],
    (1, 5): ["a fifth", "one fifth"], (2, 5): ["two fifths", "two-fifths"], (3, 5): ["three fifths", "three-fifths"],
    (4, 5): ["four fifths", "four-fifths"], (1, 8): ["an eighth", "one eighth"], (3, 8): ["three eighths", "three-eighths"],
    (5, 8): ["five eighths", "five-eighths"], (7, 8): ["seven eighths", "seven-eighths"],
    (1, 10): ["a tenth", "one tenth"], (3, 10): ["three tenths", "three-tenths"], (7, 10): ["seven tenths", "seven-tenths"],
    (9, 10): ["nine tenths", "nine-tenths"],
}

# hedges: symmetric ones hold for any stated value near the goal; "under" ones only where the goal is
# below the stated value, "over" ones only where it is above (the small ones only when it is close)
_HEDGES = ["about", "about", "roughly", "around", "approximately", "close to", "something like", "more or less", "approx.",
           "~", "≈"]
_HEDGE_SUFFIXES = ["or so", "or thereabouts"]
_UNDER = ["a bit under", "a little under", "a bit less than", "a little less than", "nearly", "almost", "not quite"]
_UNDER_SMALL = ["just under", "just below", "slightly under", "slightly below", "a touch under", "a shade under"]
_OVER = ["a bit over", "a bit more than", "a little over", "a little more than", "somewhat over"]
_OVER_SMALL = ["just over", "just above", "slightly over", "slightly above", "a touch over", "a shade over"]


def _hedge(core: str, err: float | None, small: bool, rng: np.random.Generator, side: bool = False) -> str:
    """``core`` ("1 m/s") with a hedge that is true of it: ``err`` is stated minus goal (None: say no direction).
    ``side``: the number is not the nearest round one ("0.3" for 0.375), so the hedge says which side the goal is."""
    if err is not None and abs(err) > 1e-9 and (side or rng.random() < 0.55):
        if err > 0:  # the stated value is above the goal: the goal is under it
            return f"{_pick(rng, _UNDER + _UNDER_SMALL if small else _UNDER)} {core}"
        return f"{_pick(rng, _OVER + _OVER_SMALL if small else _OVER)} {core}"
    if rng.random() < 0.15:
        return f"{core} {_pick(rng, _HEDGE_SUFFIXES)}"
    hedge = _pick(rng, _HEDGES)
    if hedge in ("~", "≈"):
        return f"{hedge}{core}" if rng.random() < 0.7 else f"{hedge} {core}"
    return f"{hedge} {core}"


# --- Cheetah-vel: a speed --------------------------------------------------------------------------

_MPH_PER_MS = 1 / 0.44704  # a mile is 1609.344 m: 1 m/s = 2.23694 mph
_SPEED_SCALE = {"m/s": 1.0, "km/h": 3.6, "mph": _MPH_PER_MS, "cm/s": 100.0}
# how each unit is written after digits, and in words (plural, singular)
_SPEED_SYMBOLS = {
    "m/s": ["m/s", "m/s", "m/s", "m s^-1", "m s⁻¹", "ms⁻¹", "m·s⁻¹", "ms-1", "m/sec", "m per sec"],
    "km/h": ["km/h", "km/h", "kph", "km/hr", "kmh", "km per hour", "km an hour"],
    "mph": ["mph", "mph", "MPH", "mi/h", "miles/hr"],
    "cm/s": ["cm/s", "cm/s", "cm s^-1", "cm per sec"],
}
_SPEED_WORDS = {
    "m/s": [("metres per second", "metre per second"), ("meters per second", "meter per second"),
            ("metres a second", "metre a second"), ("meters a second", "meter a second"),
            ("metres each second", "metre each second"), ("metres every second", "metre every second"),
            ("metres per sec", "metre per sec"), ("meters per sec", "meter per sec"), ("meters/second", "meter/second")],
    "km/h": [("kilometres per hour", "kilometre per hour"), ("kilometers per hour", "kilometer per hour"),
             ("kilometres an hour", "kilometre an hour"), ("kilometers an hour", "kilometer an hour")],
    "mph": [("miles per hour", "mile per hour"), ("miles an hour", "mile an hour")],
    "cm/s": [("centimetres per second", "centimetre per second"), ("centimeters a second", "centimeter a second")],
}
_SPEED_PLACES = {"m/s": (3, 2, 1, 0), "km/h": (2, 1, 0), "mph": (2, 1, 0), "cm/s": (1, 0)}
_SPEED_GRIDS = {"m/s": ("0.5", "0.25", "0.1"), "km/h": ("5", "1", "0.5"), "mph": ("1", "0.5"), "cm/s": ("10", "5")}


@dataclass(frozen=True)
class _Amount:
    """One way to state a speed in a unit: the number (digits, or a fraction), how true it is."""

    value: float  # in the unit
    digits: str | None  # "0.975"; None for a fraction
    fraction: tuple[int, int, int] | None  # (whole, numerator, denominator)
    status: str  # "exact", "plain" (a rounding a person states bare), "hedged" (needs a hedge) or "side" (needs
    # a hedge that says which side of it the goal is: a round number that is not the nearest one)
    err: float  # stated minus goal, in m/s


def _speed_tolerance(v: float, fine: bool) -> tuple[float, float]:
    """(hedged, plain) tolerances in m/s: a hedged value within 0.1 m/s (5% above 2 m/s), a bare rounding within 0.05."""
    return (0.03, 0.005) if fine else (max(0.1, 0.05 * v), 0.05)


@functools.lru_cache(maxsize=None)
def _speed_amounts(v: float, unit: str, fine: bool) -> tuple[_Amount, ...]:
    """Every statement of speed ``v`` (m/s) in ``unit`` that is true within the tolerance."""
    scale = _SPEED_SCALE[unit]
    t = v * scale
    tol, plain_tol = _speed_tolerance(v, fine)
    out: dict[str, _Amount] = {}

    def add(key: str, x: float, digits: str | None, fraction, bare_ok: bool, plain_tol: float = plain_tol,
            side: bool = False) -> None:
        err = (x - t) / scale
        if x <= 0 or key in out:
            return
        if abs(err) < 1e-9:
            status = "exact"
        elif bare_ok and abs(err) <= plain_tol:
            status = "plain"
        elif abs(err) <= tol:
            status = "side" if side else "hedged"
        else:
            return
        out[key] = _Amount(x, digits, fraction, status, err)

    for places in _SPEED_PLACES[unit]:
        d = str(_round_half_up(t, places))
        add(d, float(d), d, None, True)
        add(_strip_zeros(d), float(d), _strip_zeros(d), None, True)
    for g in _SPEED_GRIDS[unit] + (("0.05",) if fine and unit == "m/s" else ()):
        step = Decimal(g)
        low = (Decimal(repr(t)) / step).to_integral_value(rounding="ROUND_FLOOR")
        nearest = _round_half_up(t / float(step), 0)
        for n in (low, low + 1):
            d = _strip_zeros(str(step * n))
            add(d, float(d), d, None, n == nearest, side=n != nearest)
    for den in ((2, 4, 3, 5, 8, 10) if unit == "m/s" else (2, 4)):
        for m in sorted({math.floor(t * den), math.ceil(t * den)}):
            whole, k = divmod(m, den)
            if k == 0 or math.gcd(k, den) != 1 or (den > 4 and m / den >= 2) or (unit != "m/s" and whole < 1):
                continue  # thirds, fifths, eighths, tenths only near one; halves and quarters of km/h, mph above one
            add(f"{whole} {k}/{den}", m / den, None, (whole, k, den), m == round(t * den), plain_tol / 2,
                side=m != round(t * den))
    return tuple(out.values())


def _speed_class(v: float) -> int:
    return 0 if v < 0.5 else 1 if v < 1.3 else 2 if v < 2.2 else 3


_SPEED_ADJECTIVES = [["slow", "gentle", "leisurely", "easy"], ["moderate", "steady", "easy", "comfortable"],
                     ["brisk", "quick", "lively"], ["fast", "quick", "rapid", "high"]]
_SPEED_ADVERBS = [["slowly", "gently", "at a slow pace"], ["steadily", "at an easy pace", "at a moderate pace"],
                  ["briskly", "quickly", "at a brisk pace"], ["fast", "quickly", "at a fast pace"]]
_SPEED_REMARKS = [["Nice and slow.", "That's a slow pace.", "Pretty slow.", "A gentle pace.", "Slow, in other words."],
                  ["A moderate pace.", "Nothing too fast.", "An easy pace.", "Fairly gentle."],
                  ["A brisk pace.", "Fairly quick.", "A decent clip."],
                  ["That's fast.", "Quite quick.", "Pretty fast.", "A fast pace."]]


def _fraction_words(whole: int, k: int, den: int, rng: np.random.Generator) -> str:
    frac = _pick(rng, _FRACTION_WORDS[(k, den)])
    if whole == 0:
        return frac
    return f"{_int_words(whole)} and {frac}" if rng.random() < 0.85 else f"{_int_words(whole)}-and-{frac.replace(' ', '-')}"


def _speed_phrase(amount: _Amount, unit: str, words: bool, rng: np.random.Generator) -> str:
    """A number and its unit: "0.975 m/s", "one and a half metres a second", "half a metre per second", "3/8 m/s"."""
    plural, singular = _pick(rng, _SPEED_WORDS[unit])
    if amount.fraction is not None:
        whole, k, den = amount.fraction
        if not words:  # a fraction in digits
            number = f"{k}/{den}" if whole == 0 else f"{whole} {k}/{den}"
            return f"{number} {_pick(rng, _SPEED_SYMBOLS[unit])}"
        if whole == 0:
            if (k, den) == (1, 2):
                return _pick(rng, [f"half a {singular}", f"half of a {singular}"])
            return f"{_fraction_words(0, k, den, rng)} of a {singular}"
        if (whole, k, den) == (1, 1, 2) and unit == "m/s" and " " in plural and rng.random() < 0.3:
            per = plural.split(" ", 1)[1]
            return f"a {singular.split(' ', 1)[0]} and a half {per}"  # "a metre and a half per second"
        number = _fraction_words(whole, k, den, rng)
    elif words:
        number = _decimal_words(amount.digits, rng)
    else:
        number = amount.digits
        if number.startswith("0.") and rng.random() < 0.08:
            number = number[1:]  # ".75 m/s"
    one = number in ("1", "one")
    if words:
        return f"{number} {singular if one else plural}" if rng.random() < 0.85 else f"{number} {_pick(rng, _SPEED_SYMBOLS[unit])}"
    if rng.random() < 0.6:
        return f"{number} {_pick(rng, _SPEED_SYMBOLS[unit])}"
    return f"{number} {singular if one else plural}"


def _v2_speed(v: float, fine: bool, rng: np.random.Generator) -> tuple[str, bool]:
    """Cheetah-vel's goal speed ``v`` (m/s) as a person might state it: (phrase, bare), bare when the phrase is
    just a number and a unit (no hedge), so that an adjective can go before it ("a brisk 1.8 m/s")."""
    tol, _ = _speed_tolerance(v, fine)
    unit = _weighted(rng, [("m/s", 0.6), ("km/h", 0.15), ("mph", 0.15), ("cm/s", 0.1)])
    if unit == "m/s" and rng.random() < 0.05:  # a range around the goal
        step = 0.05 if fine else 0.1
        low = math.floor(v / step + 1e-9) * step
        if low > 0 and abs(low + step / 2 - v) < step / 2 + 1e-9 and abs(low - v) > 1e-9:
            a, b = _strip_zeros(f"{low:.2f}"), _strip_zeros(f"{low + step:.2f}")
            symbol = _pick(rng, _SPEED_SYMBOLS["m/s"])
            return _pick(rng, [f"between {a} and {b} {symbol}", f"{a}–{b} {symbol}", f"{a} to {b} {symbol}",
                               f"somewhere between {a} and {b} {symbol}"]), False
    amounts = _speed_amounts(v, unit, fine)
    words = rng.random() < (0.35 if unit == "m/s" else 0.2)
    if words:  # words read best as whole numbers and fractions; decimals in words now and then
        simple = [a for a in amounts if a.fraction is not None or (a.digits is not None and "." not in a.digits)]
        pool = simple if simple and rng.random() < 0.65 else [a for a in amounts if a.digits is None or len(a.digits) <= 4]
    else:
        pool = [a for a in amounts if a.fraction is None or (rng.random() < 0.3 and a.fraction[2] in (2, 4, 8))]
    pool = pool or [a for a in amounts if a.fraction is None]
    precise = [a for a in pool if a.status in ("exact", "plain")]
    rough = [a for a in pool if a.status in ("hedged", "side")]
    amount = _pick(rng, precise if precise and (not rough or rng.random() < 0.6) else rough)
    core = _speed_phrase(amount, unit, words, rng)
    hedge = {"exact": 0.12, "plain": 0.25, "hedged": 1.0, "side": 1.0}[amount.status]
    if rng.random() < hedge:
        return _hedge(core, amount.err, abs(amount.err) <= tol / 2, rng, side=amount.status == "side"), False
    if amount.status == "exact" and rng.random() < 0.05:
        return f"exactly {core}", False
    return core, True


_FORWARD_V2 = ["forward", "forward", "forwards", "ahead", "", "", "in the forward direction", "frontwards"]
_FORWARD_NOUN = ["forward", "forward", "forwards", "fwd", "ahead"]
_MOVES_V2 = {"run": "running", "move": "moving", "go": "going", "travel": "travelling", "head": "heading",
             "walk": "walking", "trot": "trotting", "jog": "jogging", "amble": "ambling", "sprint": "sprinting",
             "race": "racing", "dash": "dashing", "gallop": "galloping", "crawl": "crawling", "stride": "striding"}
_MOVE_BY_SPEED = [["run", "move", "go", "travel", "walk", "amble", "trot"], ["run", "move", "go", "travel", "jog", "trot"],
                  ["run", "move", "go", "travel", "stride", "gallop"], ["run", "move", "go", "sprint", "race", "gallop", "dash"]]
_CHEETAH = ["the half-cheetah", "the cheetah", "the robot", "it", "the half cheetah", "the HalfCheetah", "the agent",
            "your cheetah"]

# the intent sentence, per family. Slots: {goal} (the goal phrase), {Move}/{move}/{moving} (a verb),
# {fwd} (a forward word, may be empty), {fwdw} (never empty), {subj}/{Subj} (the robot, named in some way)
_VEL_FRAMES = [
    "{Move} {fwd} at {goal}.", "{Move} {fwd} at {goal}.", "Keep the forward speed at {goal}.",
    "Maintain {goal} going forward.", "Maintain a forward speed of {goal}.", "Hold {goal} {fwd}.",
    "{Move} {fwd}, keeping to {goal}.", "Go {fwd} at {goal} and hold it there.", "Try to hit {goal} going forward.",
    "Aim for {goal}, moving {fwdw}.", "Keep {subj} at {goal}.",
    "Could you {move} {fwd} at {goal}?", "Can you get {subj} to {move} {fwd} at {goal}?", "Can {subj} {move} {fwd} at {goal}?",
    "Please {move} {fwd} at {goal}.", "{Move} {fwd} at {goal}, please.", "Please keep {subj} {moving} {fwd} at {goal}.",
    "I'd like {subj} to {move} {fwd} at {goal}.", "I want {subj} {moving} {fwd} at {goal}.", "Would you {move} {fwd} at {goal}?",
    "Let's have {subj} {move} {fwd} at {goal}.", "Have {subj} {move} {fwd} at {goal}.", "Get {subj} {moving} {fwd} at {goal}.",
    "Could {subj} hold a forward speed of {goal}?", "How about {moving} {fwd} at {goal}?",
    "{Subj} should {move} {fwd} at {goal}.", "{Subj} needs to {move} {fwd} at {goal}.", "The goal is to {move} {fwd} at {goal}.",
    "The target speed is {goal}.", "Target speed: {goal}, {fwdw}.", "We want a forward speed of {goal}.",
    "Forward speed should be {goal}.", "The idea is to keep {subj} {moving} {fwd} at {goal}.", "What we want is {goal}, {fwdw}.",
    "Your job: {move} {fwd} at {goal}.", "The task is {moving} {fwd} at {goal}.", "Speed target: {goal}.",
    "{Subj} has to hold {goal} going forward.", "{Move} {fwd} {adverb}, at {goal}.", "{Adverb}, please: {goal}, {fwdw}.",
    "Is {goal} {fwd} doable?", "Can you do {goal} going {fwdw}?", "Run at {goal}, no faster, no slower.",
]
_VEL_TERSE = ["{fwdn}, {goal}", "{fwdn} @ {goal}", "{goal} {fwdn}", "{goal}, {fwdn}", "{move} {fwdn} at {goal}", "speed: {goal}",
              "target: {goal} {fwdn}", "{move} {goal}", "{goal} please", "v = {goal}", "goal speed {goal}", "{fwdn} at {goal}",
              "target speed {goal}"]

_DIR_FORWARD = ["forward", "forwards", "ahead", "straight ahead", "to the front", "in the forward direction", "frontwards",
                "the way it faces", "the way it's facing", "in the direction it faces", "nose first",
                "in the positive x direction", "along +x", "towards +x", "in its normal running direction"]
_DIR_BACKWARD = ["backward", "backwards", "in reverse", "the other way", "the opposite way", "rearwards", "tail first",
                 "away from the way it faces", "opposite to the way it faces", "in the negative x direction", "along -x",
                 "towards -x", "in the reverse direction", "rear first"]
_DIR_FORWARD_NOUN = ["forward", "forwards", "ahead", "fwd", "+x", "front"]
_DIR_BACKWARD_NOUN = ["backward", "backwards", "reverse", "back", "-x", "bwd", "in reverse"]
_DIR_SPEED = ["as fast as possible", "as fast as possible", "as fast as it can", "as fast as you can", "as quickly as possible",
              "as quickly as it can", "at top speed", "at full speed", "at maximum speed", "flat out", "at full tilt",
              "with as much speed as possible", "as hard as it can", "fast", "quickly", "", ""]
_DIR_SPEED_NOUN = ["max speed", "full speed", "top speed", "as fast as possible", "flat out", "fast", "maximum speed"]
_DIR_MOVES = ["run", "run", "go", "move", "sprint", "race", "dash", "head", "travel", "gallop"]
_DIR_FRAMES = [
    "{Move} {dir} {speed}.", "{Move} {dir}, {speed}.", "Please {move} {dir} {speed}.", "Could you {move} {dir} {speed}?",
    "Can {subj} {move} {dir} {speed}?", "I'd like {subj} to {move} {dir} {speed}.", "{Subj} should {move} {dir} {speed}.",
    "The goal is to {move} {dir} {speed}.", "Get {subj} {moving} {dir} {speed}.", "Have {subj} {move} {dir} {speed}.",
    "I want {subj} {moving} {dir} {speed}.", "Your job: {move} {dir} {speed}.", "{Subj} needs to {move} {dir} {speed}.",
    "Would you {move} {dir} {speed}?", "Keep {subj} {moving} {dir} {speed}.", "{Move} {dir}; speed is what counts.",
    "Direction: {dirn}. Speed: {speedn}.", "Can you get {subj} to {move} {dir} {speed}?", "The task is {moving} {dir} {speed}.",
]
_DIR_FRAMES_BACKWARD = ["Reverse {speed}.", "Back up {speed}.", "Back up {speed}, please.", "Run in reverse, {speedn}.",
                        "Could you back up {speed}?"]
_DIR_FRAMES_FORWARD = ["Charge ahead {speed}.", "Push forward {speed}.", "Straight ahead, {speedn}.",
                       "Could you charge forward {speed}?"]
_DIR_TERSE = ["{dirn}, {speedn}", "{speedn}, {dirn}", "{dirn} {speedn}", "{move} {dirn}", "{dirn}!", "{dirn} please",
              "direction: {dirn}", "{move} {dir}, {speedn}"]


# --- Ant-dir: a direction --------------------------------------------------------------------------
# The goal angle is anticlockwise from +x: 0 is east, 90 north. A compass bearing is clockwise from
# north: bearing = (90 - angle) mod 360; a clock face has 12 o'clock at north, 3 o'clock at east.

_COMPASS16 = ["east", "east-north-east", "north-east", "north-north-east", "north", "north-north-west", "north-west",
              "west-north-west", "west", "west-south-west", "south-west", "south-south-west", "south", "south-south-east",
              "south-east", "east-south-east"]
# the side an offset from a cardinal point falls on: anticlockwise of it, clockwise of it
_OFFSET_SIDES = {0: ("north of east", "south of east"), 90: ("west of north", "east of north"),
                 180: ("south of west", "north of west"), 270: ("east of south", "west of south")}
_DEGREE_UNITS = ["{n} degrees", "{n} degrees", "{n}°", "{n}°", "{n} deg", "{n} degs"]
_CCW_NOTES = [" anticlockwise from east", " counter-clockwise from east", " counterclockwise from the x-axis",
              " from the +x axis", " from east, anticlockwise", " (0 = east, 90 = north)", " measured anticlockwise from east",
              " CCW from +x", " counter-clockwise from the positive x axis"]
_DIRECTION_HEDGES = ["roughly", "more or less", "approximately", "about", "mostly", "pretty much", "generally"]


def _signed_degrees(stated: float, goal: float) -> float:
    """``stated`` minus ``goal`` on the circle, in (-180, 180]."""
    x = (stated - goal) % 360
    return x - 360 if x > 180 else x


def _angle_numbers(q: float, fine: bool, circular: bool = True, decimals: bool = False,
                   sides: bool = True) -> list[tuple[str, float, str]]:
    """Statements of an angle ``q`` (degrees): (number, stated minus goal, status): the whole degree, one decimal
    (``decimals``), the nearest multiples of 5 and 10 (bare at the paper's rounding within 2.5 degrees, else
    hedged) and, with ``sides``, the other multiple of 5 ("side": to say which side of it the goal is), all
    within 10 degrees (3 at ``fine``)."""
    tol = 3.0 if fine else 10.0
    out: dict[str, tuple[str, float, str]] = {}

    def add(x: float, digits: str, bare: bool, side: bool = False) -> None:
        err = _signed_degrees(x, q) if circular else x - q
        if digits in out or abs(err) > tol or (not circular and x <= 0):
            return
        out[digits] = (digits, err, "plain" if bare else "side" if side else "hedged")

    n = int(_round_half_up(q, 0))
    add(n, str(n % 360 if circular else n), True)
    if decimals:
        x1 = float(_round_half_up(q, 1))
        x1 = x1 - 360 if circular and x1 >= 360 else x1
        add(x1, f"{x1:.1f}", True)
    for g in (5, 10):
        low = math.floor(q / g) * g
        for x in (low, low + g):
            nearest = abs(x - q) <= g / 2
            if nearest or (g == 5 and sides):
                add(x, str(x % 360 if circular else x), (not fine) and g == 5 and abs(x - q) <= 2.5, side=not nearest)
    return list(out.values())


def _choose_number(numbers: list[tuple[str, float, str]], rng: np.random.Generator) -> tuple[str, float, str]:
    precise = [x for x in numbers if x[2] == "plain"]
    rough = [x for x in numbers if x[2] != "plain"]
    return _pick(rng, precise if precise and (not rough or rng.random() < 0.6) else rough)


def _hedged_number(core: str, number: tuple[str, float, str], directional: bool, fine: bool,
                   rng: np.random.Generator) -> str:
    """``core`` (a number and unit) hedged where its number needs it (or now and then where it does not)."""
    digits, err, status = number
    if status != "plain" or rng.random() < 0.2:
        small = abs(err) <= (1.5 if fine else 4.0)
        say_side = directional and float(digits) != 0
        return _hedge(core, err if say_side else None, small, rng, side=say_side and status == "side")
    return core


def _compass_spelling(name: str, rng: np.random.Generator) -> str:
    parts = name.split("-")
    abbrev = "".join(p[0].upper() for p in parts)
    if len(parts) == 1:
        return _pick(rng, [name, name, name.capitalize(), abbrev])
    if len(parts) == 2:
        return _pick(rng, [name, name, "".join(parts), " ".join(parts), "-".join(p.capitalize() for p in parts), abbrev])
    return _pick(rng, [name, name, abbrev, f"{parts[0]}-{parts[1]}{parts[2]}"])


def _degrees_core(d: float, fine: bool, rng: np.random.Generator, note: bool) -> str:
    """The goal in degrees anticlockwise from east: "51.8°", "about 50 degrees", "fifty degrees anticlockwise from east"."""
    number = _choose_number(_angle_numbers(d, fine, decimals=rng.random() < 0.12), rng)
    if "." not in number[0] and rng.random() < 0.1:
        core = f"{_int_words(int(number[0]))} degrees"
    else:
        core = _pick(rng, _DEGREE_UNITS).format(n=number[0])
    core = _hedged_number(core, number, True, fine, rng)
    return core + _pick(rng, _CCW_NOTES) if note and rng.random() < 0.35 else core


def _direction_kinds(d: float, fine: bool, rng: np.random.Generator) -> dict[str, Callable[[], tuple[str, str] | None]]:
    """Every way to state direction ``d`` (degrees anticlockwise from east): kind -> a function that draws
    (adverbial, noun) -- "towards the north-east" / "north-east" -- or None where the kind does not fit."""
    tol = 3.0 if fine else 10.0
    bare_tol = 1.5 if fine else 4.0

    def degrees():
        core = _degrees_core(d, fine, rng, note=True)
        return _pick(rng, [f"at {core}", f"towards {core}", f"in the direction of {core}", f"along {core}",
                           f"at an angle of {core}"]), core

    def clockwise():  # the angle below the x axis, clockwise from east, or negative
        if d <= 180:
            return None
        number = _choose_number(_angle_numbers(360 - d, fine, circular=False, sides=False), rng)
        core = _pick(rng, [f"-{number[0]}°", f"-{number[0]} degrees", f"minus {number[0]} degrees",
                           f"{number[0]} degrees clockwise from east", f"{number[0]}° clockwise from the x-axis",
                           f"{number[0]}° CW from +x"])
        core = _hedged_number(core, number, False, fine, rng)
        return _pick(rng, [f"at {core}", f"towards {core}", f"in the direction of {core}"]), core

    def compass(sixteen: bool):
        step = 22.5 if sixteen else 45.0
        j = int(round(d / step)) % (16 if sixteen else 8)
        err = abs(_signed_degrees(j * step, d))
        if (sixteen and j % 2 == 0) or err > tol:
            return None
        name = _COMPASS16[j if sixteen else 2 * j]
        word = _compass_spelling(name, rng)
        full = not word.isupper()
        advs = [word, word, f"towards the {word}", f"to the {word}", f"in the direction of {word}"]
        nouns = [word, word, f"the {word}"]
        if full:
            advs.append(f"in a {name}erly direction")
        if "-" not in name and err <= bare_tol / 2:
            advs += [f"due {word}", f"{name}wards"]
            nouns.append(f"due {word}")
        adv, noun = _pick(rng, advs), _pick(rng, nouns)
        if err > bare_tol or rng.random() < 0.15:
            hedge = _pick(rng, _DIRECTION_HEDGES)
            adv = f"{hedge} {adv}" if not adv.startswith("due") else adv
            noun = _pick(rng, [f"{hedge} {noun}", f"{noun}-ish", f"{noun}, roughly"]) if not noun.startswith("due") else noun
        return adv, noun

    def between():
        j = int(round(d / 22.5)) % 16
        err = abs(_signed_degrees(j * 22.5, d))
        if j % 2 == 0 or err > min(tol, 8.0):
            return None
        a, b = _COMPASS16[j - 1], _COMPASS16[(j + 1) % 16]
        if rng.random() < 0.5:
            a, b = b, a
        if rng.random() < 0.25:
            a, b = ("".join(p[0].upper() for p in x.split("-")) for x in (a, b))
        lead = _pick(rng, ["between", "somewhere between"] + (["halfway between", "midway between"] if err <= bare_tol else []))
        noun = f"{lead} {a} and {b}"
        return _pick(rng, [f"in a direction {noun}", f"towards {noun}", noun]), noun

    def offset():
        c = int(round(d / 90)) % 4 * 90
        o = _signed_degrees(d, c)
        mag = abs(o)
        if mag < (1.0 if fine else 2.0):
            return None
        side = _OFFSET_SIDES[c][0 if o > 0 else 1]
        if not fine and 3 <= mag <= 14 and rng.random() < 0.35:
            noun = f"{_pick(rng, ['a little', 'slightly', 'a bit'] + (['a touch', 'just'] if mag <= 8 else []))} {side}"
            return _pick(rng, [noun, f"in a direction {noun}"]), noun
        number = _choose_number(_angle_numbers(mag, fine, circular=False), rng)
        n = number[0]
        short = "{} of {}".format(*(w[0].upper() for w in side.split(" of ")))
        if "." not in n and rng.random() < 0.1:
            core = f"{_int_words(int(n))} degrees"
        else:
            core = _pick(rng, [f"{n} degrees", f"{n}°", f"{n} degrees"])
        core = _hedged_number(core, number, True, fine, rng)
        noun = f"{core} {short if rng.random() < 0.15 and core.endswith('°') else side}"
        return _pick(rng, [noun, noun, f"at {noun}", f"in a direction {noun}"]), noun

    def radians():
        r = math.radians(d)
        tol_rad, numbers = math.radians(tol), []
        for places in (2, 1):
            x = _round_half_up(r, places)
            err = float(x) - r
            if abs(err) <= tol_rad:
                bare = abs(err) <= (0.005 if fine or places == 2 else 0.05)
                numbers.append((str(x), math.degrees(err), "plain" if bare else "hedged"))
        if r > math.pi and rng.random() < 0.25:  # negative, or clockwise
            x = _round_half_up(2 * math.pi - r, 2)
            core = _pick(rng, [f"-{x} rad", f"-{x} radians", f"{x} radians clockwise from east"])
        else:
            number = _choose_number(numbers, rng)
            unit = _pick(rng, [" rad", " rad", " radians", " radians", " rad anticlockwise from +x",
                               " radians counter-clockwise from the x-axis", " radians from east, anticlockwise"])
            core = _hedged_number(number[0] + unit, number, True, fine, rng)
        return _pick(rng, [f"at {core}", f"towards {core}", f"at an angle of {core}"]), core

    def pi():
        k = int(round(d / 15)) % 24
        err = abs(_signed_degrees(15 * k, d))
        if k == 0 or (k % 2 and k % 3) or err > tol:
            return None
        num, den = k // math.gcd(k, 12), 12 // math.gcd(k, 12)
        sym = _pick(rng, ["π", "pi"])
        if den == 1:
            number = sym
        elif rng.random() < 0.7:
            number = f"{'' if num == 1 else num}{sym}/{den}"
        else:
            number = f"{'' if num == 1 else _int_words(num) + ' '}pi over {_pick(rng, [str(den), _int_words(den)])}"
        core = number + _pick(rng, [" rad", " radians", ""])
        if err > (1.0 if fine else 3.0) or rng.random() < 0.15:
            core = _hedge(core, None, False, rng)
        return _pick(rng, [f"at {core}", f"towards {core}", f"at an angle of {core}"]), core

    def bearing():
        b = (90 - d) % 360
        if rng.random() < 0.15:  # a surveyor's quadrant bearing: N 20° E
            n = int(_round_half_up(b, 0)) % 360
            ns, m, ew = ("N", n, "E") if n <= 90 else ("S", 180 - n, "E") if n <= 180 else ("S", n - 180, "W") if n <= 270 \
                else ("N", 360 - n, "W")
            q = _pick(rng, [f"{ns}{m}°{ew}", f"{ns} {m}° {ew}"])
            return f"on a bearing of {q}", _pick(rng, [f"bearing {q}", f"a bearing of {q}"])
        number = _choose_number(_angle_numbers(b, fine, decimals=rng.random() < 0.1, sides=False), rng)
        n = number[0]
        if "." not in n and rng.random() < 0.4:
            n = f"{int(n):03d}"
        noun_t, unit, advs = _pick(rng, [
            ("a bearing of {c}", "°", ["on {x}", "along {x}", "following {x}"]),
            ("a bearing of {c}", " degrees", ["on {x}", "along {x}"]),
            ("bearing {c}", "", ["on {x}"]), ("bearing {c}", "°", ["on {x}"]),
            ("a compass bearing of {c}", "°", ["on {x}", "following {x}"]),
            ("{c} clockwise from north", "°", ["{x}", "at {x}"]), ("{c} clockwise from north", " degrees", ["{x}", "at {x}"]),
            ("a compass heading of {c}", "°", ["on {x}", "along {x}"]),
            ("a heading of {c} (clockwise from north)", "°", ["on {x}"]),
        ])
        noun = noun_t.format(c=_hedged_number(n + unit, number, False, fine, rng))
        return _pick(rng, advs).format(x=noun), noun

    def clock():
        b = (90 - d) % 360
        h = int(round(b / 30)) % 12
        err = abs(_signed_degrees(30 * h, b))
        if err > min(tol, 10.0):
            return None
        h = h or 12
        hour = f"{_pick(rng, [str(h), str(h), _int_words(h)])} o'clock"
        note = _pick(rng, [" (12 o'clock being north)", ", with 12 o'clock as north", " on a north-up clock face",
                           " (north is 12)", " if 12 is north", "", "", "", "", ""])
        if err > bare_tol or rng.random() < 0.1:
            core = _hedge(hour, None, False, rng)
            return _pick(rng, [f"towards {core}", f"at {core}"]) + note, core + note
        return _pick(rng, [f"towards {hour}", f"at {hour}", f"in the {hour} direction",
                           f"towards the {hour} position"]) + note, hour + note

    def axis():
        c = int(round(d / 90)) % 4
        err = abs(_signed_degrees(90 * c, d))
        if err > (1.5 if fine else 5.0):
            return None
        short, long = [("+x", "positive x"), ("+y", "positive y"), ("-x", "negative x"), ("-y", "negative y")][c]
        adv = _pick(rng, [f"in the {long} direction", f"along the {short} axis", f"along {short}", f"in the {short} direction",
                          f"along the {long} axis"])
        noun = _pick(rng, [short, f"the {long} direction", f"the {short} direction"])
        if err > 2.0:
            hedge = _pick(rng, _DIRECTION_HEDGES)
            adv, noun = f"{hedge} {adv}", f"{hedge} {noun}"
        return adv, noun

    return {"degrees": degrees, "clockwise": clockwise, "compass8": lambda: compass(False),
            "compass16": lambda: compass(True), "between": between, "offset": offset, "radians": radians, "pi": pi,
            "bearing": bearing, "clock": clock, "axis": axis}


_DIRECTION_WEIGHTS = {"degrees": 0.3, "clockwise": 0.06, "compass8": 0.12, "compass16": 0.06, "between": 0.04,
                      "offset": 0.14, "radians": 0.08, "pi": 0.04, "bearing": 0.09, "clock": 0.07, "axis": 0.03}


def _v2_direction(angle: float, fine: bool, rng: np.random.Generator) -> tuple[str, str]:
    """Ant-dir's goal ``angle`` (radians, anticlockwise from +x) as a person might state it:
    (adverbial, noun), e.g. ("towards the north-east", "north-east"), ("on a bearing of 040°", "a bearing of 040°")."""
    d = math.degrees(angle) % 360
    kinds = _direction_kinds(d, fine, rng)
    order = list(_DIRECTION_WEIGHTS)
    while order:  # draw a kind by weight; one that does not fit this angle is dropped and another drawn
        kind = _weighted(rng, [(k, _DIRECTION_WEIGHTS[k]) for k in order])
        out = kinds[kind]()
        if out is not None:
            break
        order.remove(kind)
    adv, noun = out
    if kind in ("compass8", "compass16", "between", "offset", "clock") and "(" not in noun and rng.random() < 0.12:
        extra = f" ({_degrees_core(d, fine, rng, note=False)})"  # "north-east (about 50°)"
        adv, noun = adv + extra, noun + extra
    return adv, noun


_ANT = ["the ant", "the ant", "the ant robot", "the four-legged robot", "the quadruped", "the robot", "it", "the agent", "the Ant"]
_ANT_MOVES = ["walk", "walk", "walk", "head", "go", "move", "travel", "run", "trot", "crawl"]
_ANT_SPEED = [" as fast as it can", " quickly", " at a good pace", " as fast as possible", " briskly"]
_ANT_FRAMES = [
    "{Move} {dir}{speed}.", "{Move} {dir}{speed}.", "{Move} {dir}, please.", "Please {move} {dir}{speed}.",
    "Could you {move} {dir}{speed}?", "Can you get {subj} to {move} {dir}?", "Can {subj} {move} {dir}{speed}?",
    "Would you {move} {dir}?", "I'd like {subj} to {move} {dir}{speed}.", "I want {subj} {moving} {dir}.",
    "{Subj} should {move} {dir}{speed}.", "{Subj} needs to {move} {dir}.", "The goal is to {move} {dir}{speed}.",
    "Keep {subj} {moving} {dir}.", "Get {subj} {moving} {dir}{speed}.", "Have {subj} {move} {dir}.", "Let's {move} {dir}.",
    "Your job: {move} {dir}{speed}.", "The target direction is {dirn}.", "Direction: {dirn}.", "Aim for {dirn}.",
    "{Move} in a straight line {dir}.", "Face {dirn} and keep {moving}.", "The task is {moving} {dir}.",
    "Which way? {Dirn}.", "Travel {dir} and keep going.", "Make your way {dir}{speed}.", "Head off {dir}.",
]
_ANT_TERSE = ["{dirn}", "{move} {dirn}", "direction {dirn}", "dir: {dirn}", "{dirn}, walking", "{dirn} please", "walk {dir}",
              "target: {dirn}", "go {dir}"]


# --- Meta-World: the task's intent, as the suite says it -------------------------------------------

_GERUND_BASE = {"closing": "close", "dunking": "dunk", "grasping": "grasp", "hammering": "hammer", "inserting": "insert",
                "kicking": "kick", "locking": "lock", "opening": "open", "picking": "pick", "placing": "place",
                "pressing": "press", "pulling": "pull", "pushing": "push", "reaching": "reach", "rotating": "rotate",
                "sliding": "slide", "sweeping": "sweep", "unlocking": "unlock", "unplugging": "unplug", "turning": "turn",
                "lifting": "lift", "moving": "move", "putting": "put", "getting": "get", "plugging": "plug"}


def _imperative(intent: str) -> str | None:
    """ "picking up a nut and placing it onto a peg" -> "pick up a nut and place it onto a peg" (None: a verb it
    does not know)."""
    words = intent.split(" ")
    out = []
    for i, w in enumerate(words):
        if (i == 0 or words[i - 1] in ("and", "then")) and w.endswith("ing"):
            if w not in _GERUND_BASE:
                return None
            w = _GERUND_BASE[w]
        out.append(w)
    return " ".join(out)


_ARM = ["the arm", "the arm", "the robot arm", "the Sawyer arm", "the Sawyer", "the robot", "it", "the gripper arm"]
_META_GERUND = ["The task: {g}.", "Your job is {g}.", "Goal: {g}.", "{Subj} should be {g}.", "Work on {g}.", "This one is {g}.",
                "Task: {g}.", "I'd like to see {subj} {g}.", "How about {g}?", "{G}, please.", "{G}.", "The job here is {g}.",
                "It's all about {g}.", "Focus on {g}.", "Next up: {g}.", "We need {subj} {g}.", "The goal is {g}.",
                "Would you mind {g}?"]
_META_IMPERATIVE = ["{I}.", "{I}.", "Please {i}.", "{I}, please.", "Could you {i}?", "Can you {i}?", "Would you {i}?",
                    "Can {subj} {i}?", "I'd like {subj} to {i}.", "I want {subj} to {i}.", "{Subj} should {i}.",
                    "{Subj} needs to {i}.", "The goal is to {i}.", "Your task is to {i}.", "Try to {i}.", "Get {subj} to {i}.",
                    "Have {subj} {i}.", "Go ahead and {i}.", "Could {subj} {i}, please?"]
_META_TERSE_GERUND = ["task: {g}", "{g}", "goal: {g}"]
_META_TERSE_IMPERATIVE = ["goal: {i}", "to do: {i}", "{i}, please", "{i}"]


# --- the intent sentence and the other clauses -----------------------------------------------------

def _v2_intent(suite: TaskSuite, task: int, rng: np.random.Generator, terse: bool = False) -> str:
    """Grammar v2's intent sentence for ``task`` (``terse``: a note, "forward, ~1 m/s")."""
    fine = suite.goal_words == "fine"
    param = suite.parameters[suite.check_task(task)]
    family = suite.family
    if family == "metaworld":
        g = task_intent(suite, task)
        i = _imperative(g)
        if terse:
            frames = _META_TERSE_GERUND + (_META_TERSE_IMPERATIVE if i else [])
        else:
            frames = _META_GERUND + (_META_IMPERATIVE if i else [])
        subj = _pick(rng, _ARM)
        return _pick(rng, frames).format(g=g, G=_cap(g), i=i, I=_cap(i or ""), subj=subj, Subj=_cap(subj))
    if family == "cheetah_vel":
        goal, bare = _v2_speed(param, fine, rng)
        cls = _speed_class(param)
        move, subj, adverb = _pick(rng, _MOVE_BY_SPEED[cls]), _pick(rng, _CHEETAH), _pick(rng, _SPEED_ADVERBS[cls])
        frame = _pick(rng, _VEL_TERSE if terse else _VEL_FRAMES)
        if bare and goal[0].isdigit() and " at {goal}" in frame and rng.random() < 0.2:
            adjective = _pick(rng, _SPEED_ADJECTIVES[cls])
            goal = f"{'an' if adjective[0] in 'aeiou' else 'a'} {adjective} {goal}"  # "at a brisk 1.8 m/s"
        text = frame.format(goal=goal, Move=_cap(move), move=move, moving=_MOVES_V2[move], fwd=_pick(rng, _FORWARD_V2),
                            fwdw=_pick(rng, [w for w in _FORWARD_V2 if w]), fwdn=_pick(rng, _FORWARD_NOUN), subj=subj,
                            Subj=_cap(subj), adverb=adverb, Adverb=_cap(adverb))
        if not terse and rng.random() < 0.12:
            text += " " + _pick(rng, _SPEED_REMARKS[cls])
        return _tidy(text)
    if family == "cheetah_dir":
        forward = param > 0
        frames = _DIR_TERSE if terse else _DIR_FRAMES + (_DIR_FRAMES_FORWARD if forward else _DIR_FRAMES_BACKWARD)
        move, subj = _pick(rng, _DIR_MOVES), _pick(rng, _CHEETAH)
        text = _pick(rng, frames).format(
            dir=_pick(rng, _DIR_FORWARD if forward else _DIR_BACKWARD),
            dirn=_pick(rng, _DIR_FORWARD_NOUN if forward else _DIR_BACKWARD_NOUN),
            speed=_pick(rng, _DIR_SPEED), speedn=_pick(rng, _DIR_SPEED_NOUN), Move=_cap(move), move=move,
            moving=_MOVES_V2[move], subj=subj, Subj=_cap(subj))
        return _tidy(text)
    adv, noun = _v2_direction(param, fine, rng)  # ant_dir
    move, subj = _pick(rng, _ANT_MOVES), _pick(rng, _ANT)
    speed = _pick(rng, _ANT_SPEED) if rng.random() < 0.12 else ""
    text = _pick(rng, _ANT_TERSE if terse else _ANT_FRAMES).format(
        dir=adv, dirn=noun, Dirn=_cap(noun), Move=_cap(move), move=move, moving=_MOVES_V2[move], subj=subj,
        Subj=_cap(subj), speed=speed)
    return _tidy(text)


_ROBOT_V2 = {
    "cheetah": ["a half-cheetah robot", "a half-cheetah", "a 2D half-cheetah", "a planar half-cheetah with six joints",
                "a simulated half-cheetah", "a six-joint half-cheetah"],
    "ant_dir": ["a four-legged ant robot", "an ant robot", "a four-legged ant", "a quadruped", "a simulated ant with eight joints",
                "an eight-joint ant"],
    "metaworld": ["a Sawyer robot arm at a table", "a Sawyer arm", "a robot arm with a gripper",
                  "a simulated Sawyer arm over a tabletop", "a one-armed Sawyer robot", "a two-finger gripper on a Sawyer arm"],
}
_ROBOT_NOTE_V2 = {"cheetah": ["half-cheetah", "HalfCheetah", "2D half-cheetah"], "ant_dir": ["ant", "four-legged ant", "quadruped"],
                  "metaworld": ["Sawyer arm", "robot arm", "Sawyer"]}
_ROBOT_FRAMES_V2 = ["The robot is {r}.", "You control {r}.", "This uses {r}.", "It's {r}.", "Robot: {s}.", "You're driving {r}.",
                    "The agent is {r}.", "We're using {r}.", "The body: {r}.", "Setup: {r}."]
_LENGTH_V2 = ["Episodes last about {n} steps.", "An episode is {n} steps long.", "Each episode runs {n} steps.", "It gets {n} steps.",
              "You have {n} steps.", "Episodes are {n} timesteps.", "Horizon: {n} steps.", "{n} steps per episode.",
              "The episode lasts {nw} steps.", "Episode length {n}.", "Runs last around {n} steps.",
              "There are {n} time steps to do it in.", "Episodes are {nw} steps long."]
_LENGTH_NOTE_V2 = ["{n} steps", "{n}-step episodes", "T={n}", "horizon {n}"]
_RETURN_V2 = ["This trajectory scored {r}.", "This run scored {r}.", "This demo got a return of {r}.", "Its return was {r}.",
              "Return: {r}.", "This one earned {r}.", "The return here is {r}.", "Target return: {r}.",
              "Try to reach a return of {r}.", "Score to hit: {r}.", "We're after a return of {r}.", "Go for a return of {r}.",
              "This episode's return: {r}.", "The demonstration returned {r}."]
_RETURN_HEDGED_V2 = ["Aim for a return of about {r}.", "Go for a return near {r}.", "It should score about {r}.",
                     "This run scored around {r}.", "Shoot for a return around {r}.", "The return was roughly {r}."]
_RETURN_NOTE_V2 = ["return {r}", "R = {r}", "ret {r}", "score {r}", "target return {r}"]
_TYPICAL_V2 = ["The expected return is {e}.", "Typical return: {e}.", "A typical return is {e}.", "The usual score is {e}.",
               "Expected return {e}.", "A good run scores {e}.", "Good demonstrations return {e} on average.",
               "On average, good runs get {e}."]
_TYPICAL_HEDGED_V2 = ["Good runs score around {e}.", "Good demonstrations get about {e}.", "Expert runs score near {e}.",
                      "Usually the return is about {e}.", "Good episodes return around {e}."]
_TYPICAL_NOTE_V2 = ["typical {e}", "expected {e}", "usual return {e}", "good runs ~{e}"]
_BOTH_V2 = ["This run scored {r} (typical: {e}).", "Return {r}; good runs get about {e}.", "It scored {r}, against a typical {e}.",
            "This trajectory got {r}, where good ones get around {e}."]


def _return_clause(x: float, exact: list[str], hedged: list[str], rng: np.random.Generator, key: str) -> str:
    """A return clause: one decimal as v1 ("-95.4"), "minus 95.4" now and then, or whole after a hedge ("about -95")."""
    if rng.random() < 0.3:
        whole = str(int(_round_half_up(x, 0)))
        return _pick(rng, hedged).format(**{key: whole if rng.random() < 0.4 else _format_return(x)})
    value = _format_return(x)
    if value.startswith("-") and rng.random() < 0.08:
        value = "minus " + value[1:]
    return _pick(rng, exact).format(**{key: value})


def _varied_description_v2(suite: TaskSuite, task: int, stats: TaskStats, trajectory_return: float,
                           rng: np.random.Generator, returns: bool = True) -> str:
    family = suite.family
    robot = "cheetah" if family.startswith("cheetah") else family
    terse = rng.random() < 0.18  # a note ("forward, ~1 m/s; 200 steps; return -95.4") rather than sentences
    first = _v2_intent(suite, task, rng, terse)
    n = int(_round_half_up(stats.episode_length, 0))
    r, e = trajectory_return, stats.expected_return
    clauses = []
    if rng.random() < 0.5:
        if terse:
            clauses.append(_pick(rng, _ROBOT_NOTE_V2[robot]))
        else:
            clauses.append(_pick(rng, _ROBOT_FRAMES_V2).format(r=_pick(rng, _ROBOT_V2[robot]), s=_pick(rng, _ROBOT_NOTE_V2[robot])))
    if rng.random() < 0.4:
        template = _pick(rng, _LENGTH_NOTE_V2 if terse else _LENGTH_V2)
        clauses.append(_cap(template.format(n=n, nw=_int_words(n) if n < 1000 else n)) if not terse else template.format(n=n))
    which = rng.random() if returns else 1.0  # the return: this trajectory's (half), the typical one, both, or none -- as v1
    own, typical = which < 0.5 or 0.7 <= which < 0.85, 0.5 <= which < 0.85
    if own and typical and not terse and rng.random() < 0.3:
        clauses.append(_pick(rng, _BOTH_V2).format(r=_format_return(r), e=_format_return(e)))
    else:
        if own:
            clauses.append(_pick(rng, _RETURN_NOTE_V2).format(r=_format_return(r)) if terse
                           else _return_clause(r, _RETURN_V2, _RETURN_HEDGED_V2, rng, "r"))
        if typical:
            clauses.append(_pick(rng, _TYPICAL_NOTE_V2).format(e=_format_return(e)) if terse
                           else _return_clause(e, _TYPICAL_V2, _TYPICAL_HEDGED_V2, rng, "e"))
    order = rng.permutation(len(clauses))
    parts = [first] + [clauses[i] for i in order]
    if len(parts) > 1 and rng.random() < 0.2:  # the intent last, now and then
        parts = parts[1:] + parts[:1]
    if terse:
        text = _pick(rng, ["; ", ", ", " | ", ". "]).join(p.rstrip(".") for p in parts) + _pick(rng, ["", "", "."])
    else:
        text = " ".join(parts)
    head = text.split(" ", 1)[0]
    if rng.random() < (0.5 if terse else 0.1) and not (len(head) > 1 and head[1].isupper()) and head != "I" and not head.startswith("I'"):
        text = text[:1].lower() + text[1:]  # a lower-case start now and then
    return text

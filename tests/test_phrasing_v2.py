"""Grammar v2 of tgdt.tasks.phrasing: v1 unchanged, v2 repeatable, varied, and true to the goal."""

import hashlib
import math
import re
from pathlib import Path

import numpy as np
import pytest

from tgdt.tasks import TaskStats, load_suite
from tgdt.tasks.phrasing import GRAMMARS, _v2_direction, _v2_intent, _v2_speed, varied_description

HELD_OUT = Path(__file__).parent / "data" / "free_form.yaml"
BENCHMARKS = ("cheetah_dir", "cheetah_vel", "ant_dir", "ml10", "ml45")


def _samples(benchmark, task, n, seed=0, **kwargs):
    suite, rng = load_suite(benchmark), np.random.default_rng(seed)
    return [varied_description(suite, task, TaskStats(200, -28.0), -95.4 + i % 7, rng, **kwargs) for i in range(n)]


# v1's sentences as they were before v2 was added (recorded runs depend on them)
V1_EXPECTED = {
    ("cheetah_vel", 23, 0): [
        "Hold a pace of roughly 1.8 meters per second going forward. Episodes last about 200 steps. The robot is a half-cheetah robot.",
        "Target velocity 6.5 km/h, forward. The return here is -94.4.",
        "Travel forward at one point eight metres per second. Good runs score around -28.0. This uses a half-cheetah robot.",
    ],
    ("cheetah_vel", 2, 5): [
        "It runs for 200 steps. This trajectory scored -95.4. This uses a half-cheetah robot. Target velocity 0.2 m/s, forward.",
        "Run forward at 0.23 m/s. Aim for a return of about -94.4. It runs for 200 steps.",
        "Go ahead, keeping the speed near 0.2 m/s. You control a half-cheetah robot. Target return: -93.4.",
    ],
    ("ant_dir", 6, 1): [
        "Heading: an angle of 15 degrees from the x-axis. This uses a four-legged ant robot. Target return: -95.4.",
        "Heading: an angle of 15 degrees from the x-axis. Typical return: -28.0. You control a four-legged ant robot.",
        "Run towards 15 degrees. The return here is -93.4. You control a four-legged ant robot.",
    ],
    ("cheetah_dir", 1, 2): [
        "Episodes last about 200 steps. Typical return: -28.0. The goal is to go backward as fast as possible.",
        "Go in reverse. Aim for a return of about -94.4.",
        "Keep moving in the negative x direction. The expected return is -28.0.",
    ],
    ("ml10", 11, 3): [
        "Work on rotating a dial by 180 degrees. Good runs score around -28.0. The robot is a Sawyer robot arm at a table.",
        "The robot arm should be rotating a dial by 180 degrees. You control a Sawyer robot arm at a table. "
        "Aim for a return of about -94.4.",
        "Goal: rotating a dial by 180 degrees. You control a Sawyer robot arm at a table.",
    ],
}
# sha256 over 200 v1 sentences of every test task of every benchmark (seed = task) and 200 at fine goal words
V1_DIGEST = "ef3b4a0c76e76ba446dbd64822fdc5e26d8cae48995f2fe125e91c2e8d98e7ea"


def test_v1_is_unchanged_and_the_default():
    for (benchmark, task, seed), expected in V1_EXPECTED.items():
        assert _samples(benchmark, task, 3, seed=seed) == expected
        assert _samples(benchmark, task, 3, seed=seed, grammar="v1") == expected
    h = hashlib.sha256()
    for benchmark in BENCHMARKS:
        suite = load_suite(benchmark)
        for task in suite.test_tasks:
            rng = np.random.default_rng(task)
            for i in range(200):
                h.update(varied_description(suite, task, TaskStats(200, -28.0), -95.4 + i % 7, rng).encode())
    fine, rng = load_suite("cheetah_vel").with_goal_words("fine"), np.random.default_rng(9)
    for i in range(200):
        h.update(varied_description(fine, 23, TaskStats(200, -28.0), -95.4 + i % 7, rng).encode())
    assert h.hexdigest() == V1_DIGEST


@pytest.mark.parametrize("bad", ["v3", "V2", "", None])
def test_an_unknown_grammar_is_refused_naming_the_choices(bad):
    assert GRAMMARS == ("v1", "v2")
    with pytest.raises(ValueError, match=r"unknown grammar .*; grammars: v1, v2") as err:
        _samples("cheetah_vel", 3, 1, grammar=bad)
    assert repr(bad) in str(err.value)


@pytest.mark.parametrize("benchmark,task", [("cheetah_vel", 12), ("ant_dir", 6), ("cheetah_dir", 0), ("ml10", 24), ("ml45", 36)])
def test_v2_is_repeatable_per_seed_and_not_v1(benchmark, task):
    a = _samples(benchmark, task, 50, seed=7, grammar="v2")
    assert a == _samples(benchmark, task, 50, seed=7, grammar="v2")
    assert a != _samples(benchmark, task, 50, seed=8, grammar="v2")
    v1 = set(_samples(benchmark, task, 500, seed=7))
    assert len(set(a) & v1) == 0
    assert all(isinstance(t, str) and t.strip() == t and t for t in a)


_UNIT_FAMILIES = {
    "m/s": r"\bm/s|m s\^-1|m s⁻¹|ms⁻¹|m·s⁻¹|ms-1|m/sec|\bm per sec|\b(metres?|meters?)\b( |/)(per|a|each|every|second)",
    "km/h": r"km/h|kph|km/hr|kmh|km per hour|km an hour|kilomet",
    "mph": r"mph|MPH|mi/h|miles/hr|miles? (per|an) hour",
    "words": r"\b(one|two|three|half|quarter|eighths?|point (zero|one|two|three|four|five|six|seven|eight|nine))\b",
}


def test_v2_varies_the_cheetah_vel_intent_widely_in_every_unit_family():
    suite, rng = load_suite("cheetah_vel"), np.random.default_rng(0)
    intents = [_v2_intent(suite, 12, rng, terse=i % 5 == 0) for i in range(2000)]  # 0.975 m/s
    assert len(set(intents)) > 500
    for family, pattern in _UNIT_FAMILIES.items():
        assert sum(bool(re.search(pattern, t)) for t in intents) > 50, family
    texts = _samples("cheetah_vel", 12, 2000, grammar="v2")
    assert len(set(texts)) > 1900
    for needle in ("~", "just under", "Could you", "Please", "?", "cm/s", "metres a second", "the half-cheetah", "the robot"):
        assert any(needle in t for t in texts), needle
    assert any(t[0].islower() for t in texts) and any(";" in t or " | " in t for t in texts)  # lower-case starts, notes
    assert any("return" not in t and "scor" not in t and "R =" not in t for t in texts)  # no return at all, sometimes
    assert any(t.startswith(("This run", "This trajectory", "Episodes", "Return", "Robot", "You control")) for t in texts)
    assert any(re.search(r"nine[ -]tenths|seven[ -]eighths", t) for t in intents)  # 0.975: fractions near it
    in_ms = [t for t in intents if not re.search(_UNIT_FAMILIES["km/h"] + "|" + _UNIT_FAMILIES["mph"] + "|cm|centim", t)]
    assert not any(re.search(r"and a half|quarter|two", t) for t in in_ms)  # and none far from it in m/s
    rng = np.random.default_rng(1)
    half = [_v2_intent(suite, 19, rng) for _ in range(1000)]  # 1.5 m/s
    assert any("one and a half" in t for t in half) and any("a metre and a half per second" in t for t in half)


def test_v2_varies_every_family():
    for benchmark, task in [("ant_dir", 23), ("cheetah_dir", 1), ("ml45", 41)]:
        texts = _samples(benchmark, task, 1000, grammar="v2")
        assert len(set(texts)) > 800, benchmark
        suite, rng = load_suite(benchmark), np.random.default_rng(1)
        intents = [_v2_intent(suite, task, rng, terse=i % 5 == 0) for i in range(1000)]
        assert len(set(intents)) > (100 if benchmark == "ml45" else 300), benchmark
        assert max(len(t.split()) for t in intents) < 30, benchmark
    ant = _samples("ant_dir", 23, 1000, grammar="v2")  # 51.8 degrees
    for needle in ("°", "bearing", "rad", "o'clock", "north-east", "NE", "of north"):
        assert any(needle in t for t in ant), needle
    back = _samples("cheetah_dir", 1, 500, grammar="v2")
    assert not any(re.search(r"forward|ahead|front|\+x", t) for t in back)
    assert any("reverse" in t for t in back) and any("other way" in t for t in back)
    ahead = _samples("cheetah_dir", 0, 500, grammar="v2")
    assert not any(re.search(r"backward|reverse|rear|-x|back up|tail|other way|opposite", t) for t in ahead)
    assert any("as fast as possible" in t for t in ahead) and any("fast" not in t and "speed" not in t for t in ahead)
    from tgdt.tasks.descriptions import task_intent
    from tgdt.tasks.phrasing import _imperative

    for benchmark in ("ml10", "ml45"):  # the intent's content stays: the suite's words, as a gerund or a command
        suite = load_suite(benchmark)
        for task in suite.task_ids:
            said = (task_intent(suite, task), _imperative(task_intent(suite, task)) or "\0")
            for text in _samples(benchmark, task, 40, grammar="v2"):
                assert said[0] in text.lower() or said[1] in text.lower(), (said, text)


# --- parsing the stated goal back ---------------------------------------------------------------

_ONES = {w: i for i, w in enumerate(["zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine"])}
_ONES["nought"] = 0
_TEENS = {w: 10 + i for i, w in enumerate(["ten", "eleven", "twelve", "thirteen", "fourteen", "fifteen", "sixteen",
                                            "seventeen", "eighteen", "nineteen"])}
_TENS = {w: 10 * i for i, w in enumerate(["", "", "twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety"])}
_FRACS = {"half": 2, "third": 3, "thirds": 3, "quarter": 4, "quarters": 4, "fifth": 5, "fifths": 5, "eighth": 8,
          "eighths": 8, "tenth": 10, "tenths": 10}
_NUMW = r"(?:zero|nought|one|two|three|four|five|six|seven|eight|nine|ten|eleven|twelve|thirteen|fourteen|fifteen|" \
        r"sixteen|seventeen|eighteen|nineteen|twenty|thirty|forty|fifty|sixty|seventy|eighty|ninety)"
_INTW = rf"{_NUMW}(?:[ -](?:{_NUMW}|hundred|and))*"
_DIGW = r"(?:zero|one|two|three|four|five|six|seven|eight|nine)"


def _int_words(text):
    total, n = 0, 0
    for w in re.split(r"[ -]+", text.strip()):
        if w in ("", "and"):
            continue
        if w == "hundred":
            n *= 100
        elif w in _ONES:
            n += _ONES[w]
        elif w in _TEENS:
            n += _TEENS[w]
        elif w in _TENS:
            n += _TENS[w]
        else:
            raise ValueError(w)
    return total + n


def _count(word):
    return 1 if word in ("a", "an") else _ONES[word]


def _number(text):
    """The first number stated in ``text``: digits, a fraction, or words."""
    text = re.sub(r"(?<=s)\^?-1\b", "", text)  # "m s^-1", "ms-1"
    if re.search(r"\ba (metre|meter) and a half\b", text):
        return 1.5
    m = re.search(r"(?<![\d.])(\d+) (\d+)/(\d+)", text)
    if m:
        return int(m[1]) + int(m[2]) / int(m[3])
    m = re.search(r"(?<![\d.])(\d+)/(\d+)", text)
    if m:
        return int(m[1]) / int(m[2])
    m = re.search(r"(\d*\.\d+|\d+)", text)
    if m:
        return float(m[1])
    m = re.search(rf"\b({_INTW})[ -]and[ -](a|an|one|two|three|four|five|seven|nine)[ -](\w+)", text)
    if m and m[3] in _FRACS:
        return _int_words(m[1]) + _count(m[2]) / _FRACS[m[3]]
    if re.search(r"\bhalf (of )?a\b", text):
        return 0.5
    m = re.search(r"\b(a|an|one|two|three|four|five|seven|nine)[ -](\w+) of a\b", text)
    if m and m[2] in _FRACS:
        return _count(m[1]) / _FRACS[m[2]]
    m = re.search(rf"(?:\b({_INTW}) )?\bpoint((?: {_DIGW})+)\b", text)
    if m:
        whole = _int_words(m[1]) if m[1] else 0
        return float(f"{whole}." + "".join(str(_ONES[w]) for w in m[2].split()))
    m = re.search(rf"\b({_INTW})\b", text)
    return float(_int_words(m[1]))


_SPEED_UNITS = [(r"km|kilomet|kph", 1 / 3.6), (r"mph|MPH|mi/h|miles|mile", 0.44704), (r"\bcm\b|centimet", 0.01), (r"", 1.0)]
_UNDER = r"under|below|less than|nearly|almost|not quite"
_OVER = r"over|above|more than"


def _stated_speed(phrase):
    """(stated m/s, the goal's side of it: "under", "over", "exact", "bare" or "hedged") of a goal phrase."""
    scale = next(s for pattern, s in _SPEED_UNITS if re.search(pattern, phrase))
    m = re.search(r"(\d*\.?\d+)(?: and |–| to )(\d*\.?\d+)", phrase)
    if m:  # a range: its middle, and the goal inside it
        return (float(m[1]) + float(m[2])) / 2 * scale, ("range", float(m[1]) * scale, float(m[2]) * scale)
    side = ("under" if re.search(_UNDER, phrase) else "over" if re.search(_OVER, phrase) else
            "exact" if phrase.startswith("exactly") else
            "hedged" if re.search(r"about|roughly|around|approx|close to|something like|more or less|~|≈|or so|"
                                  r"or thereabouts", phrase) else "bare")
    return _number(phrase) * scale, side


@pytest.mark.parametrize("fine", [False, True])
def test_every_v2_speed_states_the_goal_truly(fine):
    suite = load_suite("cheetah_vel").with_goal_words("fine" if fine else "paper")
    rng, seen = np.random.default_rng(11), {"km": 0, "mph": 0, "words": 0, "fraction": 0, "under": 0, "over": 0, "range": 0}
    for task in suite.task_ids:
        v = suite.parameters[task]
        tol, bare_tol = (0.03, 0.005) if fine else (max(0.1, 0.05 * v), 0.05)
        for _ in range(150):
            phrase, bare = _v2_speed(v, fine, rng)
            stated, side = _stated_speed(phrase)
            err = stated - v
            assert stated > 0 and abs(err) <= tol + 1e-9, (v, phrase, stated)
            if side == "under":
                assert v < stated + 1e-9, (v, phrase)
            elif side == "over":
                assert v > stated - 1e-9, (v, phrase)
            elif side == "exact":
                assert abs(err) < 1e-9, (v, phrase)
            elif side == "bare":
                assert bare and abs(err) <= bare_tol + 1e-9, (v, phrase)
            elif isinstance(side, tuple):
                assert side[1] - 1e-9 <= v <= side[2] + 1e-9, (v, phrase)
            seen["km"] += bool(re.search("km|kilomet|kph", phrase))
            seen["mph"] += bool(re.search("mph|MPH|mi/h|mile", phrase))
            seen["words"] += not re.search(r"\d", phrase)
            seen["fraction"] += bool(re.search(r"half|quarter|third|fifth|eighth|tenth|\d/\d", phrase))
            seen["under"] += side == "under"
            seen["over"] += side == "over"
            seen["range"] += isinstance(side, tuple)
    assert all(n > 20 for n in seen.values()), seen


def test_v2_speed_conversions_are_exact_up_to_rounding():
    rng = np.random.default_rng(3)
    for v in (0.075, 0.975, 1.5, 2.325, 3.0):
        phrases = {_v2_speed(v, False, rng)[0] for _ in range(3000)}
        assert f"{v * 3.6:.1f} km/h" in phrases or f"{round(v * 3.6, 2):g} km/h" in phrases, v
        mph = [p for p in phrases if re.fullmatch(r"\d+\.\d\d mph", p)]
        assert mph and all(abs(float(p.split()[0]) - v * 2.2369363) <= 0.005 + 1e-9 for p in mph), (v, mph)
    assert "1.5 m/s" in {_v2_speed(1.5, False, rng)[0] for _ in range(500)}
    eighths = {_v2_speed(0.375, False, rng)[0] for _ in range(3000)}
    assert any(re.match(r"three[ -]eighths of a (metre|meter)", p) for p in eighths) and any("3/8" in p for p in eighths)


_COMPASS = {"east": 0, "north-east": 45, "north": 90, "north-west": 135, "west": 180, "south-west": 225, "south": 270,
            "south-east": 315, "east-north-east": 22.5, "north-north-east": 67.5, "north-north-west": 112.5,
            "west-north-west": 157.5, "west-south-west": 202.5, "south-south-west": 247.5, "south-south-east": 292.5,
            "east-south-east": 337.5}
_ABBREV = {"".join(p[0].upper() for p in k.split("-")): a for k, a in _COMPASS.items()}
_NOTES = [" (0 = east, 90 = north)", " (12 o'clock being north)", ", with 12 o'clock as north", " on a north-up clock face",
          " (north is 12)", " if 12 is north"]


def _compass_angle(word):
    w = word.strip().lower().replace(" ", "-")
    w = {"northeast": "north-east", "northwest": "north-west", "southeast": "south-east", "southwest": "south-west"}.get(w, w)
    w = re.sub(r"^(north|south|east|west)-(north|south)(east|west)$", r"\1-\2-\3", w)  # north-northeast
    if w in _COMPASS:
        return _COMPASS[w]
    return _ABBREV[word.strip()]


def _circ(a, b):
    x = abs(a - b) % 360
    return min(x, 360 - x)


def _stated_direction(noun):
    """(stated angle in degrees anticlockwise from east, tolerance) of an Ant-dir goal noun."""
    for note in _NOTES:
        noun = noun.replace(note, "")
    m = re.fullmatch(r"(.*) \((.*)\)", noun)
    if m and "clockwise from north" not in m[2]:  # "north-east (about 50°)": both parts must hold
        (a, ta), (b, tb) = _stated_direction(m[1]), _stated_direction(m[2])
        assert _circ(a, b) <= ta + tb
        return a, ta
    if "o'clock" in noun:
        hour = re.search(r"(\w+) o'clock", noun)[1]
        return 90 - 30 * (int(hour) if hour.isdigit() else _int_words(hour)), 10
    quadrant = re.search(r"\b([NS]) ?(\d+)° ?([EW])\b", noun)
    if quadrant:
        m = int(quadrant[2])
        b = {("N", "E"): m, ("S", "E"): 180 - m, ("S", "W"): 180 + m, ("N", "W"): 360 - m}[(quadrant[1], quadrant[3])]
        return 90 - b, 1
    if re.search(r"bearing|heading|clockwise from north", noun):
        return 90 - _number(noun), 10
    if re.search(r"π|pi\b", noun):
        m = re.search(r"(\d+|(?:two|three|four|five|seven|eleven) )?(?:π|pi)(?:/(\d+)| over (\w+))?", noun)
        num = m[1].strip() if m[1] else ""
        num = 1 if not num else int(num) if num.isdigit() else _int_words(num)
        den = m[2] or m[3] or "1"
        den = int(den) if den.isdigit() else _int_words(den)
        return math.degrees(num * math.pi / den), 10
    sign = -1 if re.search(r"(^|[^\w])(-|minus )\d|clockwise from east|clockwise from the x-axis|CW from", noun) and \
        "anticlockwise" not in noun and "counter" not in noun and "CCW" not in noun else 1
    if "rad" in noun:
        return sign * math.degrees(_number(noun)), 10
    m = re.search(r"(north|south|east|west|[NSEW]) of (north|south|east|west|[NSEW])\b", noun)
    if m:
        base, toward = (_compass_angle(x) for x in (m[2], m[1]))
        turn = 1 if _circ(base + 90, toward) < 1 else -1
        if re.search(r"\d|degrees", noun):
            return base + turn * _number(noun), 10
        return base + turn * 7.5, 8  # "a little north of east"
    m = re.search(r"between (\S+) and (\S+)", noun)
    if m:
        a, b = (_compass_angle(x) for x in (m[1], m[2]))
        return (a + b) / 2 if abs(a - b) < 180 else (a + b + 360) / 2, 8
    if re.search(r"\d|degrees", noun):
        return sign * _number(noun), 10
    axis = re.search(r"(\+|-|positive |negative )(x|y)\b", noun)
    if axis:
        return {("+", "x"): 0, ("positive ", "x"): 0, ("+", "y"): 90, ("positive ", "y"): 90, ("-", "x"): 180,
                ("negative ", "x"): 180, ("-", "y"): 270, ("negative ", "y"): 270}[(axis[1], axis[2])], 5
    word = re.sub(rf"^({_DIRECTION_HEDGES}) ", "", noun)
    word = re.sub(r"^(the|due) |(-ish|, roughly|erly direction|wards)$", "", word)
    return _compass_angle(word), 10


_DIRECTION_HEDGES = "roughly|more or less|approximately|about|mostly|pretty much|generally"
_PREPOSITIONS = r"at an angle of|in the direction of|in a direction|at|towards the|towards|along the|along|to the|on|" \
                r"following|in the|in a"


def _adverbial_noun(adv):
    """ "roughly towards the north-east" -> "north-east": what an adverbial says, to parse as a noun."""
    return re.sub(rf"^(?:(?:{_DIRECTION_HEDGES}) )?(?:(?:{_PREPOSITIONS}) )?", "", adv)


@pytest.mark.parametrize("fine", [False, True])
def test_every_v2_direction_is_within_ten_degrees_of_the_goal(fine):
    suite = load_suite("ant_dir")
    rng, kinds = np.random.default_rng(5), set()
    tol = 3 if fine else 10
    for task in suite.task_ids:
        goal = math.degrees(suite.parameters[task]) % 360
        for _ in range(120):
            adv, noun = _v2_direction(suite.parameters[task], fine, rng)
            stated, allowed = _stated_direction(noun)
            assert _circ(stated, goal) <= min(allowed, tol) + 0.51, (goal, noun, stated)
            said, allowed = _stated_direction(_adverbial_noun(adv))
            assert _circ(said, goal) <= min(allowed, tol) + 0.51, (goal, adv, said)
            if re.search(_UNDER, noun) and not re.search(r"bearing|clockwise|-|minus| of |\(", noun):
                assert _circ(stated, goal) < 0.5 or (stated - goal) % 360 < 180, (goal, noun)  # the goal is below it
            kinds.add(re.sub(r"[\d.]+", "#", noun.split()[-1]))
    assert len(kinds) > 30


def test_v2_never_writes_a_held_out_phrasing():
    """The held-out set is read here only to compare; a failure names where, never the sentence."""
    from omegaconf import OmegaConf

    held = OmegaConf.to_container(OmegaConf.load(HELD_OUT))
    generated = set()
    for benchmark in BENCHMARKS:
        suite = load_suite(benchmark)
        for task in suite.test_tasks:
            generated.update(_samples(benchmark, task, 1000, seed=100 + task, grammar="v2"))
            generated.update(_samples(benchmark, task, 300, seed=200 + task, grammar="v2", returns=False))  # data.return_free
            rng = np.random.default_rng(task)
            generated.update(_v2_intent(suite, task, rng, terse=i % 3 == 0) for i in range(1000))
    sentences = {s.strip().rstrip(".").lower() for t in generated for s in re.split(r"(?<=[.?!;|])\s+", t)}
    whole = {t.lower() for t in generated}
    hits = [(benchmark, task, i) for benchmark, tasks in held.items() for task, texts in tasks.items()
            for i, text in enumerate(texts) if text.lower() in whole or text.strip().rstrip(".").lower() in sentences]
    assert not hits, f"{len(hits)} held-out phrasings (benchmark, task, index) written by grammar v2: {hits}"

"""Templated task descriptions: exact text, determinism, returns, and no test-task leakage."""

import inspect
import math

import metaworld.env_dict
import pytest

from tgdt.tasks import (
    TaskDescription,
    TaskStats,
    as_text,
    describe_test_task,
    describe_trajectory,
    infer_task_stats,
    load_suite,
    load_task_stats,
    task_intent,
)
from tgdt.tasks.descriptions import _angular_distance, _metaworld_intents


def _train_stats(suite, expected_return=lambda t: -10.0 * t, length=200.0):
    return {t: TaskStats(episode_length=length, expected_return=expected_return(t)) for t in suite.train_tasks}


def test_training_description_fills_the_template_exactly():
    suite = load_suite("cheetah_vel")
    text = describe_trajectory(suite, 30, TaskStats(200, -52.04), trajectory_return=-61.25).text
    assert text == (
        "This is the Cheetah-vel task, which targets running forward while maintaining a velocity of around "
        "2.3 m/s. Its corresponding environment is " + suite.text.environment + ". Good demonstrations "
        "typically have an episode length of 200, and yield an expected return of -52.0. "
        "This demonstration yields a return of -61.3."
    )


def test_descriptions_are_deterministic_and_carry_the_trajectory_return():
    suite = load_suite("ant_dir")
    stats = TaskStats(187.4, 412.0)
    a = describe_trajectory(suite, 5, stats, 398.26).text
    assert a == describe_trajectory(suite, 5, stats, 398.26).text
    assert a.endswith("This demonstration yields a return of 398.3.")
    assert "episode length of 187," in a
    assert a != describe_trajectory(suite, 5, stats, 120.0).text


@pytest.mark.parametrize(
    "suite_name, task, words",
    [
        ("cheetah_dir", 0, "running forward as fast as possible"),
        ("cheetah_dir", 1, "running backward as fast as possible"),
        ("cheetah_vel", 0, "around 0.1 m/s"),  # 0.075
        ("cheetah_vel", 29, "around 2.3 m/s"),  # 2.25: half up, where float round() gives 2.2
        ("cheetah_vel", 30, "around 2.3 m/s"),  # 2.325
        ("cheetah_vel", 39, "around 3.0 m/s"),
        ("ant_dir", 0, "around 70 degrees"),  # 1.2034 rad = 68.95 degrees
        ("ant_dir", 40, "around 345 degrees"),  # 6.0368 rad = 345.9 degrees
        ("ml10", 19, "opening a drawer"),
    ],
)
def test_intent_says_the_goal_as_a_person_would(suite_name, task, words):
    assert words in task_intent(load_suite(suite_name), task)


def test_every_mt50_task_has_an_intent():
    intents = _metaworld_intents()
    assert set(intents) == set(metaworld.env_dict.ALL_V3_ENVIRONMENTS)
    assert len(set(intents.values())) == 50  # no two tasks read alike


def test_test_description_interpolates_the_neighbouring_training_tasks():
    suite = load_suite("cheetah_vel")  # test task 2 (0.225 m/s) sits between train tasks 1 and 3
    stats = _train_stats(suite)
    inferred = infer_task_stats(suite, 2, stats)
    assert inferred.expected_return == pytest.approx((-10.0 + -30.0) / 2)
    description = describe_test_task(suite, 2, stats)
    assert description.expected_return == description.trajectory_return == pytest.approx(-20.0)
    assert "expected return of -20.0. This demonstration yields a return of -20.0." in description.text


def test_ant_dir_interpolates_by_angle():
    suite = load_suite("ant_dir")
    stats = _train_stats(suite, expected_return=lambda t: float(t))
    # test task 6 (0.2454 rad): nearest training tasks are 49 (0.1832) and 12 (0.3217)
    d49, d12 = 0.2454 - 0.1832, 0.3217 - 0.2454
    expected = (49 / d49 + 12 / d12) / (1 / d49 + 1 / d12)
    assert infer_task_stats(suite, 6, stats).expected_return == pytest.approx(expected)


def test_angular_distance_wraps_around_the_circle():
    assert _angular_distance(0.1, 2 * math.pi - 0.1) == pytest.approx(0.2)
    assert _angular_distance(6.0368, 0.1832) == pytest.approx(2 * math.pi - 6.0368 + 0.1832)
    assert _angular_distance(1.0, 4.0) == pytest.approx(3.0)


def test_cheetah_dir_test_tasks_use_their_own_training_statistics():
    suite = load_suite("cheetah_dir")  # Table 5: train = test
    stats = {0: TaskStats(200, 650.0), 1: TaskStats(200, 1100.0)}
    assert describe_test_task(suite, 1, stats).expected_return == 1100.0


def test_metaworld_test_statistics_average_the_training_tasks():
    suite = load_suite("ml10")
    stats = _train_stats(suite, expected_return=lambda t: float(t))
    assert infer_task_stats(suite, 11, stats).expected_return == pytest.approx(sum(suite.train_tasks) / 10)


@pytest.mark.parametrize("suite_name, leaked_task", [("cheetah_vel", 2), ("ant_dir", 41), ("ml10", 24)])
def test_test_task_statistics_are_refused(suite_name, leaked_task):
    suite = load_suite(suite_name)
    stats = {**_train_stats(suite), leaked_task: TaskStats(200, 1.0)}
    with pytest.raises(ValueError, match=rf"statistics given for task\(s\) \[{leaked_task}\].*training-task statistics"):
        describe_test_task(suite, suite.test_tasks[0], stats)


def test_test_description_takes_nothing_but_training_statistics():
    # By construction: the only data a test description can see is the training-statistics mapping.
    assert list(inspect.signature(describe_test_task).parameters) == ["suite", "task", "train_stats"]


def test_test_description_refuses_a_training_only_task():
    suite = load_suite("cheetah_vel")
    with pytest.raises(ValueError, match="task 3 is not a test task of 'cheetah_vel'"):
        describe_test_task(suite, 3, _train_stats(suite))


def test_free_form_text_is_accepted_wherever_a_description_is():
    assert as_text("  Run backwards, slowly.  ") == "Run backwards, slowly."
    templated = describe_trajectory(load_suite("cheetah_dir"), 0, TaskStats(200, 600), 580)
    assert isinstance(templated, TaskDescription) and as_text(templated) == templated.text
    with pytest.raises(ValueError, match="non-empty text"):
        as_text("   ")


def test_task_stats_from_episodes():
    stats = TaskStats.from_episodes([10.0, 20.0, 60.0], [200, 150, 100])
    assert (stats.expected_return, stats.episode_length) == (30.0, 150.0)
    with pytest.raises(ValueError):
        TaskStats.from_episodes([1.0], [])


def test_stats_file_round_trip_and_leak_guard(tmp_path):
    suite = load_suite("cheetah_vel")
    path = tmp_path / "stats.json"
    path.write_text('{"benchmark": "cheetah_vel", "tasks": {"1": {"episode_length": 200, "expected_return": -40}}}')
    assert load_task_stats(path, suite) == {1: TaskStats(200.0, -40.0)}
    path.write_text('{"benchmark": "cheetah_vel", "tasks": {"7": {"episode_length": 200, "expected_return": -40}}}')
    with pytest.raises(ValueError, match="not training tasks"):
        load_task_stats(path, suite)
    with pytest.raises(ValueError, match="not 'ant_dir'"):
        load_task_stats(path, load_suite("ant_dir"))


@pytest.mark.parametrize("benchmark", ["cheetah_vel", "ant_dir"])
def test_fine_goal_words_tell_every_task_apart_where_the_papers_rounding_does_not(benchmark):
    from tgdt.tasks import task_intent

    suite = load_suite(benchmark)
    paper = [task_intent(suite, t) for t in suite.task_ids]
    fine = [task_intent(suite.with_goal_words("fine"), t) for t in suite.task_ids]
    assert len(set(paper)) < len(set(fine))  # e.g. 0.15 and 0.225 m/s both read "around 0.2 m/s"
    for a in suite.task_ids:  # fine words are shared only by goals less than 1 degree apart (Ant-dir has 3 pairs)
        for b in suite.task_ids:
            if a < b and fine[a] == fine[b]:
                assert benchmark == "ant_dir" and abs(math.degrees(suite.parameters[a] - suite.parameters[b])) < 1
    assert suite.goal_words == "paper" and load_suite(benchmark).goal_words == "paper"  # the default, untouched
    with pytest.raises(ValueError, match="goal_words must be one of paper, fine, got 'exact'"):
        suite.with_goal_words("exact")


def test_text_shortcut_swaps_one_kind_of_figure_and_keeps_the_other():
    """scripts/text_shortcut.py's counterfactual texts: the speed swapped keeps the return figures, the
    returns swapped keep the speed; every task gets a partner other than itself; a text that is not the
    template is refused."""
    import sys
    from pathlib import Path
    from types import SimpleNamespace

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    import text_shortcut

    suite = load_suite("cheetah_vel")
    stats = _train_stats(suite, expected_return=lambda t: -3.0 * t - 1.5)
    tasks = [SimpleNamespace(task=t, description=describe_test_task(suite, t, stats).text) for t in suite.test_tasks]
    texts, partner = text_shortcut.conditions(tasks)
    assert all(p != j for j, p in enumerate(partner)) and sorted(partner) == list(range(len(tasks)))
    speed, returns = text_shortcut.SPEED.findall, text_shortcut.RETURN.findall
    for j, p in enumerate(partner):
        own, other = tasks[j].description, tasks[p].description
        assert speed(other) != speed(own) and returns(other) != returns(own)
        assert speed(texts["speed swapped"][j]) == speed(other) and returns(texts["speed swapped"][j]) == returns(own)
        assert speed(texts["returns swapped"][j]) == speed(own) and returns(texts["returns swapped"][j]) == returns(other)
        assert texts["as written"][j] == own
    with pytest.raises(SystemExit, match="does not read as the paper's template"):
        text_shortcut.swapped("Run at 1.5 m/s please.", tasks[0].description, text_shortcut.SPEED)

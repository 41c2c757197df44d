"""The task tables and train/test splits, as the issue tracker and the paper's Table 5 give them."""

import math

import metaworld.env_dict
import pytest

from tgdt.tasks import available_suites, load_suite

ANT_DIR_ANGLES = [float(x) for x in """
1.2034 0.4266 4.9448 4.1239 4.0057 3.6166 0.2454 2.2482 5.9419 0.3773
5.4289 5.5122 0.3217 4.0993 3.4668 3.7543 3.0381 1.7781 1.8707 3.5281
2.4884 4.9556 2.6294 0.9042 0.9482 0.3471 4.5116 1.8367 1.2489 5.2236
3.5688 0.5174 3.4243 0.9988 4.2522 0.7444 2.7960 5.5794 5.0094 0.4271
6.0368 4.1419 4.5162 4.6720 5.5778 0.8416 4.8819 5.2653 5.2107 0.1832""".split()]


def test_every_shipped_suite_loads():
    assert set(available_suites()) == {
        "cheetah_dir", "cheetah_vel", "ant_dir", "ml10", "ml45", "ml10_official", "ml45_official",
    }
    for name in available_suites():
        suite = load_suite(name)
        assert suite.name == name
        assert suite.episode_length == 200
        assert set(suite.train_tasks) <= set(suite.task_ids)
        assert set(suite.test_tasks) <= set(suite.task_ids)


def test_cheetah_dir_table():
    suite = load_suite("cheetah_dir")
    assert dict(suite.parameters) == {0: 1, 1: -1}
    assert suite.train_tasks == suite.test_tasks == (0, 1)
    assert suite.split_of(0) == "train+test"


def test_cheetah_vel_table():
    suite = load_suite("cheetah_vel")
    assert suite.task_ids == tuple(range(40))
    for i in range(40):
        assert suite.parameters[i] == pytest.approx(0.075 * (i + 1), abs=1e-12)
    assert suite.test_tasks == (2, 7, 15, 23, 26)
    assert suite.train_tasks == tuple(i for i in range(40) if i not in (2, 7, 15, 23, 26))
    assert suite.split_of(7) == "test" and suite.split_of(8) == "train"


def test_ant_dir_table():
    suite = load_suite("ant_dir")
    assert [suite.parameters[i] for i in range(50)] == ANT_DIR_ANGLES
    assert all(0 <= a < 2 * math.pi for a in ANT_DIR_ANGLES)
    assert suite.test_tasks == (6, 17, 23, 30, 41)
    assert len(suite.train_tasks) == 45 and not set(suite.train_tasks) & set(suite.test_tasks)


def test_metaworld_suites_index_mt50_in_library_order():
    names = list(metaworld.env_dict.ALL_V3_ENVIRONMENTS)
    ml10 = load_suite("ml10")
    assert ml10.train_tasks == (0, 9, 19, 29, 33, 36, 39, 40, 48, 49)
    assert ml10.test_tasks == (11, 24, 41)
    assert [ml10.parameters[t] for t in ml10.test_tasks] == ["dial-turn-v3", "handle-press-v3", "push-wall-v3"]
    assert ml10.task_ids == tuple(sorted(ml10.train_tasks + ml10.test_tasks))

    ml45 = load_suite("ml45")
    assert ml45.test_tasks == (11, 17, 25, 36, 41)
    assert ml45.train_tasks == tuple(i for i in range(50) if i not in (11, 17, 25, 36, 41))
    assert all(ml45.parameters[t] == names[t] for t in ml45.task_ids)


@pytest.mark.parametrize("suite_name, benchmark", [("ml10_official", "ML10_V3"), ("ml45_official", "ML45_V3")])
def test_official_metaworld_splits(suite_name, benchmark):
    suite = load_suite(suite_name)
    official = getattr(metaworld.env_dict, benchmark)
    assert {suite.parameters[t] for t in suite.train_tasks} == set(official["train"])
    assert {suite.parameters[t] for t in suite.test_tasks} == set(official["test"])


def test_unknown_benchmark_is_a_one_line_error_listing_choices():
    with pytest.raises(ValueError) as err:
        load_suite("cheetah_speed")
    message = str(err.value)
    assert "\n" not in message and "'cheetah_speed'" in message
    assert "cheetah_vel" in message and "ml45" in message


@pytest.mark.parametrize("bad_task", [40, -1, "3", 2.0, True])
def test_unknown_task_is_a_one_line_error(bad_task):
    with pytest.raises(ValueError) as err:
        load_suite("cheetah_vel").check_task(bad_task)
    message = str(err.value)
    assert "\n" not in message and repr(bad_task) in message and "0-39" in message


def test_unknown_metaworld_task_lists_the_suite_tasks():
    with pytest.raises(ValueError, match="tasks: 0, 9, 11, 19"):
        load_suite("ml10").check_task(1)  # an MT50 task, but not one of ml10's


def test_validation_split_holds_out_training_tasks_only():
    suite = load_suite("cheetah_vel")
    val = suite.validation_split([4, 13])
    assert val.test_tasks == (4, 13) and 4 not in val.train_tasks and len(val.train_tasks) == len(suite.train_tasks) - 2
    assert not set(suite.test_tasks) & set(val.train_tasks)
    cheetah_dir = load_suite("cheetah_dir").validation_split([0])  # train = test there: train on the other one
    assert cheetah_dir.train_tasks == (1,) and cheetah_dir.test_tasks == (0,)
    for bad in ([2], [0, 1, 3, 4, 5, 6, 8, 9, 10, 11, 12, 13, 14, 16, 17, 18, 19, 20, 21, 22, 24, 25, 27, 28, 29, 30,
                      31, 32, 33, 34, 35, 36, 37, 38, 39]):
        with pytest.raises(ValueError):
            suite.validation_split(bad)

"""The Meta-World environment: gymnasium API, the goal hidden as in Meta-World's ML benchmarks, experts."""

import warnings

import gymnasium
import metaworld
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import tgdt.envs  # noqa: F401
from tgdt.envs.meta_world import GOAL_SLICE, ScriptedExpert
from tgdt.tasks import load_suite

EXPECTED_WARNINGS = (
    "observation space minimum value is -infinity",
    "observation space maximum value is infinity",
    "maximum and minimum values are equal",  # the hidden goal's bounds are [0, 0], as in Meta-World's ML envs
)


@pytest.mark.parametrize("suite_name", ["ml10", "ml45", "ml10_official", "ml45_official"])
def test_check_env_one_task_per_suite(suite_name):
    suite = load_suite(suite_name)
    env = suite.make_env(suite.train_tasks[0])
    assert env.observation_space.shape == (39,) and env.action_space.shape == (4,)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    unexpected = [str(w.message) for w in caught if not any(e in str(w.message) for e in EXPECTED_WARNINGS)]
    assert not unexpected


def test_observation_is_metaworlds_own_goal_hidden_observation():
    # The reference: metaworld's own ML1 environment with its goal-hidden task, stepped with the same actions.
    name, goal = "push-v3", 3
    benchmark = metaworld.ML1(name, seed=0)
    reference = benchmark.train_classes[name]()
    reference.set_task(benchmark.train_tasks[goal])
    env = gymnasium.make("tgdt/MetaWorld-v0", task=40, goal=goal)  # MT50 index 40 is push-v3
    assert env.unwrapped.task_name == name

    ref_obs, _ = reference.reset()
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs, ref_obs)
    rng = np.random.default_rng(0)
    for _ in range(25):
        action = rng.uniform(-1, 1, size=4).astype(np.float32)
        ref_obs, ref_reward, *_ = reference.step(action)
        obs, reward, *_ = env.step(action)
        np.testing.assert_array_equal(obs, ref_obs)
        assert reward == ref_reward
    assert np.all(obs[GOAL_SLICE] == 0)


def test_privileged_observation_restores_the_goal_for_the_expert_only():
    env = gymnasium.make("tgdt/MetaWorld-v0", task=19, goal=2)  # drawer-open
    obs, _ = env.reset(seed=0)
    privileged = env.unwrapped.privileged_observation()
    assert np.all(obs[GOAL_SLICE] == 0) and np.any(privileged[GOAL_SLICE] != 0)
    np.testing.assert_array_equal(np.delete(obs, GOAL_SLICE), np.delete(privileged, GOAL_SLICE))


def test_goal_variations_differ_and_switch_on_reset():
    env = gymnasium.make("tgdt/MetaWorld-v0", task=40, goal=0)
    env.reset(seed=0)
    goal_0 = env.unwrapped.privileged_observation()[GOAL_SLICE]
    _, info = env.reset(seed=0, options={"goal": 7})
    assert info["goal"] == 7
    assert not np.array_equal(goal_0, env.unwrapped.privileged_observation()[GOAL_SLICE])
    with pytest.raises(ValueError, match=r"goal 50 is not a goal variation of push-v3; goals: 0-49"):
        env.reset(options={"goal": 50})


def test_bad_task_is_a_clear_error():
    with pytest.raises(ValueError, match=r"Meta-World task 50 is not an MT50 index; tasks: 0-49"):
        gymnasium.make("tgdt/MetaWorld-v0", task=50)


def test_episode_is_200_steps_and_records_success_every_step():
    env = gymnasium.make("tgdt/MetaWorld-v0", task=40)
    env.reset(seed=0)
    steps = 0
    while True:
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        steps += 1
        assert info["success"] in (0.0, 1.0)
        if terminated or truncated:
            break
    assert (steps, terminated, truncated) == (200, False, True)


def test_same_seed_same_rollout():
    def rollout(seed):
        env = gymnasium.make("tgdt/MetaWorld-v0", task=40, goal=1)
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        return np.array([obs] + [env.step(env.action_space.sample())[0] for _ in range(40)])

    np.testing.assert_array_equal(rollout(5), rollout(5))
    assert not np.array_equal(rollout(5), rollout(6))


def test_scripted_expert_solves_a_task_from_the_privileged_observation():
    env = gymnasium.make("tgdt/MetaWorld-v0", task=40, goal=0)  # push-v3
    expert = ScriptedExpert(40)
    env.reset(seed=0)
    successes = []
    for _ in range(200):
        _, _, _, _, info = env.step(expert(env.unwrapped.privileged_observation()))
        successes.append(info["success"])
    assert max(successes) == 1.0

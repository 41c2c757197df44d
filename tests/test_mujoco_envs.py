"""MuJoCo task families: the gymnasium API, reward formulas against the simulator state, termination, seeding."""

import pickle
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import tgdt.envs  # noqa: F401  (registers the ids)
from tgdt.tasks import load_suite

FAMILIES = {"cheetah_dir": "tgdt/CheetahDir-v0", "cheetah_vel": "tgdt/CheetahVel-v0", "ant_dir": "tgdt/AntDir-v0"}
# gymnasium's own MuJoCo envs draw these from check_env too: unbounded observations are intended.
EXPECTED_WARNINGS = ("observation space minimum value is -infinity", "observation space maximum value is infinity")


def _all_tasks():
    return [(fam, task) for fam in FAMILIES for task in load_suite(fam).task_ids]


@pytest.mark.parametrize("family, task", _all_tasks())
def test_check_env_every_task(family, task):
    env = gymnasium.make(FAMILIES[family], task=task)
    assert env.spec.max_episode_steps == 200
    assert env.unwrapped.task == task
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    unexpected = [str(w.message) for w in caught if not any(e in str(w.message) for e in EXPECTED_WARNINGS)]
    assert not unexpected
    env.close()


def _dt(env) -> float:
    # Independent of env.dt: the model's timestep times the frame skip of the Prompt-DT definition (5).
    return env.unwrapped.model.opt.timestep * 5


@pytest.mark.parametrize("task", [0, 1])
def test_cheetah_dir_reward(task):
    env = gymnasium.make("tgdt/CheetahDir-v0", task=task)
    env.reset(seed=task)
    direction = [1.0, -1.0][task]
    rng = np.random.default_rng(0)
    for _ in range(30):
        action = rng.uniform(-1, 1, size=6)
        x_before = env.unwrapped.data.qpos[0]
        _, reward, terminated, truncated, _ = env.step(action)
        velocity = (env.unwrapped.data.qpos[0] - x_before) / _dt(env)
        assert reward == pytest.approx(direction * velocity - 0.05 * np.sum(action**2), abs=1e-9)
        assert not terminated and not truncated


@pytest.mark.parametrize("task", [0, 2, 39])
def test_cheetah_vel_reward(task):
    env = gymnasium.make("tgdt/CheetahVel-v0", task=task)
    env.reset(seed=task)
    goal = 0.075 * (task + 1)
    rng = np.random.default_rng(1)
    for _ in range(30):
        action = rng.uniform(-1, 1, size=6)
        x_before = env.unwrapped.data.qpos[0]
        _, reward, terminated, _, _ = env.step(action)
        velocity = (env.unwrapped.data.qpos[0] - x_before) / _dt(env)
        assert reward == pytest.approx(-abs(velocity - goal) - 0.05 * np.sum(action**2), abs=1e-9)
        assert not terminated


@pytest.mark.parametrize("task", [0, 6, 41])
def test_ant_dir_reward(task):
    env = gymnasium.make("tgdt/AntDir-v0", task=task)
    obs, _ = env.reset(seed=task)
    assert obs.shape == (27,)
    angle = load_suite("ant_dir").parameters[task]
    rng = np.random.default_rng(2)
    steps = 0
    for _ in range(40):
        action = rng.uniform(-1, 1, size=8)
        xy_before = env.unwrapped.data.qpos[:2].copy()  # the free joint's position is the torso's
        obs, reward, terminated, _, _ = env.step(action)
        velocity = (env.unwrapped.data.qpos[:2] - xy_before) / _dt(env)
        forward = velocity[0] * np.cos(angle) + velocity[1] * np.sin(angle)
        contact = 5e-4 * np.sum(np.clip(env.unwrapped.data.cfrc_ext, -1, 1) ** 2)
        assert reward == pytest.approx(forward - 0.5 * np.sum(action**2) - contact + 1.0, abs=1e-9)
        np.testing.assert_array_equal(obs, np.concatenate([env.unwrapped.data.qpos[2:], env.unwrapped.data.qvel]))
        steps += 1
        if terminated:
            break
    assert steps >= 10


def test_ant_contact_cost_is_live():
    # MuJoCo computes cfrc_ext only after mj_rnePostConstraint; a silently zero contact cost would
    # make the reward formula test above vacuous for that term.
    env = gymnasium.make("tgdt/AntDir-v0", task=0)
    env.reset(seed=0)
    costs = [env.step(env.action_space.sample())[4]["reward_contact"] for _ in range(20)]
    assert min(costs) < 0


@pytest.mark.parametrize("z, should_terminate", [(0.55, False), (1.2, True)])
def test_ant_dir_terminates_outside_the_healthy_height(z, should_terminate):
    env = gymnasium.make("tgdt/AntDir-v0", task=3)
    env.reset(seed=0)
    ant = env.unwrapped
    qpos, qvel = ant.data.qpos.copy(), np.zeros_like(ant.data.qvel)
    qpos[2] = z
    ant.set_state(qpos, qvel)
    _, _, terminated, _, _ = env.step(np.zeros(8))
    assert terminated == should_terminate


def test_ant_dir_terminates_exactly_when_the_torso_leaves_the_healthy_height():
    # Random actions topple or bounce the ant within an episode or two; every step before the
    # termination has the torso in [0.2, 1.0], the terminating step has it outside.
    env = gymnasium.make("tgdt/AntDir-v0", task=3)
    env.action_space.seed(0)
    terminations = 0
    for seed in range(4):
        env.reset(seed=seed)
        while True:
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            z = env.unwrapped.data.qpos[2]
            assert terminated == (not 0.2 <= z <= 1.0)
            if terminated or truncated:
                terminations += terminated
                break
    assert terminations >= 1


def test_ant_dir_terminates_on_a_non_finite_state():
    env = gymnasium.make("tgdt/AntDir-v0", task=3)
    env.reset(seed=0)
    env.unwrapped.data.qvel[0] = np.nan  # MuJoCo resets a diverged simulation; the check must see it first
    assert not env.unwrapped.is_healthy


@pytest.mark.parametrize("env_id", list(FAMILIES.values()))
def test_episodes_last_200_steps(env_id):
    env = gymnasium.make(env_id, task=1)
    env.reset(seed=0)
    steps = 0
    while True:
        steps += 1
        # zero actions keep the ant standing, so a 200-step Ant-dir episode is reachable
        _, _, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape))
        if terminated or truncated:
            break
    assert (steps, truncated) == (200, True)


def _rollout(env_id: str, task: int, seed: int, steps: int = 50):
    env = gymnasium.make(env_id, task=task)
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    observations, rewards = [obs], []
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.array(observations), np.array(rewards)


@pytest.mark.parametrize("env_id", list(FAMILIES.values()))
def test_same_seed_same_rollout(env_id):
    obs_a, rew_a = _rollout(env_id, task=1, seed=11)
    obs_b, rew_b = _rollout(env_id, task=1, seed=11)
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(rew_a, rew_b)
    obs_c, _ = _rollout(env_id, task=1, seed=12)
    assert not np.array_equal(obs_a[0], obs_c[0])


@pytest.mark.parametrize("env_id", list(FAMILIES.values()))
def test_make_recreates_the_task_and_pickles(env_id):
    env = gymnasium.make(env_id, task=1)
    clone = pickle.loads(pickle.dumps(env.unwrapped))
    assert type(clone) is type(env.unwrapped)
    assert (clone.task, clone.task_parameter) == (1, env.unwrapped.task_parameter)


def test_bad_task_through_make_is_a_clear_error():
    with pytest.raises(ValueError, match=r"task 40 is not in benchmark 'cheetah_vel'; tasks: 0-39"):
        gymnasium.make("tgdt/CheetahVel-v0", task=40)


def test_suite_make_env_uses_the_suite_episode_length():
    env = load_suite("cheetah_vel").make_env(4)
    assert env.spec.max_episode_steps == 200 and env.unwrapped.task_parameter == pytest.approx(0.375)

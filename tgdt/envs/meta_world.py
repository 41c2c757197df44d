"""Meta-World (v3) tasks as one gymnasium environment, with the goal hidden as in Meta-World's ML benchmarks.

``gymnasium.make("tgdt/MetaWorld-v0", task=i, goal=j)`` builds task ``i`` (an index into MT50's
task list in the library's own order) at goal variation ``j`` of the 50 that ``metaworld.ML1``
draws for it. The agent's observation is Meta-World's 39-d observation with the goal position
(its last 3 entries) zeroed, exactly what ``metaworld.ML10``/``ML45`` environments return.

Meta-World's scripted experts (``metaworld.policies``) read the goal from the observation, and on
metaworld 3.1.1 they fail on goal-hidden observations. So the simulator runs goal-visible and this
wrapper hides the goal from the agent; :meth:`MetaWorldTaskEnv.privileged_observation` hands the
goal-visible observation to a behaviour policy (:class:`ScriptedExpert`) and to nothing else.

The episode length is the registered TimeLimit (200 steps; change it with ``max_episode_steps``).
Meta-World never terminates an episode; ``info["success"]`` (0 or 1) is recorded at every step.
"""

from __future__ import annotations

import functools
import warnings
from typing import Any, Literal

import gymnasium
import metaworld
import numpy as np
from gymnasium.spaces import Box
from metaworld.env_dict import ALL_V3_ENVIRONMENTS
from metaworld.policies import ENV_POLICY_MAP

MT50_TASK_NAMES: tuple[str, ...] = tuple(ALL_V3_ENVIRONMENTS)
N_GOALS = 50  # goal variations metaworld draws per task
GOAL_SLICE = slice(36, 39)  # where the goal position sits in the 39-d observation


def mt50_task_name(task: int) -> str:
    if isinstance(task, bool) or not isinstance(task, int) or not 0 <= task < len(MT50_TASK_NAMES):
        raise ValueError(f"Meta-World task {task!r} is not an MT50 index; tasks: 0-{len(MT50_TASK_NAMES) - 1}")
    return MT50_TASK_NAMES[task]


@functools.lru_cache(maxsize=None)
def goal_variations(task_name: str, goal_split: str, goal_seed: int) -> tuple[metaworld.Task, ...]:
    """The 50 goal variations ``metaworld.ML1(task_name, seed=goal_seed)`` draws for one split.

    Cached: building ML1 costs ~2 s, and vectorised environments of one task share it.
    """
    benchmark = metaworld.ML1(task_name, seed=goal_seed)
    return tuple(benchmark.train_tasks if goal_split == "train" else benchmark.test_tasks)


class MetaWorldTaskEnv(gymnasium.Env):
    """One Meta-World task, goal hidden from the agent; see the module docstring."""

    metadata = {"render_modes": ["rgb_array", "depth_array"], "render_fps": 80}

    def __init__(
        self,
        task: int,
        goal: int = 0,
        goal_split: Literal["train", "test"] = "train",
        goal_seed: int = 0,
        render_mode: str | None = None,
    ):
        self.task = task
        self.task_name = mt50_task_name(task)
        if goal_split not in ("train", "test"):
            raise ValueError(f"goal_split must be 'train' or 'test', got {goal_split!r}")
        self._goals = goal_variations(self.task_name, goal_split, goal_seed)
        self.render_mode = render_mode
        self._env = ALL_V3_ENVIRONMENTS[self.task_name](render_mode=render_mode)
        # The TimeLimit wrapper owns the episode length; Meta-World's own 500-step cap would
        # raise on a longer episode.
        self._env.max_path_length = np.iinfo(np.int64).max
        self._set_goal(goal)
        self.action_space = self._env.action_space
        full = self._env.observation_space
        low, high = full.low.copy(), full.high.copy()
        low[GOAL_SLICE] = high[GOAL_SLICE] = 0.0  # Meta-World's own goal-hidden bounds
        self.observation_space = Box(low, high, dtype=np.float64)
        self._privileged_obs: np.ndarray | None = None

    def _set_goal(self, goal: int) -> None:
        if isinstance(goal, bool) or not isinstance(goal, (int, np.integer)) or not 0 <= goal < len(self._goals):
            raise ValueError(f"goal {goal!r} is not a goal variation of {self.task_name}; goals: 0-{len(self._goals) - 1}")
        self.goal = int(goal)
        # ML1's tasks are goal-hidden. set_task() drops the cached observation space only when the
        # flag changes, so set it to what the task says first, then make the simulator goal-visible
        # (see the module docstring) and drop the cache ourselves.
        self._env._partially_observable = True
        self._env.set_task(self._goals[self.goal])
        self._env._partially_observable = False
        self._env.__dict__.pop("sawyer_observation_space", None)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset; ``options={"goal": j}`` switches to goal variation ``j`` first."""
        super().reset(seed=seed)
        if options and "goal" in options:
            self._set_goal(options["goal"])
        if seed is not None:
            self._env.seed(seed)
        full_obs, info = self._env.reset()
        self._privileged_obs = full_obs
        return self._hide_goal(full_obs), {**info, "goal": self.goal}

    def step(self, action: np.ndarray):
        full_obs, reward, terminated, truncated, info = self._env.step(np.asarray(action, dtype=np.float32))
        self._privileged_obs = full_obs
        return self._hide_goal(full_obs), float(reward), terminated, truncated, info

    def privileged_observation(self) -> np.ndarray:
        """The goal-visible observation of the last step, for scripted behaviour policies only."""
        if self._privileged_obs is None:
            raise RuntimeError("call reset() before privileged_observation()")
        return self._privileged_obs.copy()

    def render(self):
        return self._env.render()

    def close(self) -> None:
        self._env.close()

    @staticmethod
    def _hide_goal(obs: np.ndarray) -> np.ndarray:
        obs = np.array(obs, dtype=np.float64)
        obs[GOAL_SLICE] = 0.0
        return obs


class ScriptedExpert:
    """Meta-World's hand-written controller for one task, acting on the privileged observation.

        expert = ScriptedExpert(env.unwrapped.task)
        action = expert(env.unwrapped.privileged_observation())
    """

    def __init__(self, task: int):
        self.task_name = mt50_task_name(task)
        self._policy = ENV_POLICY_MAP[self.task_name]()

    def __call__(self, privileged_obs: np.ndarray) -> np.ndarray:
        with warnings.catch_warnings():  # "Constant(s) may be too high": the env clips anyway
            warnings.simplefilter("ignore", UserWarning)
            action = self._policy.get_action(privileged_obs)
        return np.clip(action, -1.0, 1.0).astype(np.float32)

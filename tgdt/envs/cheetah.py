"""Half-cheetah task families, Cheetah-dir and Cheetah-vel, on gymnasium's HalfCheetah-v5 model.

They follow the Prompt-DT / MACAW definitions (frame_skip 5, 200-step episodes through the
registered TimeLimit, no termination) with one difference: the observation is gymnasium's 17-d
HalfCheetah-v5 observation (qpos[1:], qvel). Prompt-DT's 20-d observation also holds the torso's
centre of mass (x, y, z); x is the absolute position, which tells a policy nothing about the task
and grows without bound, and y, z repeat what qpos already holds.

    Cheetah-dir reward = d * v - 0.05 * |a|^2,          d = +1 (task 0) or -1 (task 1)
    Cheetah-vel reward = -|v - v_goal| - 0.05 * |a|^2,  v_goal = 0.075 * (task + 1)

v is the forward velocity, the change of the root's x position over one step divided by dt.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import utils
from gymnasium.envs.mujoco.half_cheetah_v5 import HalfCheetahEnv

from tgdt.tasks.suite import load_suite

CTRL_COST_WEIGHT = 0.05  # Prompt-DT: 0.5 * 1e-1


class _CheetahTaskEnv(HalfCheetahEnv):
    """HalfCheetah-v5 whose reward depends on a task read from the family's suite."""

    family: str  # suite that holds this family's task table

    def __init__(self, task: int = 0, **kwargs: Any):
        suite = load_suite(self.family)
        self.task = suite.check_task(task)
        self.task_parameter = float(suite.parameters[self.task])
        super().__init__(ctrl_cost_weight=CTRL_COST_WEIGHT, **kwargs)
        utils.EzPickle.__init__(self, task, **kwargs)  # pickles as this class and task, not HalfCheetahEnv

    def _get_rew(self, x_velocity: float, action: np.ndarray) -> tuple[float, dict[str, float]]:
        # gymnasium's HalfCheetah-v5 step() measures x_velocity and hands it here.
        forward_reward = self._forward_reward(x_velocity)
        ctrl_cost = self.control_cost(action)
        return forward_reward - ctrl_cost, {"reward_forward": forward_reward, "reward_ctrl": -ctrl_cost}

    def _forward_reward(self, x_velocity: float) -> float:
        raise NotImplementedError


class CheetahDirEnv(_CheetahTaskEnv):
    """Run forward (task 0, direction +1) or backward (task 1, direction -1) as fast as possible."""

    family = "cheetah_dir"

    def _forward_reward(self, x_velocity: float) -> float:
        return self.task_parameter * x_velocity


class CheetahVelEnv(_CheetahTaskEnv):
    """Run forward at the task's goal velocity (m/s)."""

    family = "cheetah_vel"

    def _forward_reward(self, x_velocity: float) -> float:
        return -abs(x_velocity - self.task_parameter)

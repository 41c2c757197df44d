"""Ant-dir: walk in a goal direction, on gymnasium's Ant-v5 model.

Follows the Prompt-DT / MACAW definition (frame_skip 5, 200-step episodes through the registered
TimeLimit, termination when the torso height leaves [0.2, 1.0] or the state is not finite):

    reward = (v_x, v_y) . (cos g, sin g) - 0.5 * |a|^2 - 5e-4 * |clip(cfrc_ext, -1, 1)|^2 + 1

(v_x, v_y) is the torso's velocity: its position change over one step (5 frames) divided by dt. Differences from Prompt-DT: the observation is
the 27-d (qpos[2:], qvel) without Prompt-DT's 84 clipped external contact forces (most of them
zero at any step, and they cost the sequence model width for little), and the model is
gymnasium's Ant-v5 ant.xml. As in Prompt-DT the survive bonus of 1 is paid on every step,
including the one that terminates (gymnasium's Ant pays it only while healthy).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import utils
from gymnasium.envs.mujoco.ant_v5 import AntEnv

from tgdt.tasks.suite import load_suite

CTRL_COST_WEIGHT = 0.5
CONTACT_COST_WEIGHT = 5e-4  # Prompt-DT: 0.5 * 1e-3
SURVIVE_REWARD = 1.0
HEALTHY_Z_RANGE = (0.2, 1.0)


class AntDirEnv(AntEnv):
    """Walk in the task's goal direction, an angle in radians counter-clockwise from +x."""

    family = "ant_dir"

    def __init__(self, task: int = 0, **kwargs: Any):
        suite = load_suite(self.family)
        self.task = suite.check_task(task)
        self.task_parameter = float(suite.parameters[self.task])
        self.goal_direction = np.array([np.cos(self.task_parameter), np.sin(self.task_parameter)])
        super().__init__(
            ctrl_cost_weight=CTRL_COST_WEIGHT,
            contact_cost_weight=CONTACT_COST_WEIGHT,
            healthy_reward=SURVIVE_REWARD,
            terminate_when_unhealthy=True,
            healthy_z_range=HEALTHY_Z_RANGE,
            include_cfrc_ext_in_observation=False,
            **kwargs,
        )
        utils.EzPickle.__init__(self, task, **kwargs)  # pickles as this class and task, not AntEnv

    def step(self, action: np.ndarray):
        # The torso's position is read from its free joint (qpos[:2]): the body position xpos that
        # gymnasium's Ant uses is left one MuJoCo substep behind the state by mj_step.
        xy_before = self.data.qpos[:2].copy()
        self.do_simulation(action, self.frame_skip)
        xy_velocity = (self.data.qpos[:2] - xy_before) / self.dt

        forward_reward = float(xy_velocity @ self.goal_direction)
        ctrl_cost = self.control_cost(action)
        contact_cost = self.contact_cost
        reward = forward_reward - ctrl_cost - contact_cost + SURVIVE_REWARD
        info = {
            "x_position": self.data.qpos[0],
            "y_position": self.data.qpos[1],
            "x_velocity": xy_velocity[0],
            "y_velocity": xy_velocity[1],
            "reward_forward": forward_reward,
            "reward_ctrl": -ctrl_cost,
            "reward_contact": -contact_cost,
            "reward_survive": SURVIVE_REWARD,
        }
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), reward, not self.is_healthy, False, info

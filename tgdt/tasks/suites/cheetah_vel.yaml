# Cheetah-vel (Prompt-DT / MACAW): run forward at a target velocity.
# Reward: -|forward velocity - goal velocity| - 0.05 * |a|^2. Task i has goal velocity 0.075 * (i + 1) m/s.
name: cheetah_vel
family: cheetah_vel
env_id: tgdt/CheetahVel-v0
episode_length: 200
parameter:
  name: goal_velocity
  unit: m/s
  values: [                # task id -> goal velocity
    0.075, 0.15, 0.225, 0.3, 0.375, 0.45, 0.525, 0.6, 0.675, 0.75,
    0.825, 0.9, 0.975, 1.05, 1.125, 1.2, 1.275, 1.35, 1.425, 1.5,
    1.575, 1.65, 1.725, 1.8, 1.875, 1.95, 2.025, 2.1, 2.175, 2.25,
    2.325, 2.4, 2.475, 2.55, 2.625, 2.7, 2.775, 2.85, 2.925, 3.0,
  ]
test_tasks: [2, 7, 15, 23, 26]
# train_tasks omitted: every task that is not a test task
text:
  task_name: Cheetah-vel
  intent: running forward while maintaining a velocity of around {goal} m/s
  environment: >-
    a two-dimensional half-cheetah robot with six actuated joints (back and front thigh, shin and
    foot) that runs along a flat track; it observes its joint angles and velocities and controls six
    joint torques

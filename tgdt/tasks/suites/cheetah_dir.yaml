# Cheetah-dir (Prompt-DT / MACAW): run forward (task 0) or backward (task 1).
# Reward: direction * forward velocity - 0.05 * |a|^2. Table 5 of the paper trains and tests on both tasks.
name: cheetah_dir
family: cheetah_dir
env_id: tgdt/CheetahDir-v0
episode_length: 200
parameter:
  name: direction
  unit: ""
  values: [1, -1]          # task id -> direction (+1 forward, -1 backward)
train_tasks: [0, 1]
test_tasks: [0, 1]
text:
  task_name: Cheetah-dir
  intent: running {goal} as fast as possible
  environment: >-
    a two-dimensional half-cheetah robot with six actuated joints (back and front thigh, shin and
    foot) that runs along a flat track; it observes its joint angles and velocities and controls six
    joint torques

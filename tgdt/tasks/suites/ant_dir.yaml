# Ant-dir (Prompt-DT / MACAW): walk in a goal direction on the plane.
# Reward: (v_x, v_y) . (cos g, sin g) - 0.5 * |a|^2 - 5e-4 * |clip(cfrc_ext, -1, 1)|^2 + 1.
# Goal angles g in radians, counter-clockwise from the +x axis, as the issue tracker fixes them.
name: ant_dir
family: ant_dir
env_id: tgdt/AntDir-v0
episode_length: 200
parameter:
  name: goal_angle
  unit: rad
  values: [                # task id -> goal angle
    1.2034, 0.4266, 4.9448, 4.1239, 4.0057, 3.6166, 0.2454, 2.2482, 5.9419, 0.3773,
    5.4289, 5.5122, 0.3217, 4.0993, 3.4668, 3.7543, 3.0381, 1.7781, 1.8707, 3.5281,
    2.4884, 4.9556, 2.6294, 0.9042, 0.9482, 0.3471, 4.5116, 1.8367, 1.2489, 5.2236,
    3.5688, 0.5174, 3.4243, 0.9988, 4.2522, 0.7444, 2.7960, 5.5794, 5.0094, 0.4271,
    6.0368, 4.1419, 4.5162, 4.6720, 5.5778, 0.8416, 4.8819, 5.2653, 5.2107, 0.1832,
  ]
test_tasks: [6, 17, 23, 30, 41]
text:
  task_name: Ant-dir
  intent: walking in the direction of around {goal} degrees
  environment: >-
    a four-legged ant robot with eight actuated hip and ankle joints on a flat plane, where
    directions are measured counter-clockwise from the x axis; it observes its torso height and
    orientation, joint angles and all velocities, controls eight joint torques, and the episode ends
    if the torso falls below 0.2 m or rises above 1.0 m

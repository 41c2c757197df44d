# Meta-World ML10 as the paper's Table 5 gives it: task ids are indices into Meta-World's MT50 task list in the
# library's own order (metaworld.env_dict.ALL_V3_ENVIRONMENTS). Each task has 50 goal variations
# (metaworld.ML1); the observation hides the goal, as Meta-World's ML benchmarks do.
name: ml10
family: metaworld
env_id: tgdt/MetaWorld-v0
episode_length: 200
parameter:
  name: env_name
  unit: ""
  values: metaworld_mt50   # resolved from the installed metaworld
train_tasks: [0, 9, 19, 29, 33, 36, 39, 40, 48, 49]
test_tasks: [11, 24, 41]
text:
  environment: >-
    a simulated Sawyer robot arm with a two-finger gripper in front of a tabletop; it observes the position of its end effector, how far the gripper is open and the positions and orientations of up to two objects, for the current and the previous step, but not the goal position, and it moves the end effector in three dimensions and opens or closes the gripper

# Meta-World's own ML10 split (metaworld.env_dict.ML10_V3), as a second choice to the paper's.
# Task ids are MT50 indices, as in ml10.yaml.
name: ml10_official
family: metaworld
env_id: tgdt/MetaWorld-v0
episode_length: 200
parameter:
  name: env_name
  unit: ""
  values: metaworld_mt50
train_tasks: metaworld_ML10_V3
test_tasks: metaworld_ML10_V3
text:
  environment: >-
    a simulated Sawyer robot arm with a two-finger gripper in front of a tabletop; it observes the position of its end effector, how far the gripper is open and the positions and orientations of up to two objects, for the current and the previous step, but not the goal position, and it moves the end effector in three dimensions and opens or closes the gripper

# Meta-World's own ML45 split (metaworld.env_dict.ML45_V3), as a second choice to the paper's.
# Task ids are MT50 indices, as in ml45.yaml.
name: ml45_official
family: metaworld
env_id: tgdt/MetaWorld-v0
episode_length: 200
parameter:
  name: env_name
  unit: ""
  values: metaworld_mt50
train_tasks: metaworld_ML45_V3
test_tasks: metaworld_ML45_V3
text:
  environment: >-
    a simulated Sawyer robot arm with a two-finger gripper in front of a tabletop; it observes the position of its end effector, how far the gripper is open and the positions and orientations of up to two objects, for the current and the previous step, but not the goal position, and it moves the end effector in three dimensions and opens or closes the gripper

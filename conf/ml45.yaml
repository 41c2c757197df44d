# TG-DT on ml45: 45 training tasks, 5 held-out (zero-shot) tasks; success rate is logged too.
# The default budget is sized for 2 CPU cores (see conf/README.md for what differs from the
# paper and conf/paper/ for the paper's settings). Run: tgdt fit --config conf/ml45.yaml
seed_everything: 0
data:
  class_path: tgdt.data.datamodule.ML45DataModule
  init_args:
    quality: medium          # expert | medium | mixed
    context_length: 20       # K, as the paper
    batch_size: 16           # segments per batch
    segments_per_trajectory: 2
    steps_per_epoch: 400       # a zero-shot evaluation every 400 steps, so that the last is at max_steps
model:
  width: 256                 # paper 128; chosen on ML45's val_tasks split (conf/README.md)
  layers: 3
  heads: 1
  dropout: 0.1
  attention_dropout: 0.0     # paper 0.1: random numbers are slow on CPU
  tbm_anchors: 8
  tbc: true
  tbm: true
  text: true
  lr: 5.0e-4                # paper 1e-4; chosen on Ant-dir's val_tasks split (conf/README.md)
  weight_decay: 1.0e-4
  warmup_steps: 100          # paper 10k over 5000 iterations; see conf/README.md
  dt_only_steps: 600         # not in the paper: the last 600 steps train the DT loss alone; chosen on ML10's val_tasks (conf/README.md)
  eval_episodes: 50
  zero_shot_target: data_mean  # ask for the training data's mean return, not the expert's (chosen on ML10's val_tasks: conf/README.md)
  eval_max_envs: 25          # environments alive at once: a Meta-World env holds ~23 MB, 250 ~5.9 GB
trainer:
  max_steps: 1600           # 1000 with every loss, then dt_only_steps
  check_val_every_n_epoch: 1 # zero-shot evaluation every 400 steps (the learning curve); the last one is the result
  num_sanity_val_steps: 0
  precision: 32-true
  log_every_n_steps: 50
  default_root_dir: runs/tgdt/ml45
  logger:
    class_path: lightning.pytorch.loggers.CSVLogger
    init_args:
      save_dir: runs/tgdt/ml45
      name: ""
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        save_last: true
        save_top_k: 0

# TG-DT on ant_dir: 45 training directions, 5 held-out (zero-shot) directions.
# The default budget is sized for 2 CPU cores (see conf/README.md for what differs from the
# paper and conf/paper/ for the paper's settings). Run: tgdt fit --config conf/ant_dir.yaml
seed_everything: 0
data:
  class_path: tgdt.data.datamodule.AntDirDataModule
  init_args:
    quality: medium          # expert | medium | mixed
    context_length: 20       # K, as the paper
    batch_size: 16           # segments per batch
    segments_per_trajectory: 2
    steps_per_epoch: 525       # a zero-shot evaluation every 525 steps, so that the last is at max_steps
model:
  width: 256                 # paper 128; chosen on Ant-dir's val_tasks split (conf/README.md)
  layers: 3
  heads: 1
  dropout: 0.1
  attention_dropout: 0.0     # paper 0.1: random numbers are slow on CPU
  tbm_anchors: 8
  tbc: true
  tbm: true
  text: true
  text_angles: true          # not in the paper: "105 degrees" also reads as cos/sin of 105 deg; chosen on val_tasks (conf/README.md)
  dt_only_steps: 600         # not in the paper: the last 600 steps train the DT loss alone; chosen on val_tasks (conf/README.md)
  lr: 5.0e-4                # paper 1e-4; chosen on Ant-dir's val_tasks split (conf/README.md)
  weight_decay: 1.0e-4
  warmup_steps: 100          # paper 10k over 5000 iterations; see conf/README.md
  eval_episodes: 50
trainer:
  max_steps: 2100           # 1500, the best of the val_tasks learning curve (scripts/tuning_ant_dir.sh: 45, 92, 117, 81, 46 at 500-2500), + dt_only_steps
  check_val_every_n_epoch: 1 # zero-shot evaluation every epoch (the learning curve); the last one is the result
  num_sanity_val_steps: 0
  precision: 32-true
  log_every_n_steps: 50
  default_root_dir: runs/tgdt/ant_dir
  logger:
    class_path: lightning.pytorch.loggers.CSVLogger
    init_args:
      save_dir: runs/tgdt/ant_dir
      name: ""
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        save_last: true
        save_top_k: 0

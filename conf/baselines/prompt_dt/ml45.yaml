# prompt_dt on ml45: written by scripts/baseline_configs.py from conf/ml45.yaml (same data,
# budget and evaluation). Run: tgdt fit --config conf/baselines/prompt_dt/ml45.yaml
seed_everything: 0
data:
  class_path: tgdt.data.datamodule.ML45DataModule
  init_args:
    quality: medium
    context_length: 20
    batch_size: 16
    segments_per_trajectory: 2
    steps_per_epoch: 400
model:
  class_path: tgdt.baselines.prompt_dt.PromptDTModule
  init_args:
    width: 256
    layers: 3
    heads: 1
    dropout: 0.1
    attention_dropout: 0.0
    lr: 0.0005
    weight_decay: 0.0001
    warmup_steps: 100
    eval_episodes: 50
    eval_max_envs: 25
    zero_shot_target: data_mean
    prompt_length: 5
    prompt_quality: expert
trainer:
  max_steps: 1600
  check_val_every_n_epoch: 1
  num_sanity_val_steps: 0
  precision: 32-true
  log_every_n_steps: 50
  default_root_dir: runs/baselines/prompt_dt/ml45
  logger:
    class_path: lightning.pytorch.loggers.CSVLogger
    init_args:
      save_dir: runs/baselines/prompt_dt/ml45
      name: ''
  callbacks:
  - class_path: lightning.pytorch.callbacks.ModelCheckpoint
    init_args:
      save_last: true
      save_top_k: 0

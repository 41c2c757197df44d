# The paper's settings for Cheetah-vel (TG-DT, with the Prompt-DT-derived reference code's batching):
# 16 segments of every training task per batch, 5000 iterations, 10k warm-up steps, dropout 0.1
# everywhere, TBM around every sample, one trajectory per segment. Meant for a GPU:
#   tgdt fit --config conf/paper/cheetah_vel.yaml --trainer.accelerator gpu
# On 2 CPU cores one step takes tens of seconds; use conf/cheetah_vel.yaml there.
seed_everything: 0
data:
  class_path: tgdt.data.datamodule.CheetahVelDataModule
  init_args:
    quality: medium
    context_length: 20
    batch_size_per_task: 16
    segments_per_trajectory: 1
    steps_per_epoch: 1000
model:
  width: 128
  layers: 3
  heads: 1
  dropout: 0.1
  attention_dropout: 0.1
  tbm_anchors: 0
  tbc: true
  tbm: true
  text: true
  lr: 1.0e-4
  weight_decay: 1.0e-4
  warmup_steps: 10000
  eval_episodes: 50
trainer:
  max_steps: 5000
  check_val_every_n_epoch: 1
  num_sanity_val_steps: 0
  log_every_n_steps: 50
  default_root_dir: runs/tgdt-paper/cheetah_vel
  logger:
    class_path: lightning.pytorch.loggers.CSVLogger
    init_args:
      save_dir: runs/tgdt-paper/cheetah_vel
      name: ""
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        save_last: true
        save_top_k: 0

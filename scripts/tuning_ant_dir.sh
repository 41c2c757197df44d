#!/usr/bin/env bash
# How conf/'s learning rate, warm-up and Ant-dir's step count were chosen: on Ant-dir's held-out
# *training* tasks (val_tasks), never on a test task. Two runs of 2000 steps, evaluated every 500:
#   lr 1e-4 with a 1000-step warm-up (the old default; stopped after its step-1000 evaluation)
#   lr 5e-4 with a 100-step warm-up, then resumed from its last checkpoint to 2500 steps
# (the learning rate is constant after the warm-up, so resuming is the same as a longer run).
# Then: python scripts/acceptance_report.py --runs runs/tuning/<name> --out results/tuning/<name>.json --partial
set -euo pipefail
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
VAL="--data.init_args.val_tasks [3,14,27,35,46] --trainer.max_steps 2000 --trainer.check_val_every_n_epoch 1"
RUNS=runs/tuning/lr1e-4_wu1000 EXTRA="$VAL --model.lr 1e-4 --model.warmup_steps 1000" scripts/acceptance_runs.sh ant_dir:full:0 &
RUNS=runs/tuning/lr5e-4_wu100 EXTRA="$VAL --model.lr 5e-4 --model.warmup_steps 100" scripts/acceptance_runs.sh ant_dir:full:0
wait
out=runs/tuning/lr5e-4_wu100/ant_dir/full/seed0
if ! compgen -G "$out/version_*/zero_shot/val_step2500.json" >/dev/null; then
  tgdt fit --config conf/ant_dir.yaml --seed_everything 0 ${VAL/--trainer.max_steps 2000/--trainer.max_steps 2500} \
    --model.lr 5e-4 --model.warmup_steps 100 --trainer.default_root_dir "$out" --trainer.logger.init_args.save_dir "$out" \
    --trainer.enable_progress_bar false --ckpt_path "$out/version_0/checkpoints/last.ckpt" > "$out/resume.log" 2>&1
fi

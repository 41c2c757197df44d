#!/usr/bin/env bash
# Constant vs cosine learning rate, and the step count, chosen on held-out *training* tasks (val_tasks),
# never on a test task: 2000 steps each, evaluated every 500 (the learning curve).
#   Ant-dir, val_tasks [3,14,27,35,46]: cosine (the constant run is scripts/tuning_ant_dir.sh's lr5e-4_wu100)
#   Cheetah-vel, val_tasks [4,12,20,30,37]: constant, then cosine
# A constant run's step-1000 evaluation is the 1000-step constant config (the rate does not depend
# on max_steps). Then: python scripts/acceptance_report.py --runs runs/tuning/<name> --out results/tuning/<name>.json --partial
set -euo pipefail
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
ANT="--data.init_args.val_tasks [3,14,27,35,46] --trainer.max_steps 2000"
VEL="--data.init_args.val_tasks [4,12,20,30,37] --trainer.max_steps 2000"
RUNS=runs/tuning/cosine2000 EXTRA="$ANT --model.lr_schedule cosine" scripts/acceptance_runs.sh ant_dir:full:0 &
RUNS=runs/tuning/lr5e-4_wu100 EXTRA="$VEL" scripts/acceptance_runs.sh cheetah_vel:full:0
RUNS=runs/tuning/cosine2000 EXTRA="$VEL --model.lr_schedule cosine" scripts/acceptance_runs.sh cheetah_vel:full:0
wait

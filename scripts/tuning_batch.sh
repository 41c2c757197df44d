#!/usr/bin/env bash
# More windows per step from the same descriptions, on Cheetah-vel's held-out *training* tasks (val_tasks):
# batch 32 (4 windows per trajectory) and 64 (8 per trajectory) against the default 16 (2 per trajectory,
# runs/tuning/lr5e-4_wu100, step 1000). The extra windows cost decoder and behaviour-encoder time, not text time.
set -euo pipefail
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
VEL="--data.init_args.val_tasks [4,12,20,30,37]"
RUNS=runs/tuning/batch32_spt4 EXTRA="$VEL --data.init_args.batch_size 32 --data.init_args.segments_per_trajectory 4" \
  scripts/acceptance_runs.sh cheetah_vel:full:0 &
RUNS=runs/tuning/batch64_spt8 EXTRA="$VEL --data.init_args.batch_size 64 --data.init_args.segments_per_trajectory 8" \
  scripts/acceptance_runs.sh cheetah_vel:full:0
wait

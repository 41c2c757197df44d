#!/usr/bin/env bash
# Reproduce the zoo's behaviour policies: train the three MuJoCo families (two side by side on a
# 2-core machine, about an hour), then choose and publish the checkpoints into zoo/.
# Resumable: rerun the same command after an interruption.
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p runs/behaviour
resume() { [ -f "$1/resume.pt" ] && echo --resume || true; }
train() {  # family, then extra options; logs to runs/behaviour/<family>.out
  local out="runs/behaviour/$1"
  tgdt behaviour train --family "$@" --out "$out" $(resume "$out") >> "runs/behaviour/$1.out" 2>&1
}
( train cheetah_dir --total-steps 200000 --eval-every 10000 && train cheetah_vel --total-steps 300000 --eval-every 10000 ) &
train ant_dir --total-steps 1000000 --updates-per-step 0.5 --num-envs 8 --eval-every 25000 &
wait
python scripts/build_zoo.py --runs runs/behaviour --zoo zoo

#!/usr/bin/env bash
# Train and zero-shot-evaluate TG-DT and its text-off control, one run after another.
#   scripts/acceptance_runs.sh cheetah_vel:full:0 cheetah_vel:text_off:0 ...
# Each run is `tgdt fit --config conf/<benchmark>.yaml` with only the seed (and, for text_off,
# --model.text false) changed, in runs/acceptance/<benchmark>/<variant>/seed<seed>. A run whose
# final evaluation (step 1000) exists is skipped, so the script can be restarted. scripts/acceptance_report.py
# collects the results.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v tgdt >/dev/null || { echo "tgdt is not on PATH: activate the environment tgdt is installed in" >&2; exit 2; }
for spec in "$@"; do
  IFS=: read -r benchmark variant seed <<<"$spec"
  out=runs/acceptance/$benchmark/$variant/seed$seed
  if compgen -G "$out/version_*/zero_shot/val_step1000.json" >/dev/null; then echo "skip $spec (done)"; continue; fi
  case $variant in
    full) extra=() ;;
    text_off) extra=(--model.text false) ;;
    no_tbm) extra=(--model.tbm false) ;;
    no_tbc) extra=(--model.tbc false) ;;
    neither) extra=(--model.tbc false --model.tbm false) ;;
    *) echo "unknown variant $variant (full, text_off, no_tbm, no_tbc, neither)" >&2; exit 2 ;;
  esac
  rm -rf "$out"; mkdir -p "$out"
  start=$(date +%s)
  tgdt fit --config "conf/$benchmark.yaml" --seed_everything "$seed" "${extra[@]}" \
    --trainer.default_root_dir "$out" --trainer.logger.init_args.save_dir "$out" \
    --trainer.enable_progress_bar false > "$out/fit.log" 2>&1
  echo "{\"wall_s\": $(( $(date +%s) - start ))}" > "$out/wall.json"
  echo "done $spec in $(( $(date +%s) - start )) s"
done

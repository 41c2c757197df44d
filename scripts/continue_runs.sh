#!/usr/bin/env bash
# Train finished runs of scripts/acceptance_runs.sh for STEPS more steps, from their last checkpoint.
#   SRC=runs/tuning/default_epyc RUNS=runs/tuning/dt_only200 STEPS=200 EXTRA="--model.dt_only_steps 200" \
#     scripts/continue_runs.sh cheetah_vel:full:0 cheetah_vel:full:1
# Each run is `tgdt fit --config conf/<benchmark>.yaml` (a baseline variant: conf/baselines/<variant>/<benchmark>.yaml)
# with the source run's seed and options (its done.json's extra, e.g. a val_tasks split) and EXTRA, resumed
# (`--ckpt_path`: weights, optimiser, schedule and step) from $SRC/<benchmark>/<variant>/seed<seed>'s last.ckpt
# at step S, to step S + STEPS, with one zero-shot evaluation at the end (`steps_per_epoch` STEPS, set after
# EXTRA, so EXTRA cannot add evaluations in between), in $RUNS/<benchmark>/<variant>/seed<seed>.
# The same as one fit of S + STEPS steps whose last STEPS steps have EXTRA's options, but for the
# order of the training segments after step S; scripts/merge_continued.py gives the run the source's
# evaluations and logs up to S, so it tables as one run. A run that finished (done.json) is skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v tgdt >/dev/null || { echo "tgdt is not on PATH: activate the environment tgdt is installed in" >&2; exit 2; }
: "${SRC:?SRC: the runs folder to continue}" "${RUNS:?RUNS: where the continued runs go}" "${STEPS:?STEPS: how many more steps}"
read -r -a extra_all <<<"${EXTRA:-}"
for spec in "$@"; do
  IFS=: read -r benchmark variant seed <<<"$spec"
  src=$SRC/$benchmark/$variant/seed$seed out=$RUNS/$benchmark/$variant/seed$seed
  if [ -f "$out/done.json" ]; then echo "skip $spec (done)"; continue; fi
  [ -f "$src/done.json" ] || { echo "FAILED $spec: $src has not finished" >&2; continue; }
  ckpt=$(ls "$src"/version_*/checkpoints/last.ckpt | tail -n1)
  read -r -a src_extra <<<"$(python -c 'import json,sys; print(json.load(open(sys.argv[1])).get("extra", ""))' "$src/done.json")"
  config=conf/$benchmark.yaml
  case $variant in
    full) extra=() ;;
    text_off) extra=(--model.text false) ;;
    prompt_dt|language_bc|oracle_dt) extra=(); config=conf/baselines/$variant/$benchmark.yaml ;;
    *) echo "unknown variant $variant (full, text_off, prompt_dt, language_bc, oracle_dt)" >&2; exit 2 ;;
  esac
  step=$(python -c 'import sys, torch; print(torch.load(sys.argv[1], map_location="cpu", weights_only=False)["global_step"])' "$ckpt")
  rm -rf "$out"; mkdir -p "$out"
  start=$(date +%s)
  if tgdt fit --config "$config" --seed_everything "$seed" "${extra[@]}" "${src_extra[@]}" "${extra_all[@]}" \
      --ckpt_path "$ckpt" --trainer.max_steps $(( step + STEPS )) --data.init_args.steps_per_epoch "$STEPS" \
      --trainer.default_root_dir "$out" --trainer.logger.init_args.save_dir "$out" \
      --trainer.enable_progress_bar false > "$out/fit.log" 2>&1; then
    python scripts/merge_continued.py "$src" "$out"  # the source's learning curve and logs first
    own=$(( $(date +%s) - start ))
    src_wall=$(python -c 'import json,sys; print(json.load(open(sys.argv[1])).get("wall_s") or 0)' "$src/done.json")
    # wall_s: the whole run's, the source's and this continuation's (continuation_wall_s)
    echo "{\"wall_s\": $(( src_wall + own )), \"continuation_wall_s\": $own, \"extra\": \"${src_extra[*]} ${EXTRA:-}\", \"continued_from\": \"$ckpt\", \"from_step\": $step, \"steps\": $STEPS, \"machine\": \"$(uname -m), $(nproc --all) cores, OMP_NUM_THREADS=${OMP_NUM_THREADS:-unset}\"}" > "$out/done.json"
    echo "done $spec in $own s"
  else
    echo "FAILED $spec (see $out/fit.log)" >&2
  fi
done

#!/usr/bin/env bash
# Train and zero-shot-evaluate TG-DT and its controls, one run after another.
#   scripts/acceptance_runs.sh cheetah_vel:full:0 cheetah_vel:text_off:0 ...
# Each run is `tgdt fit --config conf/<benchmark>.yaml` with only the seed (and the variant's
# switch, e.g. --model.text false for text_off) changed, or for a baseline variant (prompt_dt,
# language_bc, oracle_dt) `tgdt fit --config conf/baselines/<variant>/<benchmark>.yaml`, in $RUNS/<benchmark>/<variant>/seed<seed>
# (RUNS defaults to runs/acceptance). EXTRA adds options to every run, e.g. a tuning split:
#   RUNS=runs/tuning/lr3e-4 EXTRA="--data.init_args.val_tasks [1,9,20] --model.lr 3e-4" scripts/acceptance_runs.sh ...
# A run that finished (done.json) is skipped, so the script can be restarted.
# scripts/acceptance_report.py collects the results.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v tgdt >/dev/null || { echo "tgdt is not on PATH: activate the environment tgdt is installed in" >&2; exit 2; }
RUNS=${RUNS:-runs/acceptance}
# peak resident memory of each fit (GNU time's %M, in KB), where /usr/bin/time is installed
measured() { local file=$1; shift; if [ -x /usr/bin/time ]; then /usr/bin/time -f %M -o "$file" "$@"; else "$@"; fi; }
# the CPU's model name: timings (and, through rounding, the datasets a machine collects) depend on it
cpu_model() { sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo 2>/dev/null | head -n1 | tr -d '"\\'; }
read -r -a extra_all <<<"${EXTRA:-}"
for spec in "$@"; do
  IFS=: read -r benchmark variant seed <<<"$spec"
  out=$RUNS/$benchmark/$variant/seed$seed
  if [ -f "$out/done.json" ]; then echo "skip $spec (done)"; continue; fi
  config=conf/$benchmark.yaml
  case $variant in
    full) extra=() ;;
    prompt_dt|language_bc|oracle_dt) extra=(); config=conf/baselines/$variant/$benchmark.yaml ;;
    text_off) extra=(--model.text false) ;;
    no_tbm) extra=(--model.tbm false) ;;
    no_tbc) extra=(--model.tbc false) ;;
    neither) extra=(--model.tbc false --model.tbm false) ;;
    *) echo "unknown variant $variant (full, text_off, no_tbm, no_tbc, neither, prompt_dt, language_bc, oracle_dt)" >&2; exit 2 ;;
  esac
  rm -rf "$out"; mkdir -p "$out"
  start=$(date +%s)
  if measured "$out/max_rss_kb" tgdt fit --config "$config" --seed_everything "$seed" "${extra[@]}" "${extra_all[@]}" \
      --trainer.default_root_dir "$out" --trainer.logger.init_args.save_dir "$out" \
      --trainer.enable_progress_bar false > "$out/fit.log" 2>&1; then
    rss=$(tail -n1 "$out/max_rss_kb" 2>/dev/null || echo null)
    echo "{\"wall_s\": $(( $(date +%s) - start )), \"max_rss_kb\": ${rss:-null}, \"extra\": \"${EXTRA:-}\", \"machine\": \"$(uname -m), $(nproc --all) cores, OMP_NUM_THREADS=${OMP_NUM_THREADS:-unset}\", \"cpu\": \"$(cpu_model)\"}" > "$out/done.json"
    echo "done $spec in $(( $(date +%s) - start )) s"
  else
    echo "FAILED $spec (see $out/fit.log)" >&2
  fi
done

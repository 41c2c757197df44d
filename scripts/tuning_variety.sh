#!/usr/bin/env bash
# Text variety (#12), chosen on held-out *training* tasks (val_tasks), never on a test task.
#
# Why: trained with data.text_variety 0.5, TG-DT on Cheetah-vel's test tasks scored about the text-off
# control on fresh grammar sentences (results/free_form.md): it does not read the goal once the
# template's slots move. Two ways for the decoder to find the number wherever it sits are tried
# beside variety alone, one seed each, default otherwise:
#   variety0.5          --data.init_args.text_variety 0.5
#   variety0.5_numbers  + --model.text_numbers true  (a number's tokens carry sin/cos of its value)
#   variety0.5_summary  + --model.text_summary true  (the decoder reads the text's [CLS], which TBC aligns)
# Lane (`scripts/tuning_variety.sh vel`): Cheetah-vel val_tasks [4,12,20,30,37], medium data, 1000 steps.
# Then, per run (templated and grammar sentences of the val tasks, goal following of both):
#   python scripts/free_form_eval.py --runs runs/tuning/<name>/cheetah_vel --grammar --text_off none \
#       --name <name> --out results/tuning/free_form_<name>.json
set -euo pipefail
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
VEL="--data.init_args.val_tasks [4,12,20,30,37]"
VAR="--data.init_args.text_variety 0.5"
run() {  # <runs folder name> <options>
  RUNS=runs/tuning/$1 EXTRA="$VEL $VAR $2" scripts/acceptance_runs.sh cheetah_vel:full:0
}
case ${1:-} in
  vel) run variety0.5 "" ;;
  vel_numbers) run variety0.5_numbers "--model.text_numbers true" ;;
  vel_summary) run variety0.5_summary "--model.text_summary true" ;;
  *) echo "give a lane: vel, vel_numbers or vel_summary (got '${1:-}')" >&2; exit 2 ;;
esac

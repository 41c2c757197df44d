#!/usr/bin/env bash
# Copy every finished run's small outputs (zero-shot JSONs, metrics.csv, done.json) from runs/ (gitignored)
# into results/runs/ (committed), one flat folder per run: scripts/acceptance_report.py reads either.
#   scripts/keep_runs.sh [runs]
set -euo pipefail
cd "$(dirname "$0")/.."
src=${1:-runs}
for done in $(find "$src" -name done.json -path "*/seed*/done.json" | sort); do
  run=$(dirname "$done")
  dest=results/runs/${run#"$src"/}
  mkdir -p "$dest"
  cp "$done" "$dest/"
  find "$run" -path "*/zero_shot/*.json" -exec cp {} "$dest/" \;
  metrics=$(find "$run" -name metrics.csv | sort | tail -n1)
  [ -n "$metrics" ] && cp "$metrics" "$dest/"
done

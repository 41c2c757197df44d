#!/usr/bin/env bash
# Time `tgdt fit --config conf/cheetah_vel.yaml` from a fresh clone: new venv (as .ci/run makes it),
# empty dataset root and text cache, so the datasets are created too. Writes the wall time and the
# zero-shot returns to results/fresh_clone_cheetah_vel.json. Run it on an otherwise idle machine.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
git clone -q "$repo" "$work/clone"
cd "$work/clone"
python3 -m venv .venv && . .venv/bin/activate
pip install -q torch==2.13.0 -e .
export TGDT_DATA="$work/data" TGDT_TEXT_CACHE="$work/text"
start=$(date +%s)
tgdt fit --config conf/cheetah_vel.yaml > "$work/fit.log" 2>&1
wall=$(( $(date +%s) - start ))
python - "$wall" "$repo/results/fresh_clone_cheetah_vel.json" <<'PY'
import glob, json, os, platform, subprocess, sys
# the fit's last evaluation (the config's max_steps), whatever the step count
result = max(glob.glob("runs/tgdt/cheetah_vel/version_*/zero_shot/val_step*.json"),
             key=lambda p: int(p.rsplit("val_step", 1)[1].split(".")[0]))
r = json.load(open(result))
out = {
    "what": "tgdt fit --config conf/cheetah_vel.yaml from a fresh clone, empty TGDT_DATA and TGDT_TEXT_CACHE",
    "commit": subprocess.check_output(["git", "rev-parse", "--short", "HEAD"], text=True).strip(),
    "machine": f"{platform.machine()}, {os.cpu_count()} CPU cores",
    "wall_s": int(sys.argv[1]),
    "step": r.get("global_step"),
    "zero_shot_mean_return": r["mean_return"],
    "zero_shot_per_task": {k: v["mean_return"] for k, v in r["tasks"].items()},
}
tmp = sys.argv[2] + ".tmp"  # atomic: a stopped run leaves the old JSON whole
json.dump(out, open(tmp, "w"), indent=2)
os.replace(tmp, sys.argv[2])
print(json.dumps(out, indent=2))
PY

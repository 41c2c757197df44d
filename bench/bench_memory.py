"""Peak resident memory of each benchmark's default fit, phase by phase, written as JSON.

    python bench/bench_memory.py --out bench/results/memory_cpu.json
    python bench/bench_memory.py --out /tmp/m.json --benchmarks ml45 --steps 1000   # the whole default fit

Each benchmark runs ``tgdt fit --config conf/<benchmark>.yaml`` in a fresh process, shortened to
``--steps`` training steps with a zero-shot evaluation every ``--steps / 2`` (the default fit
evaluates twice, at steps 500 and 1000), so every phase of the default fit is there at its full size:
the same data, text cache, batch, model and evaluation (all test tasks x 50 episodes, Meta-World
in its waves). The only thing shorter is the number of training steps; ``--steps 1000`` (1500 on
Ant-dir) is the default fit itself. A thread samples the process's resident memory every 0.2 s
and records the peak of each phase:
- ``start``: Python, torch, Lightning and the frozen MiniLM, up to the data module's setup;
- ``data``: loading the datasets (``OfflineDataModule.setup``);
- ``training``: the text cache and the training steps;
- ``evaluation``: the zero-shot evaluations (``tgdt.evaluation.evaluate``), each one's peak.
``peak_mb`` is the whole process's peak (``getrusage``, the figure GNU time reports), ``peak_by_phase_mb``
the sampled one per phase.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BENCHMARKS = ("cheetah_vel", "cheetah_dir", "ant_dir", "ml10", "ml45")


def worker(benchmark: str, steps: int, root: str) -> dict:
    from tgdt.utils.memory import resident_mb

    phase = ["start"]
    peaks: dict[str, float] = {}
    evaluations: list[float] = []

    def sample() -> None:
        while True:
            now = resident_mb() or 0.0
            peaks[phase[0]] = max(peaks.get(phase[0], 0.0), now)
            if phase[0] == "evaluation":
                evaluations[-1] = max(evaluations[-1], now)
            time.sleep(0.2)

    threading.Thread(target=sample, daemon=True).start()

    from tgdt import evaluation
    from tgdt.data import datamodule

    def in_phase(owner, name: str, inside: str, after: str) -> None:
        function = getattr(owner, name)

        def wrapped(*args, **kwargs):
            phase[0] = inside
            if inside == "evaluation":
                evaluations.append(0.0)
            try:
                return function(*args, **kwargs)
            finally:
                phase[0] = after

        setattr(owner, name, wrapped)

    in_phase(datamodule.OfflineDataModule, "setup", "data", "training")
    in_phase(evaluation, "evaluate", "evaluation", "training")
    from tgdt.cli import main

    start = time.perf_counter()
    main(["fit", "--config", str(REPO / "conf" / f"{benchmark}.yaml"), "--trainer.max_steps", str(steps),
          "--data.init_args.steps_per_epoch", str(max(1, steps // 2)), "--trainer.default_root_dir", root,
          # a config's DT-only last phase (Ant-dir: 200 steps) is lighter than the steps before it and may not fit
          # in a short fit: its share of the steps is kept, at least one step before it
          "--model.dt_only_steps", str(_dt_only_share(benchmark, steps)),
          "--trainer.logger.init_args.save_dir", root, "--trainer.enable_progress_bar", "false"])
    return {"peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "peak_by_phase_mb": {k: round(v, 1) for k, v in peaks.items()},
            "evaluation_peaks_mb": [round(v, 1) for v in evaluations], "wall_s": round(time.perf_counter() - start, 1)}


def _dt_only_share(benchmark: str, steps: int) -> int:
    """conf/<benchmark>.yaml's ``model.dt_only_steps`` scaled to a fit of ``steps`` steps (0 when it has none)."""
    from omegaconf import OmegaConf

    config = OmegaConf.load(REPO / "conf" / f"{benchmark}.yaml")
    n, total = config.model.get("dt_only_steps", 0), config.trainer.max_steps
    return min(steps - 1, round(steps * n / total)) if n else 0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", required=True, help="JSON file to write")
    parser.add_argument("--benchmarks", nargs="+", default=list(BENCHMARKS), choices=BENCHMARKS)
    parser.add_argument("--steps", type=int, default=100, help="training steps of each fit (evaluating every steps/2)")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.steps < 2:
        parser.error(f"--steps must be at least 2 (two evaluations, as the default fit), got {args.steps}")
    if args.worker:
        with tempfile.TemporaryDirectory() as root:
            print("BENCH-RESULT " + json.dumps(worker(args.worker, args.steps, root)), flush=True)
        return

    import torch

    from tgdt.utils.io import write_text_atomic
    from tgdt.utils.machine import cpu

    result = {
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                    "cpu_count": os.cpu_count(), "torch": torch.__version__, "cpu": cpu(),
                    "threads": os.environ.get("OMP_NUM_THREADS", "unset")},
        "revision": subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True,
                                   text=True, check=False).stdout.strip(),
        "steps": args.steps, "benchmarks": {},
    }
    for benchmark in args.benchmarks:
        done = subprocess.run([sys.executable, __file__, "--worker", benchmark, "--steps", str(args.steps), "--out", "-"],
                              capture_output=True, text=True, check=False, cwd=REPO)
        lines = [line for line in done.stdout.splitlines() if line.startswith("BENCH-RESULT ")]
        if done.returncode or not lines:
            raise SystemExit(f"the {benchmark} fit failed:\n{done.stderr[-2000:]}")
        result["benchmarks"][benchmark] = json.loads(lines[-1][len("BENCH-RESULT "):])
        print(f"  {benchmark}: peak {result['benchmarks'][benchmark]['peak_mb']:.0f} MB", file=sys.stderr, flush=True)
        write_text_atomic(args.out, json.dumps(result, indent=2) + "\n")  # each benchmark kept as it lands


if __name__ == "__main__":
    main()

"""Where a zero-shot evaluation's model time goes, and how low it can go on this CPU, as JSON.

    python bench/bench_decode.py --out bench/results/decode_cpu_epyc_avx2.json

One evaluation step decodes every environment's context at once (5 Cheetah-vel test tasks x 50
episodes = 250 contexts of up to 20 steps, conf/cheetah_vel.yaml's model, freshly initialised: the
time does not depend on the weights). This measures, in one process at ``--threads``:
- the time of one decode call of the full 20-step window, for each chunk size of
  ``TGDTPolicy.chunk_size`` (the chunks are timed in turn, ``--repeats`` times, and the median kept),
  with the actions checked equal to the unchunked ones;
- the floating-point operations of a whole 200-step evaluation's decode calls (counted by
  ``torch.utils.flop_counter.FlopCounterMode`` at each window length: the window grows for the first
  19 steps), and this CPU's dense matrix-multiply rate on a 2048 x 2048 product and on the decoder's
  own feed-forward shape;
- from those, the model time that a 200-step evaluation could not go below at that rate.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def _gflops(fn, flops: float, repeats: int = 10) -> float:
    fn()
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return flops * repeats / (time.perf_counter() - start) / 1e9


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", required=True, help="JSON file to write")
    parser.add_argument("--threads", type=int, default=2, help="torch threads (the evaluation's, in bench_tgdt.py)")
    parser.add_argument("--chunks", type=int, nargs="+", default=[250, 125, 64, 32, 16], help="chunk sizes to time")
    parser.add_argument("--repeats", type=int, default=12, help="timed calls per chunk size (the first 2 are dropped)")
    args = parser.parse_args()
    if args.threads < 1 or args.repeats < 3 or min(args.chunks) < 1:
        raise SystemExit(f"--threads must be >= 1, --repeats >= 3 and every --chunks >= 1, got {args.threads}, "
                         f"{args.repeats} and {args.chunks}")

    import torch
    from torch.utils.flop_counter import FlopCounterMode

    import bench_tgdt
    from tgdt.evaluation import write_result, zero_shot_tasks
    from tgdt.policy import TGDTPolicy
    from tgdt.tasks import TaskStats, load_suite
    from tgdt.utils.machine import cpu

    default_chunk = TGDTPolicy.chunk_size
    module, _ = bench_tgdt._setup(args.threads)
    module.eval()
    suite = load_suite("cheetah_vel")
    stats = {int(t): TaskStats(**s) for t, s in module.evaluation_context["train_stats"].items()}
    tasks = zero_shot_tasks(suite, stats)
    episodes = 50
    policy = TGDTPolicy(module, [t.description for t in tasks for _ in range(episodes)],
                        [t.target_return for t in tasks for _ in range(episodes)])
    n, k = len(policy.texts), policy.k
    g = torch.Generator().manual_seed(0)

    def window(steps: int) -> dict:
        return {"states": torch.randn(n, steps, policy.state_dim, generator=g),
                "actions": torch.rand(n, steps, policy.act_dim, generator=g) * 2 - 1,
                "returns_to_go": torch.randn(n, steps, 1, generator=g),
                "timesteps": torch.arange(100, 100 + steps).repeat(n, 1),
                "mask": torch.ones(n, steps, dtype=torch.bool)}

    full = window(k)
    times: dict[int, list[float]] = {c: [] for c in args.chunks}
    reference = None
    with torch.no_grad():
        for _ in range(args.repeats):
            for c in args.chunks:  # in turn, so that a slow spell of the machine falls on every size
                policy.chunk_size = c
                start = time.perf_counter()
                actions = policy._predict(full)
                times[c].append(time.perf_counter() - start)
                if reference is None:
                    reference = actions
                if (actions - reference).abs().max() > 1e-5:
                    raise SystemExit(f"chunk size {c} changed the actions by {(actions - reference).abs().max():.2e}")
        # the FLOPs of one 200-step evaluation: window lengths 1..K, then K for the rest of the episode
        flops_at = {}
        for steps in range(1, k + 1):
            counter = FlopCounterMode(display=False)
            with counter:
                policy._predict(window(steps))
            flops_at[steps] = counter.get_total_flops()
    horizon = suite.episode_length
    episode_flops = sum(flops_at[min(t + 1, k)] for t in range(horizon))
    a, b = torch.randn(2048, 2048), torch.randn(2048, 2048)
    x, w = torch.randn(n * 3 * k, 128), torch.randn(512, 128)  # the decoder's feed-forward on every token
    with torch.no_grad():
        square = _gflops(lambda: a @ b, 2 * 2048 ** 3)
        ffn_shape = _gflops(lambda: torch.nn.functional.linear(x, w), 2 * x.shape[0] * 128 * 512)
    median_ms = {str(c): 1000 * statistics.median(v[2:]) for c, v in times.items()}
    result = {
        "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count(), "torch": torch.__version__, "cpu": cpu(),
                    "load_average_1min_at_start": os.getloadavg()[0]},
        "threads": args.threads, "contexts": n, "context_length": k, "episode_length": horizon,
        "default_chunk_size": default_chunk,  # what a rollout uses unless told otherwise
        "decode_call_ms_full_window": median_ms,
        "decode_call_min_ms_full_window": {str(c): 1000 * min(v[2:]) for c, v in times.items()},
        "speedup_of_chunk_vs_one_call": {str(c): median_ms[str(max(args.chunks))] / median_ms[str(c)] for c in args.chunks},
        "gflop_per_decode_call_full_window": flops_at[k] / 1e9,
        "gflop_per_evaluation": episode_flops / 1e9,
        "matmul_gflops_per_s": {"square_2048": square, f"ffn_{x.shape[0]}x128x512": ffn_shape},
        "model_seconds_floor_at_square_rate": episode_flops / (square * 1e9),
        "note": "the floor counts matrix multiplies and attention at the best dense rate measured here; "
                "layer norms, GELU, the environments and Python come on top",
    }
    write_result(result, args.out)  # atomically
    print(result)


if __name__ == "__main__":
    main()

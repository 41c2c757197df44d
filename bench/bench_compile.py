"""Does ``torch.compile`` (inductor) speed up TG-DT's training step on this CPU? Written as JSON.

    python bench/bench_compile.py --out bench/results/compile_cpu.json

Two measurements at 1 thread, eager and compiled timed alternately in one process (so a loaded
machine slows both alike), after each variant's warm-up (compilation excluded):
- one pre-norm block with cross-attention, forward + backward, at the shapes of TBM's pairs
  (32 x 61 tokens, width 128, 136 text keys): eager, ``compile(dynamic=False)``, ``compile(dynamic=True)``;
- the full TG-DT step (TBC + TBM + DT, bench_tgdt.py's config and batches) with every block compiled
  (``dynamic=True``: the number of distinct texts and their length change from batch to batch).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def block_ms(repeats: int) -> dict:
    import torch

    from tgdt.model.layers import Attention, Block, FeedForward

    w = 128

    def make():
        torch.manual_seed(0)
        return Block(w, Attention(w, 1, 0.0), FeedForward(w, 0.1), Attention(w, 1, 0.0), dropout=0.1)

    x = torch.randn(32, 61, w, requires_grad=True)
    mask = torch.ones(32, 61, dtype=torch.bool)
    kv = (torch.randn(32, 1, 136, w), torch.randn(32, 1, 136, w))
    kv_mask = torch.ones(32, 136, dtype=torch.bool)
    variants = {"eager": make(), "compiled_static": make(), "compiled_dynamic": make()}
    variants["compiled_static"].compile(dynamic=False)
    variants["compiled_dynamic"].compile(dynamic=True)
    for block in variants.values():  # warm-up: compilation happens here
        for _ in range(5):
            block(x, mask, kv, kv_mask).sum().backward()
    times = {name: [] for name in variants}
    for _ in range(repeats):  # alternate, so that load on the machine falls on every variant alike
        for name, block in variants.items():
            start = time.perf_counter()
            for _ in range(10):
                block(x, mask, kv, kv_mask).sum().backward()
            times[name].append((time.perf_counter() - start) / 10 * 1000)
    return {name: float(sorted(t)[len(t) // 2]) for name, t in times.items()}  # median ms per forward + backward


def step_rate(steps: int) -> dict:
    import torch

    sys.path.insert(0, str(REPO / "bench"))
    import bench_tgdt

    from tgdt.model.layers import Block

    out = {}
    for name in ("eager", "compiled_blocks"):
        module, batches = bench_tgdt._setup(1, steps + 3)
        if name == "compiled_blocks":
            torch._dynamo.config.recompile_limit = 64  # the block is one code object, called with ~10 signatures
            for m in module.modules():
                if isinstance(m, Block):
                    m.compile(dynamic=True)
        module.train()
        optimizer = torch.optim.AdamW([p for p in module.parameters() if p.requires_grad], lr=1e-4)

        def step(batch, module=module, optimizer=optimizer):
            loss = module.model_step(batch)["loss"]
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()

        for b in batches:  # warm-up pass: compilation (and recompilation per shape) happens here
            step(b)
        start = time.perf_counter()
        for b in batches:  # the same batches again, timed
            step(b)
        out[name] = len(batches) / (time.perf_counter() - start)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True)
    p.add_argument("--repeats", type=int, default=7, help="alternating rounds of 10 block passes per variant")
    p.add_argument("--steps", type=int, default=20, help="training steps per variant (each timed after a warm-up pass)")
    args = p.parse_args()
    import os

    import torch

    torch.set_num_threads(1)
    result = {"machine": {"platform": platform.platform(), "cpu_count": os.cpu_count(), "torch": torch.__version__,
                          "load_average_1min_at_start": os.getloadavg()[0]},
              "threads": 1, "block_fwd_bwd_ms": block_ms(args.repeats), "training_steps_per_s": step_rate(args.steps)}
    b, s = result["block_fwd_bwd_ms"], result["training_steps_per_s"]
    result["speedup"] = {"block_static": b["eager"] / b["compiled_static"], "block_dynamic": b["eager"] / b["compiled_dynamic"],
                         "training_step": s["compiled_blocks"] / s["eager"]}
    sys.path.insert(0, str(REPO))
    from tgdt.utils.io import write_text_atomic

    write_text_atomic(args.out, json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()

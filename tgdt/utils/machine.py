"""What CPU a measurement ran on: its model and the instruction sets that decide what bf16 is worth.

bf16 autocast is fast only where the CPU multiplies bf16 in hardware (Intel AMX, AVX-512 BF16);
elsewhere (e.g. an AVX2-only AMD EPYC) PyTorch converts to fp32 and back around every operation and
a bf16 training step is many times slower than fp32 (README, performance section). Timings from
different CPUs are not comparable, so every bench JSON records this beside its figures.
"""

from __future__ import annotations

import os
import platform
from pathlib import Path

# the flags of /proc/cpuinfo that matter here, in order of what they enable
VECTOR_FLAGS = ("amx_bf16", "amx_tile", "avx512_bf16", "avx512f", "avx2")


def cpu(cpuinfo: str | Path = "/proc/cpuinfo") -> dict:
    """{"model": the CPU's model name, "vector_flags": those of VECTOR_FLAGS it has, "cores": os.cpu_count()}."""
    model, flags = platform.processor() or platform.machine(), set()
    try:
        text = Path(cpuinfo).read_text()
    except OSError:  # not Linux: the model is what platform says, the flags unknown
        return {"model": model, "vector_flags": None, "cores": os.cpu_count()}
    for line in text.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "model name" and value.strip():
            model = value.strip()
        elif key.strip() == "flags":
            flags = set(value.split())
    return {"model": model, "vector_flags": [f for f in VECTOR_FLAGS if f in flags], "cores": os.cpu_count()}


def bf16_in_hardware(info: dict) -> bool | None:
    """Whether the CPU multiplies bf16 natively (None: unknown)."""
    flags = info.get("vector_flags")
    return None if flags is None else bool({"amx_bf16", "avx512_bf16"} & set(flags))

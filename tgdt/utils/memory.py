"""Resident memory: give freed heap back to the operating system, and read the process's peak."""

from __future__ import annotations

import gc


def release_memory() -> None:
    """Collect garbage and return the freed heap to the operating system.

    Without it glibc keeps the pages of freed objects (a Meta-World evaluation wave's 25 simulators,
    ~500 MB) in the process, so resident memory climbs with every wave although nothing is alive.
    ``malloc_trim`` exists only in glibc; elsewhere this only collects.
    """
    gc.collect()
    try:
        import ctypes

        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass


def resident_mb() -> float | None:
    """This process's resident memory now (Linux ``/proc``; None elsewhere), in MB."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None

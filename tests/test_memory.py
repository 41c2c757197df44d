"""release_memory gives a freed heap back to the operating system (what keeps Meta-World's evaluation waves from piling up)."""

import sys

import pytest

from tgdt.utils.memory import release_memory, resident_mb

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc_trim and /proc")


def test_release_memory_returns_a_fragmented_heap():
    blocks = [bytearray(1024) for _ in range(300_000)]  # ~300 MB of small blocks on the heap
    keep = blocks[::64]  # one block in 64 stays alive: the heap's top is never free, so glibc keeps the pages
    del blocks
    import gc

    gc.collect()
    held = resident_mb()
    release_memory()
    released = held - resident_mb()
    assert released > 150, f"released {released:.0f} MB of ~290 MB freed"
    assert len(keep) == 300_000 // 64 + 1

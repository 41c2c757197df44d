import os

# Tests run on the CPU with 2 cores; keep BLAS and torch from oversubscribing them.
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "disable")

# A frozen text encoder keeps its token states on disk; tests keep theirs out of the user's cache.
import tempfile  # noqa: E402

os.environ.setdefault("TGDT_TEXT_CACHE", tempfile.mkdtemp(prefix="tgdt-text-cache-"))

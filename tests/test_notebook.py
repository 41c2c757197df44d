"""notebooks/few_shot.ipynb runs top to bottom (shrunk by TGDT_NOTEBOOK_QUICK=1), as committed."""

import os
from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).resolve().parents[1] / "notebooks" / "few_shot.ipynb"


@pytest.mark.slow
def test_the_few_shot_notebook_executes(monkeypatch):
    nbformat = pytest.importorskip("nbformat", reason="the notebook extra: pip install -e '.[notebook]'")
    from nbclient import NotebookClient

    monkeypatch.setenv("TGDT_NOTEBOOK_QUICK", "1")
    monkeypatch.setenv("OMP_NUM_THREADS", os.environ.get("OMP_NUM_THREADS", "1"))  # an oversubscribed kernel crawls
    nb = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(NOTEBOOK.parent)}}).execute()
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert "zero-shot: return" in text and "few-shot:  return" in text and "30 steps; trained:" in text
    images = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if "image/png" in o.get("data", {})]
    assert len(images) == 2  # before/after and the rollout

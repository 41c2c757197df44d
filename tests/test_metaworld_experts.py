"""The scripted-expert measurement script, run for real (slow: ~1 minute)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).parents[1] / "scripts" / "metaworld_experts.py"


@pytest.mark.slow
def test_experts_reach_90_percent_on_ml10_training_tasks_with_the_goal_hidden(tmp_path):
    out = tmp_path / "experts.json"
    subprocess.run([sys.executable, str(SCRIPT), "--benchmark", "ml10", "--goals", "10", "--out", str(out)], check=True, timeout=600)
    result = json.loads(out.read_text())
    rates = {task["name"]: task["success_rate"] for task in result["tasks"].values()}
    assert len(rates) == 10
    assert all(rate >= 0.9 for rate in rates.values()), rates
    assert result["mean_success_rate"] >= 0.9

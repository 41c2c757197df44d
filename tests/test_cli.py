"""The real ``tgdt`` console script, run as a user runs it."""

import json
import os
import shutil
import subprocess
import sys

import pytest

from tgdt.cli import main


def _tgdt(*args: str) -> subprocess.CompletedProcess:
    exe = shutil.which("tgdt")  # the installed console script; fall back to the module in a bare checkout
    cmd = [exe, *args] if exe else [sys.executable, "-m", "tgdt.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, env={**os.environ, "COLUMNS": "200"})


def test_tasks_lists_the_suite_and_its_test_descriptions():
    result = _tgdt("tasks", "--benchmark", "cheetah_vel")
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "tgdt/CheetahVel-v0" in out and "goal_velocity (m/s)" in out
    assert "test tasks (5): [2, 7, 15, 23, 26]" in out
    for task in (2, 7, 15, 23, 26):
        assert f"task {task}: This is the Cheetah-vel task" in out
    assert "[expected_return]" in out  # no statistics given: the slot stays open, visibly


def test_tasks_fills_test_descriptions_from_training_statistics(tmp_path):
    stats = {"benchmark": "ml10", "tasks": {str(t): {"episode_length": 200, "expected_return": 1000.0 + t}
                                            for t in (0, 9, 19, 29, 33, 36, 39, 40, 48, 49)}}
    path = tmp_path / "stats.json"
    path.write_text(json.dumps(stats))
    result = _tgdt("tasks", "--benchmark", "ml10", "--stats", str(path))
    assert result.returncode == 0, result.stderr
    mean = sum(1000.0 + t for t in (0, 9, 19, 29, 33, 36, 39, 40, 48, 49)) / 10
    assert "task 24: This is the handle-press task, which targets pressing a handle down." in result.stdout
    assert f"expected return of {mean:.1f}" in result.stdout


@pytest.mark.parametrize(
    "args, message",
    [
        (["tasks", "--benchmark", "cheetah_speed"], "unknown benchmark 'cheetah_speed'; available: ant_dir"),
        (["tasks", "--benchmark", "cheetah_vel", "--stats", "missing.json"], "missing.json"),
        (["tasks", "--benchmark", "cheetah_vel", "--stats", __file__], "test_cli.py: not a JSON file"),
    ],
)
def test_bad_input_is_one_clear_line(args, message, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err and err.startswith("tgdt tasks: error:")


def test_tasks_fills_test_descriptions_from_training_datasets(tmp_path, monkeypatch):
    import numpy as np

    from tgdt import zoo
    from tgdt.data.store import Episode, write_task_dataset

    monkeypatch.setenv("TGDT_DATA", str(tmp_path))
    for task, reward in ((0, 2.0), (1, 3.0)):  # returns 40 and 60 over 20 steps
        episode = Episode(
            observations=np.zeros((21, 17), np.float32), actions=np.zeros((20, 6), np.float32),
            rewards=np.full(20, reward), terminations=np.zeros(20, bool), truncations=np.r_[np.zeros(19, bool), True],
            meta={"task": task, "description": "x"},
        )
        write_task_dataset("cheetah_dir", "expert", task, [episode], "tgdt/CheetahDir-v0", {"task": task},
                           zoo.registry_version("cheetah_dir"), "fake", root=tmp_path)
    result = _tgdt("tasks", "--benchmark", "cheetah_dir", "--from-data", "expert")
    assert result.returncode == 0, result.stderr
    assert "running backward as fast as possible" in result.stdout
    assert "episode length of 20, and yield an expected return of 60.0. This demonstration yields a return of 60.0." in result.stdout
    missing = _tgdt("tasks", "--benchmark", "cheetah_dir", "--from-data", "medium")
    assert missing.returncode == 2 and "no complete dataset tgdt/cheetah_dir/medium/task-00-v0" in missing.stderr


def test_fit_with_a_bad_option_value_says_so_in_one_line(capsys, tmp_path):
    from pathlib import Path

    config = Path(__file__).resolve().parents[1] / "conf" / "cheetah_vel.yaml"
    assert main(["fit", "--config", str(config), "--data.init_args.quality", "best",
                 "--trainer.default_root_dir", str(tmp_path), "--trainer.logger.init_args.save_dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == "tgdt fit: error: unknown quality 'best'; qualities: expert, medium, mixed"


def test_model_options_typed_on_the_command_line_are_found_in_every_spelling():
    from tgdt.lightning_cli import _model_options_typed

    argv = ["fit", "--config", "c.yaml", "--model.lr", "1e-4", "--model.init_args.dt_only_steps=200",
            "--trainer.max_steps", "5", "--model.class_path", "x", "--data.init_args.batch_size", "4"]
    assert _model_options_typed(argv) == ["lr", "dt_only_steps"]

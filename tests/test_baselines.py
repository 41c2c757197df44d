"""The baselines: their configs, the real CLI at a tiny budget, and that each one uses what it is conditioned on."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

REPO = Path(__file__).resolve().parents[1]
BASELINES = ("oracle_dt", "prompt_dt", "language_bc")


def test_baseline_configs_are_in_sync_with_the_benchmark_configs():
    import sys

    sys.path.insert(0, str(REPO / "scripts"))
    from baseline_configs import configs

    written = configs()
    assert len(written) == 3 * len(list((REPO / "conf").glob("*.yaml")))
    for path, text in written.items():
        assert path.exists(), f"{path} missing: run python scripts/baseline_configs.py"
        assert path.read_text() == text, f"{path} is stale: run python scripts/baseline_configs.py"


def _tiny(data: Path) -> list[str]:
    return ["--data.init_args.quality", "expert", "--data.init_args.data_root", str(data),
            "--data.init_args.collect_missing", "false", "--data.init_args.batch_size", "4",
            "--data.init_args.steps_per_epoch", "2", "--data.init_args.context_length", "5",
            "--model.init_args.width", "16", "--model.init_args.layers", "1", "--model.init_args.warmup_steps", "2",
            "--model.init_args.eval_episodes", "2", "--trainer.max_steps", "4", "--trainer.check_val_every_n_epoch", "2",
            "--trainer.enable_progress_bar", "false", "--trainer.enable_model_summary", "false"]


def _fit(name: str, data: Path, out: Path) -> Path:
    from tgdt.cli import main

    code = main(["fit", "--config", str(REPO / "conf" / "baselines" / name / "cheetah_vel.yaml"), *_tiny(data),
                 "--trainer.default_root_dir", str(out), "--trainer.logger.init_args.save_dir", str(out)])
    assert code == 0
    [ckpt] = out.glob("**/checkpoints/last.ckpt")
    return ckpt


@pytest.mark.parametrize("name", BASELINES)
def test_baseline_fits_and_tests_through_the_cli(name, tiny_vel, tmp_path, monkeypatch):
    from tgdt.cli import main
    from tgdt.model.zero_shot import ZeroShotModule

    monkeypatch.setenv("TGDT_DATA", str(tiny_vel))  # Prompt-DT's test prompts: test-task expert data
    ckpt = _fit(name, tiny_vel, tmp_path / "run")
    [evaluation] = (tmp_path / "run").glob("**/zero_shot/val_step4.json")  # the validation loop evaluated it
    assert set(json.loads(evaluation.read_text())["tasks"]) == {"2", "7", "15", "23", "26"}
    module = ZeroShotModule.from_checkpoint(ckpt)  # the checkpoint names its class
    assert type(module).__name__ == {"oracle_dt": "OracleDTModule", "prompt_dt": "PromptDTModule",
                                     "language_bc": "LanguageBCModule"}[name]
    assert main(["test", "--ckpt_path", str(ckpt), "--episodes", "1", "--tasks", "7", "--output", str(tmp_path / "t.json")]) == 0
    result = json.loads((tmp_path / "t.json").read_text())
    assert list(result["tasks"]) == ["7"] and np.isfinite(result["mean_return"])


def test_a_baseline_checkpoint_is_refused_by_adapt(tiny_vel, tmp_path, capsys):
    from tgdt.cli import main

    ckpt = _fit("oracle_dt", tiny_vel, tmp_path / "run")
    assert main(["adapt", "--ckpt_path", str(ckpt), "--strategy", "few-shot", "--episodes", "1"]) != 0
    assert "fine-tunes TG-DT checkpoints only" in capsys.readouterr().err


def test_task_vectors():
    from tgdt.baselines.oracle import task_vector
    from tgdt.tasks import load_suite

    assert task_vector(load_suite("cheetah_vel"), 2).tolist() == pytest.approx([load_suite("cheetah_vel").parameters[2]])
    assert task_vector(load_suite("cheetah_dir"), 1).tolist() == [-1.0]
    ant = load_suite("ant_dir")
    assert task_vector(ant, 6) == pytest.approx([np.cos(ant.parameters[6]), np.sin(ant.parameters[6])])
    ml10 = task_vector(load_suite("ml10"), 24)
    assert ml10.shape == (50,) and ml10[24] == 1 and ml10.sum() == 1


def test_prompt_is_the_end_of_its_trajectory_with_its_own_returns_to_go():
    """mxu34/prompt-dt's cut: the K* steps before the last one."""
    from tgdt.baselines.prompt_dt import prompt_of
    from tgdt.data.store import Episode

    rewards = np.arange(10, dtype=np.float64)
    e = Episode(observations=np.arange(11 * 2, dtype=np.float32).reshape(11, 2) / 100, actions=np.zeros((10, 1), np.float32),
                rewards=rewards, terminations=np.zeros(10, bool), truncations=np.r_[np.zeros(9, bool), True])
    p = prompt_of(e, 3, np.zeros(2, np.float32), np.ones(2, np.float32), rtg_scale=10.0)
    assert p["timesteps"].tolist() == [6, 7, 8] and p["mask"].all()
    assert p["returns_to_go"][:, 0] == pytest.approx([(6 + 7 + 8 + 9) / 10, (7 + 8 + 9) / 10, (8 + 9) / 10])
    assert p["states"][0] == pytest.approx([0.12, 0.13])  # observation 6, normalised by (0, 1)
    short = prompt_of(e, 12, np.zeros(2, np.float32), np.ones(2, np.float32), rtg_scale=1.0)
    assert short["mask"].tolist() == [False] * 3 + [True] * 9  # left-padded as the main steps are


def _two_task_batch(b: int = 32, k: int = 1, state_dim: int = 3, act_dim: int = 2):
    """Two tasks with the same states whose actions differ only by task: +0.5 / -0.5 (one step: no earlier
    action gives the task away)."""
    g = torch.Generator().manual_seed(0)
    tasks = torch.arange(b) % 2
    actions = (0.5 - tasks.float())[:, None, None].expand(b, k, act_dim).clone()
    states = torch.randn(b // 2, k, state_dim, generator=g).repeat_interleave(2, 0)  # samples 2i, 2i+1: the same
    return {"states": states, "actions": actions,
            "returns_to_go": torch.zeros(b, k, 1), "timesteps": torch.arange(k).expand(b, k).clone(),
            "mask": torch.ones(b, k, dtype=torch.bool), "task": tasks}


def _fit_batch(loss_fn, params, steps: int = 150) -> float:
    opt = torch.optim.Adam(params, lr=3e-3)
    for _ in range(steps):
        opt.zero_grad()
        loss = loss_fn()
        loss.backward()
        opt.step()
    return float(loss)


def _conditioned_model(kind: str, batch: dict, conditioned: bool):
    """(parameters, loss function) of a tiny baseline given its conditioning, or a blank one in its place."""
    from tgdt.baselines.language_bc import FiLMConfig, FiLMPolicy
    from tgdt.baselines.trunk import DTConfig, PrefixDT
    from tgdt.model.tgdt import masked_action_mse

    b = len(batch["task"])
    if kind == "language_bc":
        model = FiLMPolicy(FiLMConfig(state_dim=3, act_dim=2, text_width=8, width=32, layers=2, dropout=0.0))
        text = torch.randn(2, 8)[batch["task"]] if conditioned else torch.zeros(b, 8)
        return model.parameters(), lambda: masked_action_mse(model(batch["states"], text), batch["actions"], batch["mask"])
    extra = {"task_dim": 1} if kind == "oracle_dt" else {"prompt_length": 2}
    model = PrefixDT(DTConfig(state_dim=3, act_dim=2, context_length=4, width=32, layers=1, dropout=0.0,
                              attention_dropout=0.0, **extra))
    if kind == "oracle_dt":  # the task as +-1
        prefix = lambda: model.prefix(task=(batch["task"].float()[:, None] * 2 - 1) * conditioned)  # noqa: E731
    else:  # each task's prompt shows its own actions
        prompt = {"states": torch.zeros(b, 2, 3), "actions": batch["actions"][:, :2] * conditioned,
                  "returns_to_go": torch.zeros(b, 2, 1), "timesteps": torch.tensor([198, 199]).expand(b, 2).clone(),
                  "mask": torch.ones(b, 2, dtype=torch.bool)}
        prefix = lambda: model.prefix(prompt=prompt)  # noqa: E731
    return model.parameters(), lambda: masked_action_mse(model(batch, prefix()), batch["actions"], batch["mask"])


@pytest.mark.parametrize("conditioned", [True, False])
@pytest.mark.parametrize("kind", BASELINES)
def test_each_baseline_reads_what_it_is_conditioned_on(kind, conditioned):
    """Told the task (a task token, a prompt of the task, its description's embedding), a baseline
    separates two tasks that share their states; with a blank in its place it cannot (MSE 0.25)."""
    torch.manual_seed(0)
    params, loss = _conditioned_model(kind, _two_task_batch(), conditioned)
    final = _fit_batch(loss, params)
    assert final < 0.02 if conditioned else final > 0.2


def test_the_oracle_refuses_a_text_it_was_not_given_by_the_evaluation(tiny_vel, tmp_path):
    from tgdt.model.zero_shot import ZeroShotModule

    module = ZeroShotModule.from_checkpoint(_fit("oracle_dt", tiny_vel, tmp_path / "run"))
    with pytest.raises(ValueError, match="is told the task, not the text"):
        module.make_policy(["Run forward at 1.5 m/s."], [0.0])
    [task] = module.zero_shot_tasks([7])
    policy = module.make_policy([task.description], [task.target_return])
    assert policy.act(np.zeros(17, np.float32)[None]).shape == (1, 6)


def test_prompt_dt_test_prompts_come_from_the_test_task_and_are_seeded(tiny_vel, tmp_path, monkeypatch):
    from tgdt.model.zero_shot import ZeroShotModule

    monkeypatch.setenv("TGDT_DATA", str(tiny_vel))
    ckpt = _fit("prompt_dt", tiny_vel, tmp_path / "run")
    module = ZeroShotModule.from_checkpoint(ckpt)
    first = module.test_prompts([7, 15])
    again = ZeroShotModule.from_checkpoint(ckpt).test_prompts([7, 15])  # seeded: another load draws the same
    assert all(np.array_equal(first[t]["states"], again[t]["states"]) for t in (7, 15))
    from tgdt.data.datamodule import OfflineDataModule

    reads = []
    monkeypatch.setattr(OfflineDataModule, "few_shot_episodes", lambda *a, **k: reads.append(a) or [])
    assert module.test_prompts([15, 7])[7] is first[7] and not reads  # drawn once per module, not per evaluation
    assert not np.array_equal(first[7]["states"], first[15]["states"])
    assert first[7]["timesteps"].tolist() == [6, 7, 8, 9, 10]  # the end of a 12-step episode, before its last step


@pytest.mark.slow  # CI's slow stage installs the plots extra (scikit-learn's t-SNE)
def test_plot_embeddings_writes_the_figure_and_its_similarities(tiny_vel, tiny_vel_ckpt, tmp_path, monkeypatch):
    from tgdt.cli import main
    from tgdt.embeddings import alignment_features
    from tgdt.model.lightning import TGDTModule

    monkeypatch.setenv("TGDT_DATA", str(tiny_vel))
    out = tmp_path / "emb.png"
    assert main(["plot", "embeddings", "--ckpt_path", str(tiny_vel_ckpt), "--segments", "3", "--output", str(out)]) == 0
    assert out.stat().st_size > 0
    summary = json.loads(out.with_suffix(".json").read_text())
    assert summary["benchmark"] == "cheetah_vel" and summary["segments_per_task"] == 3
    features = alignment_features(TGDTModule.from_checkpoint(tiny_vel_ckpt), segments_per_task=3)
    n_tasks = len(features["tasks"])
    assert features["text_features"].shape[0] == n_tasks and features["behaviour_features"].shape[0] == 3 * n_tasks
    assert np.allclose(np.linalg.norm(features["behaviour_features"], axis=1), 1, atol=1e-5)
    assert not np.allclose(features["matched_cosine"], features["mismatched_cosine"])


def test_test_asks_for_a_fixed_return_when_target_is_a_number(tiny_vel_ckpt, tmp_path, capsys):
    """Prompt-DT's own targets are fixed returns (e.g. 0 on Cheetah-vel): --target takes a number too."""
    from tgdt.cli import main

    out = tmp_path / "t.json"
    assert main(["test", "--ckpt_path", str(tiny_vel_ckpt), "--episodes", "1", "--tasks", "7", "--target", "0",
                 "--output", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["zero_shot_target"] == 0.0 and result["tasks"]["7"]["target_return"] == 0.0
    with pytest.raises(SystemExit):
        main(["test", "--ckpt_path", str(tiny_vel_ckpt), "--target", "best"])
    assert "must be a number or one of expert_mean" in capsys.readouterr().err


def test_tables_3_and_4_say_the_steps_their_runs_trained_for(tmp_path, monkeypatch):
    """A row of runs older than today's config says so; a row of mixed configs says it per cell."""
    import sys

    sys.path.insert(0, str(REPO / "scripts"))
    import experiments

    monkeypatch.setattr(experiments, "ROOT", tmp_path)  # the results move; today's configs stay the code's
    today = experiments.config_steps("cheetah_vel")
    assert today == 1600  # conf/cheetah_vel.yaml as shipped

    def variant(mean, step):
        return {"mean": mean, "std": 1.0, "seeds": {str(s): {"step": step} for s in range(3)}}

    def write(folder, variants):
        (tmp_path / "results").mkdir(exist_ok=True)
        report = {"benchmarks": {"cheetah_vel": {"dataset": {"expert": {"mean_return": -22.1}}, "variants": variants}}}
        (tmp_path / "results" / f"{folder}.json").write_text(json.dumps(report))

    def expert_row():  # Cheetah-vel's row of the expert table (the mixed table, with no runs here, follows it)
        return next(line for line in experiments.quality_tables().splitlines() if line.startswith("| cheetah_vel"))

    write("quality_expert", {"full": variant(-200.0, 1000), "text_off": variant(-150.0, 1000)})
    write("quality_expert_weight_dt10", {"full": variant(-30.0, 1000)})
    row = expert_row()
    assert row.startswith("| cheetah_vel | 1000 (today 1600) | -200.0 +- 1.0 |") and "steps)" not in row
    write("quality_expert_weight_dt10", {"full": variant(-30.0, today)})  # one column refitted at today's config
    row = expert_row()
    assert row.startswith("| cheetah_vel | per cell (today 1600) | -200.0 +- 1.0 (1000 steps) |")
    assert "| -30.0 +- 1.0 |" in row and "-150.0 +- 1.0 (1000 steps)" in row
    write("quality_expert", {"full": variant(-200.0, today)})
    write("quality_expert_weight_dt10", {"full": variant(-30.0, today)})
    row = expert_row()
    assert row.startswith("| cheetah_vel | 1600 | -200.0 +- 1.0 |")


def test_experiments_list_every_missing_run_as_one_command(tmp_path, monkeypatch):
    import subprocess
    import sys

    sys.path.insert(0, str(REPO / "scripts"))
    import experiments

    unfinished_here = len(experiments.missing(["table3"]))  # in this checkout, before ROOT moves below
    table1 = experiments.runs_of("table1")
    assert len(table1) == 5 * 5 * 3  # benchmarks x methods x seeds
    assert {spec.split(":")[1] for _, _, spec in table1} == {"full", "text_off", "prompt_dt", "language_bc", "oracle_dt"}
    table4 = [experiments.command(*r) for r in experiments.runs_of("table4", seeds=[0])]
    assert "RUNS=runs/quality_mixed EXTRA='--data.init_args.quality mixed' scripts/acceptance_runs.sh ant_dir:prompt_dt:0" in table4
    monkeypatch.setattr(experiments, "ROOT", tmp_path)  # a finished run is not listed again
    done = tmp_path / "runs" / "quality_expert" / "cheetah_vel" / "no_tbm" / "seed1"
    done.mkdir(parents=True)
    (done / "done.json").write_text("{}")
    assert experiments.finished("quality_expert", "cheetah_vel:no_tbm:1")
    assert not experiments.finished("quality_expert", "cheetah_vel:no_tbm:2")
    kept = tmp_path / "results" / "runs" / "quality_expert" / "cheetah_vel" / "no_tbm" / "seed2"  # a fresh clone's
    kept.mkdir(parents=True)  # committed copy (scripts/keep_runs.sh) counts as finished: it resumes, not reruns
    (kept / "done.json").write_text("{}")
    assert experiments.finished("quality_expert", "cheetah_vel:no_tbm:2")
    assert not experiments.finished("quality_expert", "cheetah_vel:no_tbm:0")
    out = subprocess.run([sys.executable, str(REPO / "scripts" / "experiments.py"), "table3", "--list"], capture_output=True,
                         text=True, check=True).stdout.splitlines()
    assert all(line.startswith("RUNS=runs/quality_expert EXTRA='--data.init_args.quality expert' ") for line in out)
    assert len(out) == unfinished_here  # a finished table lists nothing, not a blank line
    # TG-DT on expert data is a run of table 3 and of table 4: listed (and trained) once
    both = [experiments.command(*r) for r in experiments.missing(["table3", "table4"])]
    assert len(both) == len(set(both))
    assert sum(line.endswith("scripts/acceptance_runs.sh cheetah_vel:full:0") and "runs/quality_expert " in line for line in both) == 1
    # the expert-data setting of the Cheetah families is a folder of its own, with its option
    assert ("RUNS=runs/quality_expert_weight_dt10 EXTRA='--data.init_args.quality expert --model.weight_dt 10' "
            "scripts/acceptance_runs.sh cheetah_dir:full:0") in both


def test_experiments_figure4_draws_table1_seed0_from_its_checkpoint_or_its_zoo_copy(tmp_path, monkeypatch):
    import sys

    sys.path.insert(0, str(REPO / "scripts"))
    import experiments

    monkeypatch.setattr(experiments, "ROOT", tmp_path)
    assert experiments.missing(["figure4"]) == []  # no runs of its own
    # a fresh clone has no checkpoints: the zoo's copy of the same run (scripts/publish_model.py)
    assert experiments.figure4_sources() == {b: ["--model", f"zoo:{b}-medium"] for b in ("cheetah_vel", "ant_dir")}
    ckpt = tmp_path / "runs" / "acceptance" / "ant_dir" / "full" / "seed0" / "version_0" / "checkpoints" / "last.ckpt"
    ckpt.parent.mkdir(parents=True)
    ckpt.write_bytes(b"")
    sources = experiments.figure4_sources()
    assert sources["ant_dir"] == ["--ckpt_path", str(ckpt)] and sources["cheetah_vel"][0] == "--model"
    from tgdt import zoo

    for benchmark in experiments.FIGURE4:  # each zoo name exists (one weights file or safetensors shards)
        assert f"{benchmark}-medium" in zoo.model_names()
        entry = zoo.model_entry(f"{benchmark}-medium")
        assert all((REPO / "zoo" / entry["folder"] / f).exists() for f in entry["files"])
    calls = []
    monkeypatch.setattr(experiments.subprocess, "run", lambda cmd, **kw: calls.append(cmd) or type("R", (), {"returncode": 0}))
    experiments.report("figure4", set())
    assert [c[c.index("--output") + 1] for c in calls] == [
        str(tmp_path / "results" / "figures" / f"embeddings_{b}.png") for b in ("cheetah_vel", "ant_dir")]
    assert all(c[1:5] == ["-m", "tgdt.cli", "plot", "embeddings"] for c in calls)


def test_experiments_readme_tables_come_from_the_result_files(tmp_path, monkeypatch):
    import sys

    sys.path.insert(0, str(REPO / "scripts"))
    import experiments

    monkeypatch.setattr(experiments, "ROOT", tmp_path)
    (tmp_path / "results").mkdir()
    seeds = {"0": {"mean_return": 10.0}, "1": {"mean_return": 30.0}, "2": {"mean_return": 20.0}}
    (tmp_path / "results" / "quality_expert.json").write_text(json.dumps({"benchmarks": {"ant_dir": {
        "variants": {"full": {"seeds": seeds, "mean": 20.0, "std": 8.2}, "no_tbm": {"seeds": {"1": {}}, "mean": 5.0, "std": 0.0}},
        "dataset": {"expert": {"mean_return": 309.7}}}}}))
    tables = experiments.quality_tables()
    [row] = [line for line in tables.splitlines() if line.startswith("| ant_dir") and line.endswith("| 309.7 |")]
    # no step recorded: no steps said; then TG-DT, no TBC (none yet), no TBM (one seed)
    assert row.split(" | ")[1:5] == ["", "20.0 +- 8.2", "", "5.0 (seed 1)"]
    assert "| cheetah_vel |  |  |" in tables  # no results file of that benchmark: empty cells, no figure made up


def test_loss_gradients_measure_each_loss_on_the_shared_layers(tiny_vel_ckpt, tiny_vel, tmp_path):
    """scripts/loss_gradients.py: TBC never reaches the cross-attention; the DT loss and TBM do."""
    import sys

    sys.path.insert(0, str(REPO / "scripts"))
    import loss_gradients

    out = tmp_path / "grads.json"
    assert loss_gradients.main([str(tiny_vel_ckpt), "--batches", "2", "--batch_size", "4", "--data_root", str(tiny_vel),
                                "--out", str(out)]) == 0
    [run] = json.loads(out.read_text())["runs"]
    norms = run["gradient_norm"]
    cross = "cross-attention (matcher and decoder)"
    assert norms["loss_tbc"][cross] == 0.0
    assert norms["loss_dt"][cross] > 0 and norms["loss_tbm"][cross] > 0
    assert all(norms[loss][group] > 0 for loss in norms for group in norms[loss] if group != cross)
    assert run["ratio_to_dt"][cross]["loss_tbm"] == pytest.approx(norms["loss_tbm"][cross] / norms["loss_dt"][cross])
    assert not out.with_suffix(".tmp").exists()


@pytest.mark.slow
def test_a_baseline_run_is_continued_for_more_steps(tiny_vel, tmp_path):
    """scripts/continue_runs.sh continues a baseline run too (its table rows then match a longer TG-DT budget):
    the variant is accepted, the run resumes for STEPS more steps and stays its own class."""
    import os
    import subprocess
    import sys

    from tgdt.model.zero_shot import ZeroShotModule

    source = tmp_path / "src" / "cheetah_vel" / "oracle_dt" / "seed0"
    _fit("oracle_dt", tiny_vel, source)
    (source / "done.json").write_text(json.dumps({"wall_s": 10, "extra": " ".join(_tiny(tiny_vel))}))
    env = {**os.environ, "OMP_NUM_THREADS": "1", "SRC": str(tmp_path / "src"), "RUNS": str(tmp_path / "out"), "STEPS": "2",
           "TGDT_DATA": str(tiny_vel), "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    done = subprocess.run(["bash", str(REPO / "scripts" / "continue_runs.sh"), "cheetah_vel:oracle_dt:0"],
                          capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0 and "done cheetah_vel:oracle_dt:0" in done.stdout, done.stderr[-3000:]
    [ckpt] = (tmp_path / "out" / "cheetah_vel" / "oracle_dt" / "seed0").glob("version_*/checkpoints/last.ckpt")
    assert torch.load(ckpt, map_location="cpu", weights_only=False)["global_step"] == 6
    assert type(ZeroShotModule.from_checkpoint(ckpt)).__name__ == "OracleDTModule"

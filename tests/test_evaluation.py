"""Zero-shot evaluation on Meta-World: success read where a SAME_STEP vector env puts it."""

import numpy as np
import pytest

from tgdt.evaluation import ZeroShotTask, evaluate, step_info
from tgdt.tasks import load_suite


class RandomPolicy:
    def __init__(self, n, act_dim, seed=0):
        self.n, self.act_dim, self.rng = n, act_dim, np.random.default_rng(seed)

    def reset(self):
        pass

    def act(self, observations, rewards=None):
        assert observations.shape[0] == self.n
        return self.rng.uniform(-1, 1, size=(self.n, self.act_dim)).astype(np.float32)


def test_evaluate_runs_a_metaworld_test_task_to_the_end_and_reports_success():
    suite = load_suite("ml10")
    task = suite.test_tasks[0]
    result = evaluate(lambda texts, targets: RandomPolicy(len(texts), 4), suite, [ZeroShotTask(task, "reach", 500.0)],
                      episodes=2, seed=0)
    entry = result["tasks"][str(task)]
    assert entry["mean_length"] == suite.episode_length and len(entry["returns"]) == 2
    assert 0.0 <= result["success_rate"] <= 1.0 and "success_rate" in entry


def test_success_on_the_last_step_is_read_from_final_info():
    """The step that ends an episode: SAME_STEP autoreset moves its info to final_info."""
    done = np.array([True, False, True])
    info = {"success": np.array([0.0, 1.0, 0.0]), "_success": np.array([False, True, False]),  # env 1 still running
            "final_info": {"success": np.array([1.0, 0.0, 0.0]), "_success": np.array([True, False, True])}}
    np.testing.assert_array_equal(step_info(info, "success", done), [1.0, 1.0, 0.0])
    # every env finished (a 200-step truncation): the top level holds only reset infos, without "success"
    only_final = {"goal": np.zeros(3), "final_info": {"success": np.array([1.0, 0.0, 1.0]), "_success": np.ones(3, bool)}}
    np.testing.assert_array_equal(step_info(only_final, "success", np.ones(3, bool)), [1.0, 0.0, 1.0])
    assert step_info({}, "success", done).tolist() == [0.0, 0.0, 0.0]


def test_evaluate_counts_a_success_that_happens_on_the_last_step(monkeypatch):
    """A scripted success on step 200 only: counted (the old code crashed there, or would miss it)."""
    import gymnasium

    suite = load_suite("ml10")
    task = suite.test_tasks[0]
    original = gymnasium.vector.SyncVectorEnv.step

    def step(self, actions):
        obs, rew, term, trunc, info = original(self, actions)
        final = info.get("final_info")
        if final is not None and "success" in final:
            final["success"] = np.ones_like(final["success"])  # success only at the end
        elif "success" in info:
            info["success"] = np.zeros_like(info["success"])
        return obs, rew, term, trunc, info

    monkeypatch.setattr(gymnasium.vector.SyncVectorEnv, "step", step)
    result = evaluate(lambda texts, targets: RandomPolicy(len(texts), 4), suite, [ZeroShotTask(task, "reach", 500.0)],
                      episodes=2, seed=0)
    assert result["success_rate"] == pytest.approx(1.0)


class ObservationPolicy:
    """Acts from the observation alone (no state across steps): the same actions in any batch."""

    sizes = []

    def __init__(self, n, act_dim):
        self.n, self.act_dim = n, act_dim
        ObservationPolicy.sizes.append(n)

    def reset(self):
        pass

    def act(self, observations, rewards=None):
        return np.tanh(observations[:, : self.act_dim] * 3.0).astype(np.float32)


def test_evaluation_in_waves_of_environments_gives_the_same_episodes():
    suite = load_suite("cheetah_dir")
    tasks = [ZeroShotTask(0, "forward", 100.0), ZeroShotTask(1, "backward", 100.0)]
    ObservationPolicy.sizes = []
    whole = evaluate(lambda texts, targets: ObservationPolicy(len(texts), 6), suite, tasks, episodes=3, seed=5)
    waves = evaluate(lambda texts, targets: ObservationPolicy(len(texts), 6), suite, tasks, episodes=3, seed=5, max_envs=4)
    assert ObservationPolicy.sizes == [6, 4, 2]  # at most 4 environments alive at once
    for task in ("0", "1"):
        assert whole["tasks"][task]["returns"] == waves["tasks"][task]["returns"]
    assert len(set(whole["tasks"]["0"]["returns"])) == 3  # each episode its own reset seed


def test_evaluation_refuses_a_wave_of_no_environments():
    with pytest.raises(ValueError, match="max_envs must be a positive number of environments or None, got 0"):
        evaluate(lambda texts, targets: ObservationPolicy(len(texts), 6), load_suite("cheetah_dir"),
                 [ZeroShotTask(0, "forward", 100.0)], episodes=1, max_envs=0)


def _manual(suite, task, seed, act_dim, **kw):
    """One episode of ObservationPolicy in a plain env: per-step infos."""
    env = suite.make_env(task, **kw)
    obs, _ = env.reset(seed=seed)
    policy, infos, done = ObservationPolicy(1, act_dim), [], False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy.act(obs[None])[0])
        infos.append(info)
        done = terminated or truncated
    return infos


def test_cheetah_vel_evaluation_reports_the_velocity_achieved_against_the_goal():
    suite = load_suite("cheetah_vel")
    tasks = [ZeroShotTask(2, "slow", -50.0), ZeroShotTask(26, "fast", -50.0)]
    result = evaluate(lambda texts, targets: ObservationPolicy(len(texts), 6), suite, tasks, episodes=2, seed=3)
    for j, t in enumerate(tasks):
        entry = result["tasks"][str(t.task)]
        manual = [np.mean([i["x_velocity"] for i in _manual(suite, t.task, 3 + 2 * j + e, 6)]) for e in range(2)]
        assert entry["velocities"] == pytest.approx(manual, abs=1e-4)
        assert entry["goal_velocity"] == suite.parameters[t.task]
    g = result["goal_following"]
    assert g["requested"] == [suite.parameters[2], suite.parameters[26]]
    assert g["mean_absolute_error"] == pytest.approx(np.mean(np.abs(np.array(g["achieved"]) - g["requested"])), abs=1e-3)


def test_ant_dir_evaluation_reports_the_heading_of_the_displacement():
    suite = load_suite("ant_dir")
    task = suite.test_tasks[0]
    result = evaluate(lambda texts, targets: ObservationPolicy(len(texts), 8), suite, [ZeroShotTask(task, "go", 100.0)],
                      episodes=1, seed=0)
    infos = _manual(suite, task, 0, 8)
    heading = np.degrees(np.arctan2(np.mean([i["y_velocity"] for i in infos]), np.mean([i["x_velocity"] for i in infos]))) % 360
    entry = result["tasks"][str(task)]
    assert entry["heading_deg"] == pytest.approx(heading, abs=1e-3)
    error = abs((heading - np.degrees(suite.parameters[task]) + 180) % 360 - 180)
    assert entry["heading_error_deg"] == pytest.approx(error, abs=1e-3)


def test_metaworld_time_to_success_is_the_first_successful_step(monkeypatch):
    import gymnasium

    suite = load_suite("ml10")
    task = suite.test_tasks[0]
    original, calls = gymnasium.vector.SyncVectorEnv.step, {"n": 0}

    def step(self, actions):  # success from step 7 on, in every env
        obs, rew, term, trunc, info = original(self, actions)
        calls["n"] += 1
        for where in (info, info.get("final_info", {})):
            if "success" in where:
                where["success"] = np.full_like(where["success"], float(calls["n"] >= 7))
        return obs, rew, term, trunc, info

    monkeypatch.setattr(gymnasium.vector.SyncVectorEnv, "step", step)
    result = evaluate(lambda texts, targets: RandomPolicy(len(texts), 4), suite, [ZeroShotTask(task, "reach", 500.0)],
                      episodes=2, seed=0)
    assert result["tasks"][str(task)]["mean_time_to_success"] == 7.0 and result["success_rate"] == 1.0


def test_train_task_eval_gives_training_tasks_their_own_training_description(tmp_path, monkeypatch):
    """scripts/train_task_eval.py: each training task with the text its trajectories carry; test tasks refused."""
    import json
    import sys
    from pathlib import Path

    from tgdt.model.lightning import TGDTModule
    from tgdt.tasks import TaskStats, describe_trajectory

    repo = Path(__file__).resolve().parents[1]
    monkeypatch.syspath_prepend(str(repo / "scripts"))
    import train_task_eval

    module = TGDTModule.from_pretrained("cheetah_vel-medium")
    suite = module.evaluation_suite()
    train = suite.train_tasks[3]
    (todo,) = train_task_eval.training_tasks_to_evaluate(module, [train])
    stats = TaskStats(**{int(t): s for t, s in module.evaluation_context["train_stats"].items()}[train])
    target = module.training_targets()[train]
    assert (todo.task, todo.target_return) == (train, target)
    assert todo.description == describe_trajectory(suite, train, stats, target).text
    assert f"{suite.parameters[train]:.1f}" in todo.description  # its own goal, not a neighbour's
    with pytest.raises(ValueError, match="is not a training task"):
        train_task_eval.training_tasks_to_evaluate(module, [suite.test_tasks[0]])

    out = tmp_path / "train.json"
    monkeypatch.setattr(sys, "argv", ["train_task_eval.py", "--model", "zoo:cheetah_vel-medium", "--tasks", str(train),
                                      "--episodes", "1", "--out", str(out)])
    train_task_eval.main()
    result = json.loads(out.read_text())
    row = result["tasks"][str(train)]
    assert result["zero_shot_target"] == "data_mean" and set(result["tasks"]) == {str(train)}
    assert row["goal_velocity"] == pytest.approx(suite.parameters[train]) and row["data_mean_return"] is not None


def test_text_reliance_reads_another_tasks_text_and_bins_by_episode_step(tmp_path, monkeypatch, tiny_vel, tiny_vel_ckpt):
    """scripts/text_reliance.py: own vs another training task's description, per step bin, into one JSON."""
    import json
    import sys
    from pathlib import Path

    import numpy as np
    from torch.utils.data import DataLoader

    from tgdt.data.datamodule import datamodule_from_context
    from tgdt.model.lightning import TGDTModule
    from tgdt.reliance import other_task_texts

    repo = Path(__file__).resolve().parents[1]
    monkeypatch.syspath_prepend(str(repo / "scripts"))
    import text_reliance

    module = TGDTModule.from_checkpoint(tiny_vel_ckpt)
    data = datamodule_from_context(module.evaluation_context, data_root=str(tiny_vel))
    batch = next(iter(DataLoader(data._stream(), batch_size=8)))
    texts = other_task_texts(batch, data.train_episodes, np.random.default_rng(0))
    own_task = {d: t for t, eps in data.train_episodes.items() for e in eps for d in [e.meta["description"]]}
    assert all(own_task[x] != t for x, t in zip(texts, batch["task"].tolist()))  # never the sample's own task

    out = tmp_path / "reliance.json"
    monkeypatch.setattr(sys, "argv", ["text_reliance.py", "--ckpt_path", str(tiny_vel_ckpt), "--data_root", str(tiny_vel),
                                      "--segments", "16", "--out", str(out)])
    text_reliance.main()
    result = json.loads(out.read_text())
    opening = result["draws"]["windows opening at step 0"]
    assert set(opening) == {"all steps", "steps 0-2", "steps 3-9"}  # a 5-step window opening at step 0 ends at step 4
    rows = [r for draw in result["draws"].values() for r in draw.values()]
    assert all(r["ratio"] == r["other_task_text_mse"] / r["own_text_mse"] for r in rows)
    assert any(r["ratio"] != 1.0 for r in rows)  # the other text reaches the decoder (own texts give exactly 1)


def test_guidance_acts_on_the_contrast_of_the_text_and_no_text_actions(tiny_vel_ckpt):
    """``guidance`` w: the policy's action is a_text + w (a_text - a_none), clipped to [-1, 1]; 0 is a_text."""
    import torch

    from tgdt.model.lightning import TGDTModule
    from tgdt.policy import TGDTPolicy

    module = TGDTModule.from_checkpoint(tiny_vel_ckpt)
    text = module.zero_shot_tasks()[0].description
    observations = np.random.default_rng(0).normal(size=(3, module.model.cfg.state_dim)).astype(np.float32)
    module.hparams["guidance"] = 2.0
    guided = TGDTPolicy(module, [text], 0.0)
    for t, obs in enumerate(observations):
        action = guided.act(obs[None], None if t == 0 else np.ones(1))
        real = slice(max(0, guided.k - t - 1), guided.k)
        context = {key: value[:, real] for key, value in guided.context.items()}  # what the policy acted on
        with torch.no_grad():  # the causal decoder never reads the newest action, which act() wrote
            a_text = module.model.decode(context, guided.text, last_only=True)[:, -1].numpy()
            a_none = module.model.decode(context, None, last_only=True)[:, -1].numpy()
        assert np.allclose(action, np.clip(a_text + 2.0 * (a_text - a_none), -1.0, 1.0), atol=1e-5)
        assert not np.allclose(action, a_text)
    module.hparams["guidance"] = 0.0
    plain = TGDTPolicy(module, [text], 0.0)
    action = plain.act(observations[0][None])
    with torch.no_grad():
        context = {key: value[:, -1:] for key, value in plain.context.items()}
        assert np.allclose(action, module.model.decode(context, plain.text, last_only=True)[:, -1].numpy(), atol=1e-6)


def _tiny_vel_fit(data_root, run, text_dropout: float) -> list[str]:
    from conftest import tiny_fit

    return tiny_fit("cheetah_vel", data_root, run, "--model.eval_episodes", "1", "--model.eval_tasks", "[7]",
                    "--model.text_dropout", str(text_dropout), "--trainer.check_val_every_n_epoch", "100")


def test_guidance_sweep_evaluates_each_weight_of_a_text_dropout_fit(tiny_vel, tmp_path, capsys):
    """scripts/guidance_sweep.py: one JSON per run and weight, a summary per weight, the same return as
    ``tgdt test --guidance``; a model trained without text dropout is refused in one line by both."""
    import json
    import sys
    from pathlib import Path

    from tgdt.cli import main

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    import guidance_sweep

    run = tmp_path / "runs" / "full" / "seed0"
    assert main(_tiny_vel_fit(tiny_vel, run, 0.5)) == 0
    (run / "done.json").write_text("{}")
    out = tmp_path / "summary.json"
    assert guidance_sweep.main([str(tmp_path / "runs"), "--weights", "0", "3", "--out", str(out)]) == 0
    [none, strong] = [json.loads(p.read_text()) for p in sorted(run.glob("version_0/zero_shot/guidance_step4_w*.json"))]
    assert (none["guidance"], strong["guidance"]) == (0.0, 3.0)
    assert none["mean_return"] != strong["mean_return"]  # the weight reaches the actions
    summary = json.loads(out.read_text())["weights"]
    assert summary["3"]["per_seed"] == {"seed0": strong["mean_return"]}
    [ckpt] = run.glob("version_0/checkpoints/last.ckpt")
    assert main(["test", "--ckpt_path", str(ckpt), "--guidance", "3", "--output", str(tmp_path / "t.json")]) == 0
    tested = json.loads((tmp_path / "t.json").read_text())
    assert (tested["mean_return"], tested["guidance"]) == (strong["mean_return"], 3.0)
    # the fit's own weight (0) takes the fit's last evaluation when there is one: the same episodes
    assert main(["test", "--ckpt_path", str(ckpt), "--output", str(run / "version_0/zero_shot/val_step4.json")]) == 0
    for p in run.glob("version_0/zero_shot/guidance_step4_w*.json"):
        p.unlink()
    assert guidance_sweep.main([str(tmp_path / "runs"), "--weights", "0"]) == 0
    again = json.loads((run / "version_0/zero_shot/guidance_step4_w0.json").read_text())
    assert again["reused"] == "val_step4.json" and again["mean_return"] == none["mean_return"]
    # a fit without text dropout has no trained no-text branch to guide with
    plain = tmp_path / "plain" / "full" / "seed0"
    assert main(_tiny_vel_fit(tiny_vel, plain, 0.0)) == 0
    (plain / "done.json").write_text("{}")
    with pytest.raises(SystemExit) as err:
        guidance_sweep.main([str(tmp_path / "plain"), "--weights", "1"])
    assert "needs a model trained with text_dropout > 0" in str(err.value) and "\n" not in str(err.value)
    [ckpt] = plain.glob("version_0/checkpoints/last.ckpt")
    capsys.readouterr()
    assert main(["test", "--ckpt_path", str(ckpt), "--guidance", "1"]) == 2
    [line] = [x for x in capsys.readouterr().err.splitlines() if x.strip()]
    assert line.startswith("tgdt test: error: guidance 1.0 needs a model trained with text_dropout > 0"), line


def test_reference_policies_act_as_named_through_the_one_evaluation():
    """reference_return's "zero" policy is zero torque at every step (the return of a hand-rolled zero-action
    episode with the same reset seeds), "random" is not, and an unknown kind is refused in one line."""
    from tgdt.evaluation import reference_return
    from tgdt.tasks import load_suite

    suite = load_suite("cheetah_vel")
    task = suite.test_tasks[0]
    zero = reference_return(suite, [task], episodes=2, seed=5, kind="zero")
    expected = []
    for episode in range(2):
        env = suite.make_env(task)
        env.reset(seed=5 + episode)  # evaluate resets episode i with seed + i
        total, done = 0.0, False
        while not done:
            _, reward, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape, np.float32))
            total += reward
            done = terminated or truncated
        expected.append(total)
    assert np.isclose(zero["mean_return"], np.mean(expected))
    random = reference_return(suite, [task], episodes=2, seed=5, kind="random")
    assert not np.isclose(random["mean_return"], zero["mean_return"])
    with pytest.raises(ValueError, match="reference policy 'still' is unknown; one of random, zero"):
        reference_return(suite, [task], episodes=1, kind="still")


def test_reference_policies_script_refuses_a_val_split_of_test_tasks(capsys):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    import reference_policies

    with pytest.raises(SystemExit) as exit_info:
        reference_policies.main(["ant_dir", "--val", "ant_dir=6,14"])  # 6 is a test task
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "error: --val ant_dir: val_tasks must be training tasks of 'ant_dir'; got [6, 14]" in err


def test_data_speeds_reads_the_forward_velocity_the_env_reports(monkeypatch):
    """scripts/data_speeds.py: a stored trajectory's speed is the env's x_velocity, from its observations alone."""
    from pathlib import Path

    from tgdt.data.store import Episode

    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[1] / "scripts"))
    import data_speeds

    suite = load_suite("cheetah_vel")
    env = suite.make_env(26)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    observations, actions, velocities = [obs], [], []
    for t in range(200):  # a gait that drifts: a bang-bang action on a slow clock
        a = np.where(np.sin(t / 3 + np.arange(6)) > 0, 1.0, -1.0) * rng.uniform(0.5, 1, 6)
        obs, reward, _, _, info = env.step(a.astype(np.float32))
        observations.append(obs), actions.append(a), velocities.append(info["x_velocity"])
    e = Episode(np.array(observations), np.array(actions), np.zeros(200), np.zeros(200, bool), np.zeros(200, bool))
    assert abs(np.mean(velocities)) > 0.1  # it moves
    assert data_speeds.speeds([e])[0] == pytest.approx(np.mean(velocities), abs=0.01)
    close = [i for i in range(e.observations.shape[1])
             if abs(e.observations[1:, i].mean() - np.mean(velocities)) < 0.01]
    assert close == [data_speeds.FORWARD_VELOCITY]  # no other observation entry would pass by chance
    report = data_speeds.split_report(suite, {26: [e, e]})
    assert report["tasks"][26]["mean_velocity"] == pytest.approx(np.mean(velocities), abs=0.01)
    assert report["tasks"][26]["trajectory_mean_abs_error"] == pytest.approx(abs(np.mean(velocities) - 2.025), abs=0.01)

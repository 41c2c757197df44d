"""Adaptation (tgdt.adaptation): data sharing and few-shot fine-tuning of the decoder, per test task."""

import json

import lightning as L
import pytest
import torch

from tgdt.adaptation import DataSharing, FewShotFinetune, adapt, nearest_trajectories, text_features
from tgdt.adaptation.callbacks import decoder_modules
from tgdt.cli import main
from tgdt.data.datamodule import CheetahVelDataModule
from tgdt.model.lightning import TGDTModule


@pytest.fixture(scope="module")
def pretrained(tiny_vel_ckpt):
    return tiny_vel_ckpt


def _data(root, **kw):
    return CheetahVelDataModule(quality="expert", context_length=5, batch_size=4, steps_per_epoch=50,
                                data_root=str(root), collect_missing=False, **kw)


def _finetune(module, callback, root, max_steps=1000):
    trainer = L.Trainer(max_steps=max_steps, limit_val_batches=0, logger=False, enable_checkpointing=False,
                        enable_progress_bar=False, enable_model_summary=False, callbacks=[callback])
    trainer.fit(module, datamodule=(data := _data(root)))
    return trainer, data


def _snapshot(module):
    return {k: v.detach().clone() for k, v in module.state_dict().items()}


def _decoder_keys(module):
    ids = {id(p) for m in decoder_modules(module.model) for p in m.parameters()}
    return {f"model.{n}" for n, p in module.model.named_parameters(remove_duplicate=False) if id(p) in ids}


def test_few_shot_trains_the_decoder_alone_for_the_given_steps(pretrained, tiny_vel):
    module = TGDTModule.from_checkpoint(pretrained)
    before = _snapshot(module)
    callback = FewShotFinetune(task=2, episodes=2, steps=3, lr=1e-2)
    trainer, data = _finetune(module, callback, tiny_vel)
    assert trainer.global_step == 3  # the callback's steps, not the trainer's max_steps
    assert list(data.train_episodes) == [2] and len(data.train_episodes[2]) == 2  # the test task's own data
    assert len(callback.chosen) == 2
    after = _snapshot(module)
    changed = {k for k in before if not torch.equal(before[k], after[k])}
    decoder = _decoder_keys(module)
    assert changed and changed <= decoder  # buffers (queues), encoders, TBM head, momentum copies: untouched
    assert any("ffn" in k for k in changed) and any("decoder_blocks.0.self_attn" in k for k in changed)
    assert "train/loss_tbc" not in trainer.callback_metrics and "train/loss_tbm" not in trainer.callback_metrics
    # the copy keeps the statistics it was pretrained with, not ones of the few episodes
    assert module.evaluation_context["state_mean"] == TGDTModule.from_checkpoint(pretrained).evaluation_context["state_mean"]


def test_few_shot_rehearsal_keeps_the_training_tasks_at_their_share_of_the_segments(pretrained, tiny_vel):
    module = TGDTModule.from_checkpoint(pretrained)
    before = _snapshot(module)
    callback = FewShotFinetune(task=2, episodes=2, steps=3, lr=1e-2, rehearsal=0.75)
    trainer, data = _finetune(module, callback, tiny_vel)
    train_tasks = list(data.suite.train_tasks)
    assert sorted(data.train_episodes) == sorted([*train_tasks, 2]) and len(data.train_episodes[2]) == 2
    assert data.task_weights[2] == pytest.approx(0.25) and sum(data.task_weights.values()) == pytest.approx(1.0)
    drawn = [s["task"] for s in data._stream()]  # steps_per_epoch x batch_size = 200 segments
    assert 0.15 < sum(t == 2 for t in drawn) / len(drawn) < 0.35 and len(set(drawn) - {2}) > 1
    training = [e for t in train_tasks for e in data.train_episodes[t]]
    assert all("Cheetah-vel" in e.meta["description"] for e in training)  # each read with its own description
    assert module.finetuning["rehearsal"] == 0.75 and trainer.global_step == 3
    changed = {k for k in before if not torch.equal(before[k], _snapshot(module)[k])}
    assert changed and changed <= _decoder_keys(module)
    with pytest.raises(ValueError, match=r"rehearsal must be a share of the segments in \[0, 1\), got 1"):
        FewShotFinetune(task=2, rehearsal=1)


def test_few_shot_with_share_adds_the_trajectories_data_sharing_takes_to_the_test_tasks_episodes(pretrained, tiny_vel):
    sharing = DataSharing(task=26, k=3, steps=1, lr=1e-3)
    _finetune(TGDTModule.from_checkpoint(pretrained), sharing, tiny_vel)
    module = TGDTModule.from_checkpoint(pretrained)
    before = _snapshot(module)
    callback = FewShotFinetune(task=26, episodes=2, steps=3, lr=1e-2, share=3)
    trainer, data = _finetune(module, callback, tiny_vel)
    own, shared = callback.chosen[:2], callback.chosen[2:]
    assert all(c["task"] == 26 for c in own) and shared == sharing.chosen  # data sharing's choice, in its order
    assert list(data.train_episodes) == [26] and len(data.train_episodes[26]) == 5
    query = module.zero_shot_tasks([26])[0].description.split(" Its corresponding")[0]
    assert all(e.meta["description"].split(" Its corresponding")[0] == query for e in data.train_episodes[26])
    assert [e.meta.get("shared_from_task") for e in data.train_episodes[26][2:]] == [c["task"] for c in shared]
    assert module.finetuning["share"] == 3 and trainer.global_step == 3
    changed = {k for k in before if not torch.equal(before[k], _snapshot(module)[k])}
    assert changed and changed <= _decoder_keys(module)
    with pytest.raises(ValueError, match="share must be a number of training trajectories >= 0, got -1"):
        FewShotFinetune(task=2, share=-1)
    with pytest.raises(ValueError, match="share is a few-shot option"):
        adapt(module, "share", [26], k=1, share=2)


def test_few_shot_tune_text_learns_an_offset_of_the_text_alone_and_the_copy_reads_it(pretrained, tiny_vel):
    fresh = TGDTModule.from_checkpoint(pretrained)
    assert fresh.model.text_shift is None and "model.text_shift" not in fresh.state_dict()  # no trained model has one
    module = TGDTModule.from_checkpoint(pretrained)
    before = _snapshot(module)
    callback = FewShotFinetune(task=2, episodes=2, steps=3, lr=1e-2, tune="text")
    trainer, data = _finetune(module, callback, tiny_vel)
    assert trainer.global_step == 3 and list(data.train_episodes) == [2]
    after = _snapshot(module)
    assert not {k for k in before if not torch.equal(before[k], after[k])}  # every weight and buffer as pretrained
    shift = module.model.text_shift
    assert shift is not None and shift.abs().max() > 0 and shift.shape[1] == module.model.cfg.width
    assert module.finetuning["trained"] == ["text_shift"] and module.finetuning["tune"] == "text"
    text = [module.zero_shot_tasks([2])[0].description]
    fresh.eval(), module.eval()  # as in a rollout
    k_fresh, k_tuned = fresh.text_memory(text).kv[0][0], module.text_memory(text).kv[0][0]
    assert not torch.allclose(k_fresh, k_tuned)  # the copy's rollouts read the tuned text
    with pytest.raises(ValueError, match="tune must be one of decoder, text, got 'head'"):
        FewShotFinetune(task=2, tune="head")
    with pytest.raises(ValueError, match="tune is a few-shot option"):
        adapt(fresh, "share", [2], k=1, tune="text")
    with pytest.raises(ValueError, match="use rehearsal=0"):
        FewShotFinetune(task=2, tune="text", rehearsal=0.5)
    result = adapt(fresh, "few-shot", [2], episodes=1, steps=1, lr=1e-2, eval_episodes=1, tune="text", data_root=str(tiny_vel))
    assert result["adaptation"]["tune"] == "text" and result["adaptation"]["trained"] == ["text_shift"]
    assert fresh.model.text_shift is None  # the pretrained module is never changed


def test_data_sharing_trains_on_the_nearest_training_trajectories_described_as_the_test_task(pretrained, tiny_vel, monkeypatch):
    module = TGDTModule.from_checkpoint(pretrained)
    test_tasks = set(module.evaluation_suite().test_tasks)
    original = CheetahVelDataModule._load

    def no_test_data(self, task, quality):  # data sharing is zero-shot: no test-task data is read
        assert task not in test_tasks, f"read test task {task}'s data"
        return original(self, task, quality)

    monkeypatch.setattr(CheetahVelDataModule, "_load", no_test_data)
    reference = _data(tiny_vel)
    reference.setup("fit")
    query = module.zero_shot_tasks([26])[0].description
    keys = [(t, i) for t in sorted(reference.train_episodes) for i in range(len(reference.train_episodes[t]))]
    texts = [reference.train_episodes[t][i].meta["description"] for t, i in keys]
    sims = (text_features(module, texts) @ text_features(module, [query])[0]).tolist()
    best = sorted(zip(sims, keys), key=lambda x: -x[0])[:3]

    callback = DataSharing(task=26, k=3, steps=2, lr=1e-3)
    _, data = _finetune(module, callback, tiny_vel)
    assert [(c["task"], c["index"]) for c in callback.chosen] == [key for _, key in best]
    shared = data.train_episodes[26]
    assert len(shared) == 3 and list(data.train_episodes) == [26]
    for episode, (_, (task, index)) in zip(shared, best):
        own = reference.train_episodes[task][index]
        assert episode.meta["description"] != own.meta["description"]
        # the test task's description, quoting that trajectory's own return
        assert episode.meta["description"].split(" Its corresponding")[0] == query.split(" Its corresponding")[0]
        assert f"{own.episode_return:.1f}" in episode.meta["description"]


def test_random_retrieval_is_the_control_seeded_draws_of_training_trajectories(pretrained, tiny_vel):
    """retrieval="random": k training trajectories drawn per (seed, task), described as the test task."""
    def chosen(task, seed, retrieval="random"):
        callback = DataSharing(task=task, k=3, steps=1, lr=1e-3, retrieval=retrieval, seed=seed)
        _, data = _finetune(TGDTModule.from_checkpoint(pretrained), callback, tiny_vel)
        return [(c["task"], c["index"]) for c in callback.chosen], callback, data

    first, callback, data = chosen(26, seed=0)
    assert chosen(26, seed=0)[0] == first  # repeatable
    assert chosen(26, seed=1)[0] != first and chosen(2, seed=0)[0] != first  # redrawn per seed and per task
    assert chosen(26, seed=0, retrieval="nearest")[0] != first
    train_tasks = set(TGDTModule.from_checkpoint(pretrained).evaluation_suite().train_tasks)
    assert len(set(first)) == 3 and {t for t, _ in first} <= train_tasks
    assert all(c["similarity"] is None for c in callback.chosen)
    query = TGDTModule.from_checkpoint(pretrained).zero_shot_tasks([26])[0].description.split(" Its corresponding")[0]
    assert all(e.meta["description"].split(" Its corresponding")[0] == query for e in data.train_episodes[26])
    with pytest.raises(ValueError, match="retrieval must be one of nearest, random, got 'best'"):
        DataSharing(task=26, retrieval="best")


def test_nearest_trajectories_ranks_by_similarity_and_refuses_k_0(pretrained, tiny_vel):
    module = TGDTModule.from_checkpoint(pretrained)
    data = _data(tiny_vel)
    data.setup("fit")
    some = sorted(data.train_episodes)[3]
    query = data.train_episodes[some][1].meta["description"]
    [(task, index, sim)] = nearest_trajectories(module, query, data.train_episodes, 1)
    assert (task, index) == (some, 1) and sim == pytest.approx(1.0, abs=1e-5)  # a description is nearest itself
    with pytest.raises(ValueError, match="k must be a positive"):
        nearest_trajectories(module, query, data.train_episodes, 0)


def test_adapt_never_changes_the_pretrained_model_and_k_0_is_zero_shot(pretrained, tiny_vel):
    module = TGDTModule.from_checkpoint(pretrained)
    before = _snapshot(module)
    result = adapt(module, "few-shot", [2, 26], episodes=1, steps=2, lr=1e-2, eval_episodes=2, data_root=str(tiny_vel))
    assert all(torch.equal(before[k], v) for k, v in _snapshot(module).items())
    assert set(result["tasks"]) == {"2", "26"} and result["adaptation"]["strategy"] == "few-shot"
    assert len(result["tasks"]["2"]["adaptation"]["data"]) == 1
    zero = adapt(module, "share", [2, 26], k=0, eval_episodes=2)
    assert zero["mean_return"] == module.zero_shot([2, 26], episodes=2)["mean_return"]


def test_an_adapted_copy_meets_the_initial_states_of_the_zero_shot_evaluation(pretrained, tiny_vel):
    """With a negligible learning rate the adapted returns are the zero-shot ones, task by task, episode by episode."""
    module = TGDTModule.from_checkpoint(pretrained)
    zero = module.zero_shot([2, 26], episodes=2)
    result = adapt(module, "share", [2, 26], k=1, steps=1, lr=1e-12, eval_episodes=2, data_root=str(tiny_vel))
    for task in ("2", "26"):
        assert result["tasks"][task]["returns"] == pytest.approx(zero["tasks"][task]["returns"], abs=1e-2)


def test_tgdt_adapt_command_writes_the_test_json_with_what_was_adapted(pretrained, tiny_vel, tmp_path, capsys):
    out = tmp_path / "adapt.json"
    code = main(["adapt", "--ckpt_path", str(pretrained), "--strategy", "share", "--k", "2", "--steps", "2",
                 "--eval-episodes", "1", "--tasks", "2", "--data-root", str(tiny_vel), "--output", str(out)])
    assert code == 0
    result = json.loads(out.read_text())
    assert result["adaptation"]["k"] == 2 and result["checkpoint"] == str(pretrained)
    assert len(result["tasks"]["2"]["adaptation"]["data"]) == 2
    assert "adapted (share, k2" in capsys.readouterr().out


@pytest.mark.parametrize("args, message", [
    (["--strategy", "share", "--k", "-1"], "--k must be >= 0, got -1"),
    (["--strategy", "few-shot", "--episodes", "0"], "--episodes must be positive, got 0"),
    (["--strategy", "few-shot", "--lr", "2"], "--lr must be in (0, 1), got 2.0"),
    (["--strategy", "share", "--tasks", "3"], "task 3 is not a test task of cheetah_vel"),
    (["--strategy", "few-shot", "--retrieval", "random"], "--retrieval random applies to --strategy share only, not few-shot"),
    (["--strategy", "few-shot", "--rehearsal", "1"], "--rehearsal must be a share of the segments in [0, 1), got 1.0"),
    (["--strategy", "share", "--rehearsal", "0.5"], "--rehearsal applies to --strategy few-shot only, not share"),
    (["--strategy", "few-shot", "--share", "-2"], "--share must be >= 0 training trajectories, got -2"),
    (["--strategy", "share", "--share", "4"], "--share applies to --strategy few-shot only, not share"),
    (["--strategy", "share", "--tune", "text"], "--tune text applies to --strategy few-shot only, not share"),
    (["--strategy", "few-shot", "--tune", "text", "--rehearsal", "0.5"], "--tune text learns one offset of every text"),
])
def test_tgdt_adapt_refuses_bad_input_in_one_line(pretrained, tiny_vel, tmp_path, capsys, args, message):
    code = main(["adapt", "--ckpt_path", str(pretrained), "--steps", "1", "--eval-episodes", "1",
                 "--data-root", str(tiny_vel), "--output", str(tmp_path / "x.json"), *args])
    err = capsys.readouterr().err.strip()
    assert code == 2 and message in err and len(err.splitlines()) == 1
    assert not (tmp_path / "x.json").exists()


@pytest.mark.parametrize("make, message", [
    (lambda: FewShotFinetune(task=2, episodes=0), "episodes must be a positive"),
    (lambda: DataSharing(task=2, k=0), "k = 0 is plain zero-shot"),
    (lambda: DataSharing(task=2, steps=0), "steps must be an integer >= 1"),
    (lambda: FewShotFinetune(task=2, lr=0), "lr must be a number in (0, 1)"),
])
def test_callbacks_refuse_bad_options(make, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        make()


def test_a_callback_refuses_a_task_that_is_not_a_test_task(pretrained, tiny_vel):
    module = TGDTModule.from_checkpoint(pretrained)
    with pytest.raises(ValueError, match="task 3 is not a test task of cheetah_vel"):
        _finetune(module, FewShotFinetune(task=3, episodes=1, steps=1), tiny_vel)


def test_an_adapted_copy_can_ask_for_the_best_return_of_its_episodes(pretrained, tiny_vel):
    module = TGDTModule.from_checkpoint(pretrained)
    callback = FewShotFinetune(task=2, episodes=2, steps=1, lr=1e-3, target="episodes_max")
    _finetune(module, callback, tiny_vel)
    best = max(c["return"] for c in callback.chosen)
    [task] = module.zero_shot_tasks([2])
    assert task.target_return == pytest.approx(best, abs=1e-3) and f"{best:.1f}" in task.description
    other = module.zero_shot_tasks([26])[0]  # another task keeps the model's own target
    assert other.target_return == TGDTModule.from_checkpoint(pretrained).zero_shot_tasks([26])[0].target_return
    with pytest.raises(ValueError, match="target must be one of model, episodes_max, episodes_mean"):
        FewShotFinetune(task=2, target="best")


def test_a_text_that_quotes_no_return_takes_the_target_of_its_nearest_training_descriptions(pretrained):
    from tgdt.policy import TGDTPolicy
    from tgdt.retrieval import NEAREST_TASKS, retrieved_target_returns
    from tgdt.tasks import TaskStats, describe_trajectory

    module = TGDTModule.from_checkpoint(pretrained)
    text = "Run forward at a steady 1.5 metres per second."
    policy = TGDTPolicy(module, text)
    [retrieved] = retrieved_target_returns(module, [text])
    assert policy.target_returns.item() == pytest.approx(retrieved)
    # the targets of the nearest training tasks' descriptions bound it
    suite, targets = module.evaluation_suite(), module.training_targets()
    stats = {int(t): TaskStats(**s) for t, s in module.evaluation_context["train_stats"].items()}
    tasks = sorted(stats)
    described = [describe_trajectory(suite, t, stats[t], targets[t]).text for t in tasks]
    sims = (text_features(module, described) @ text_features(module, [text])[0]).tolist()
    nearest = [tasks[i] for i in sorted(range(len(tasks)), key=lambda i: -sims[i])[:NEAREST_TASKS]]
    assert min(targets[t] for t in nearest) - 1e-4 <= retrieved <= max(targets[t] for t in nearest) + 1e-4
    # a templated text's own return wins, and a caller's number wins over both
    quoted = module.zero_shot_tasks([2])[0]
    assert TGDTPolicy(module, quoted.description).target_returns.item() == pytest.approx(quoted.target_return, abs=0.05)
    assert TGDTPolicy(module, text, target_returns=-7.0).target_returns.item() == -7.0

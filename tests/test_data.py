"""Offline data end to end on a tiny budget: train, publish, collect, store, load, batch."""

import hashlib
import json
import shutil
from pathlib import Path

import minari
import numpy as np
import pytest
import torch

from tgdt.behaviour.config import SACConfig
from tgdt.behaviour.sac import train
from tgdt.behaviour.select import choose, write_registry
from tgdt.data.collect import collect
from tgdt.data.datamodule import CheetahDirDataModule, CheetahVelDataModule, SegmentStream
from tgdt.data.store import Episode, dataset_dir, load_task_dataset, minari_root, write_task_dataset
from tgdt.tasks import load_suite

TINY_SAC = dict(total_steps=400, learning_starts=100, eval_every=200, num_envs=2, hidden=16, batch_size=32)


@pytest.fixture(scope="module")
def tiny_zoo(tmp_path_factory):
    """A behaviour run of a few hundred steps published as a zoo with expert, medium and mixed."""
    run = tmp_path_factory.mktemp("run")
    train(SACConfig(family="cheetah_dir", **TINY_SAC), run)
    zoo = tmp_path_factory.mktemp("zoo")
    files, names = {}, []
    for path in sorted((run / "checkpoints").glob("*.safetensors")):
        key = f"behaviour/cheetah_dir/{path.stem}"
        (zoo / "behaviour" / "cheetah_dir").mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, zoo / f"{key}.safetensors")
        files[key] = {"file": f"{key}.safetensors", "sha256": hashlib.sha256(path.read_bytes()).hexdigest(), "family": "cheetah_dir"}
        names.append(key)
    datasets = {"cheetah_dir": {"expert": {"sources": [{"policy": names[-1]}]}, "medium": {"sources": [{"policy": names[0]}]},
                                "mixed": {"sources": [{"policy": n} for n in names]}},
                "cheetah_vel": {"expert": {"sources": []}}}
    write_registry(zoo, [{"files": files, "datasets": datasets}])
    return {"run": run, "zoo": zoo}


@pytest.fixture
def zoo_env(tiny_zoo, monkeypatch):
    monkeypatch.setenv("TGDT_ZOO", str(tiny_zoo["zoo"]))
    return tiny_zoo


def test_training_writes_checkpoints_log_and_resumes(tiny_zoo, tmp_path):
    log = [json.loads(line) for line in (tiny_zoo["run"] / "log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log] == [200, 400]
    assert set(log[-1]["eval_return_per_task"]) == {"0", "1"}
    # resume: continue a copy of the run to 600 steps
    run = tmp_path / "run"
    shutil.copytree(tiny_zoo["run"], run)
    train(SACConfig(family="cheetah_dir", **{**TINY_SAC, "total_steps": 400}), run, resume=True)  # nothing left to do
    with pytest.raises(ValueError, match="other settings"):
        train(SACConfig(family="cheetah_dir", **{**TINY_SAC, "total_steps": 600, "hidden": 32}), run, resume=True)
    with pytest.raises(ValueError, match="already holds a run"):
        train(SACConfig(family="cheetah_dir", **TINY_SAC), run)


def test_collect_write_and_load_through_minari(zoo_env, tmp_path):
    written = collect("cheetah_dir", "medium", episodes=2, root=tmp_path, progress=False)
    assert len(written) == 2  # both tasks; their expert data was collected first for the statistics
    assert (dataset_dir("cheetah_dir", "expert", 0, tmp_path) / "tgdt.json").exists()
    with minari_root(tmp_path):
        ds = minari.load_dataset("tgdt/cheetah_dir/medium/task-01-v0")
        assert ds.total_episodes == 2 and ds.total_steps == 400
        meta = next(iter(ds.storage.get_episode_metadata([0])))["options"]
        episode = next(ds.iterate_episodes())
    assert int(meta["task"]) == 1 and meta["quality"] == "medium"
    assert episode.observations.shape == (201, 17) and episode.actions.shape == (200, 6)
    assert meta["description"].startswith("This is the Cheetah-dir task, which targets running backward")
    assert meta["description"].endswith(f"This demonstration yields a return of {float(meta['return']):.1f}.")
    assert float(meta["return"]) == pytest.approx(float(episode.rewards.sum()))
    # sampled actions: the two episodes of a task differ
    loaded = load_task_dataset("cheetah_dir", "medium", 1, _version(), root=tmp_path)
    assert loaded.returns[0] != loaded.returns[1]


def _version():
    from tgdt import zoo

    return zoo.registry_version("cheetah_dir")


def _data_hash(root: Path) -> str:
    return hashlib.sha256(b"".join(p.read_bytes() for p in sorted(root.glob("tgdt/**/main_data.hdf5")))).hexdigest()


def test_collection_is_deterministic(zoo_env, tmp_path):
    for name, seed in (("a", 0), ("b", 0), ("c", 1)):
        collect("cheetah_dir", "expert", seed=seed, episodes=2, root=tmp_path / name, progress=False)
    assert _data_hash(tmp_path / "a") == _data_hash(tmp_path / "b")
    assert _data_hash(tmp_path / "a") != _data_hash(tmp_path / "c")


def test_datamodule_batch_shapes_and_statistics(zoo_env, tmp_path):
    dm = CheetahDirDataModule(quality="mixed", batch_size=6, data_root=str(tmp_path))
    collect("cheetah_dir", "mixed", episodes=2, root=tmp_path, progress=False)
    mixed = load_task_dataset("cheetah_dir", "mixed", 0, _version(), root=tmp_path)
    assert len({e.meta["policy"] for e in mixed.episodes}) == 2  # one episode from each of the two checkpoints
    dm.setup("fit")
    batch = next(iter(dm.train_dataloader()))
    assert batch["states"].shape == (6, 20, 17) and batch["actions"].shape == (6, 20, 6)
    assert batch["returns_to_go"].shape == (6, 20, 1) and batch["timesteps"].shape == (6, 20)
    assert batch["mask"].dtype == torch.bool and len(batch["description"]) == 6
    for own, negative, task in zip(batch["description"], batch["same_task_negative"], batch["task"]):
        assert negative != own and ("backward" in negative) == (task == 1)  # same task, another trajectory
    assert sorted(batch["task"].tolist()) == [0, 0, 0, 1, 1, 1]  # balanced over the two tasks
    state = dm.state_dict()
    assert len(state["state_mean"]) == 17 and "tasks [0, 1]" in state["statistics_from"]
    assert set(state["train_stats"]) == {0, 1}  # training tasks only: test descriptions are inferred from these
    restored = CheetahDirDataModule(quality="mixed", data_root=str(tmp_path))
    restored.load_state_dict(state)
    restored.setup("fit")
    np.testing.assert_array_equal(restored.state_mean, dm.state_mean)


def _fake_episode(task: int, length: int, rng, obs_dim=17, act_dim=6, value=None) -> Episode:
    obs = rng.normal(size=(length + 1, obs_dim)).astype(np.float32)
    if value is not None:
        obs[:] = value
    rewards = rng.normal(size=length)
    return Episode(
        observations=obs,
        actions=rng.uniform(-1, 1, size=(length, act_dim)).astype(np.float32),
        rewards=rewards,
        terminations=np.zeros(length, bool),
        truncations=np.r_[np.zeros(length - 1, bool), True],
        meta={"task": task, "quality": "expert",
              "description": f"task {task} trajectory. This demonstration yields a return of {rewards.sum():.1f}."},
    )


def test_segments_are_left_padded_with_a_mask():
    rng = np.random.default_rng(0)
    episode = _fake_episode(0, 30, rng)
    stream = SegmentStream({0: [episode]}, 20, np.zeros(17), np.ones(17), rtg_scale=10.0, quality="expert", seed=0)

    class StartAt:  # draws episode 0, then start step 25 (then the same-task negative's direction)
        def __init__(self):
            self.values = [0, 25, 0]

        def integers(self, *_):
            return self.values.pop(0)

    sample = stream.segment(0, StartAt())
    assert sample["mask"].tolist() == [False] * 15 + [True] * 5
    assert sample["timesteps"][-5:].tolist() == [25, 26, 27, 28, 29]
    assert torch.all(sample["states"][:15] == 0)
    np.testing.assert_allclose(sample["states"][15:].numpy(), episode.observations[25:30])
    rtg = np.cumsum(episode.rewards[::-1])[::-1][25:30] / 10.0
    np.testing.assert_allclose(sample["returns_to_go"][15:, 0].numpy(), rtg, rtol=1e-5)


def _write_fake_benchmark(root: Path, benchmark: str, version: str, episodes=2, length=25):
    suite = load_suite(benchmark)
    rng = np.random.default_rng(0)
    for task in suite.task_ids:
        # every observation of a test task is 1000: any of it in a batch or the statistics shows
        value = 1000.0 if task in suite.test_tasks else None
        eps = [_fake_episode(task, length, rng, value=value) for _ in range(episodes)]
        write_task_dataset(suite.family, "expert", task, eps, suite.env_id, {"task": task}, version, "fake", root=root)


def test_no_test_task_reaches_training_batches(zoo_env, tmp_path):
    from tgdt import zoo

    _write_fake_benchmark(tmp_path, "cheetah_vel", zoo.registry_version("cheetah_vel"))
    dm = CheetahVelDataModule(quality="expert", batch_size_per_task=1, data_root=str(tmp_path), collect_missing=False)
    assert dm.hparams.batch_size == 35  # one segment of each of the 35 training tasks
    dm.setup("fit")
    assert set(dm.train_episodes) == set(dm.suite.train_tasks)
    assert np.all(np.abs(dm.state_mean) < 100)  # statistics from training tasks only
    seen = []
    for _, batch in zip(range(10), dm.train_dataloader()):
        seen += batch["task"].tolist()
    assert not set(seen) & set(dm.suite.test_tasks)
    assert set(seen) == set(dm.suite.train_tasks) and len(set(np.bincount(seen)[list(dm.suite.train_tasks)])) == 1
    # test-task data only through the explicit few-shot API
    few = dm.few_shot_episodes(7, episodes=1)
    assert len(few) == 1 and np.all(few[0].observations == 1000.0)
    with pytest.raises(ValueError, match="task 8 is not a test task of cheetah_vel"):
        dm.few_shot_episodes(8, episodes=1)


def test_an_interrupted_write_leaves_nothing_loadable(zoo_env, tmp_path, monkeypatch):
    import os

    rng = np.random.default_rng(0)
    real_replace = os.replace

    def crash(src, dst):
        if str(dst).endswith("task-00-v0"):
            raise KeyboardInterrupt("power cut")
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(KeyboardInterrupt):
        write_task_dataset("cheetah_dir", "expert", 0, [_fake_episode(0, 5, rng)], "tgdt/CheetahDir-v0", {"task": 0}, _version(), "fake", root=tmp_path)
    monkeypatch.setattr(os, "replace", real_replace)
    assert not dataset_dir("cheetah_dir", "expert", 0, tmp_path).exists()
    assert not list(tmp_path.glob(".staging-*"))
    with pytest.raises(FileNotFoundError, match="no complete dataset tgdt/cheetah_dir/expert/task-00-v0"):
        load_task_dataset("cheetah_dir", "expert", 0, _version(), root=tmp_path)


def test_corrupted_or_mismatched_data_is_a_clear_error(zoo_env, tmp_path):
    rng = np.random.default_rng(0)
    write = lambda eps: write_task_dataset("cheetah_dir", "expert", 0, eps, "tgdt/CheetahDir-v0", {"task": 0}, _version(), "fake", root=tmp_path)  # noqa: E731
    path = write([_fake_episode(0, 5, rng)])
    with pytest.raises(ValueError, match="the zoo is now 'v-old'; re-collect"):
        load_task_dataset("cheetah_dir", "expert", 0, "v-old", root=tmp_path)
    with pytest.raises(ValueError, match="obs_dim is 17, the environment has 27"):
        load_task_dataset("cheetah_dir", "expert", 0, _version(), obs_dim=27, root=tmp_path)

    data = path / "data" / "main_data.hdf5"
    raw = bytearray(data.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    data.write_bytes(bytes(raw))
    with pytest.raises(ValueError, match="does not match its recorded sha256"):
        load_task_dataset("cheetah_dir", "expert", 0, _version(), root=tmp_path)

    bad = _fake_episode(0, 5, rng)
    bad.actions[2, 1] = np.nan
    write([bad])
    with pytest.raises(ValueError, match="episode 0: actions holds non-finite values"):
        load_task_dataset("cheetah_dir", "expert", 0, _version(), root=tmp_path)


def test_quality_choice_follows_the_normalised_score():
    measured = {f"step_{i:08d}": {"mean_return": r} for i, r in enumerate([-100, -50, 0, 100, 320, 500, 480])}
    chosen = choose(measured, random_return=-100.0)  # best 500: medium nearest 200 -> 100 at score 1/3
    assert chosen["expert"] == ["step_00000005"]
    assert chosen["medium"] == ["step_00000003"]
    assert chosen["mixed"][0] == "step_00000000" and chosen["mixed"][-1] == "step_00000005"
    with pytest.raises(ValueError, match="no checkpoint scores within"):
        choose({"a": {"mean_return": -100}, "b": {"mean_return": 500}}, random_return=-100.0)


@pytest.mark.parametrize("family", ["cheetah_dir", "ant_dir", "metaworld"])
def test_family_dims_match_the_environments(family):
    import gymnasium

    import tgdt.envs  # noqa: F401
    from tgdt.data.store import FAMILY_DIMS

    env_id, task = {"cheetah_dir": ("tgdt/CheetahDir-v0", 0), "ant_dir": ("tgdt/AntDir-v0", 0), "metaworld": ("tgdt/MetaWorld-v0", 40)}[family]
    env = gymnasium.make(env_id, task=task)
    assert FAMILY_DIMS[family] == (env.observation_space.shape[0], env.action_space.shape[0])


def test_a_dataset_of_the_wrong_width_is_refused(zoo_env, tmp_path):
    rng = np.random.default_rng(0)
    write_task_dataset("cheetah_dir", "expert", 0, [_fake_episode(0, 5, rng, obs_dim=20)], "tgdt/CheetahDir-v0",
                       {"task": 0}, _version(), "fake", root=tmp_path)
    with pytest.raises(ValueError, match="obs_dim is 20, the environment has 17"):
        load_task_dataset("cheetah_dir", "expert", 0, _version(), root=tmp_path)


def test_each_epoch_draws_new_segments():
    rng = np.random.default_rng(0)
    stream = SegmentStream({0: [_fake_episode(0, 30, rng)], 1: [_fake_episode(1, 30, rng)]}, 5, np.zeros(17),
                           np.ones(17), rtg_scale=1.0, quality="expert", seed=0, samples=10)
    first, second = list(stream), list(stream)
    assert len(first) == len(second) == 10
    assert [s["timesteps"][-1].item() for s in first] != [s["timesteps"][-1].item() for s in second]
    again = SegmentStream(stream.episodes, 5, np.zeros(17), np.ones(17), rtg_scale=1.0, quality="expert", seed=0, samples=10)
    assert [s["timesteps"][-1].item() for s in again] == [s["timesteps"][-1].item() for s in first]  # seeded


def test_task_weights_draw_each_task_at_its_share_and_bad_weights_are_refused():
    rng = np.random.default_rng(0)
    episodes = {t: [_fake_episode(t, 30, rng)] for t in range(4)}

    def tasks(weights, samples=2000):
        stream = SegmentStream(episodes, 5, np.zeros(17), np.ones(17), rtg_scale=1.0, quality="expert", seed=0,
                               samples=samples, task_weights=weights)
        return np.array([s["task"] for s in stream])

    drawn = tasks({0: 0.0, 1: 1.0, 2: 1.0, 3: 6.0})
    assert not (drawn == 0).any()  # weight 0: never
    assert 0.70 < np.mean(drawn == 3) < 0.80 and 0.08 < np.mean(drawn == 1) < 0.17
    balanced = tasks(None, samples=400)
    assert all(np.sum(balanced == t) == 100 for t in range(4))  # no weights: every pass one of each task
    for bad, message in (({0: 1.0, 1: 1.0}, "every task"), ({0: -1.0, 1: 1, 2: 1, 3: 1}, "weight >= 0"),
                         ({t: 0.0 for t in range(4)}, "not all be 0")):
        with pytest.raises(ValueError, match=message):
            tasks(bad)


def test_start_share_opens_that_share_of_windows_at_the_first_step():
    rng = np.random.default_rng(0)
    episodes = {t: [_fake_episode(t, 200, rng) for _ in range(3)] for t in range(2)}

    def firsts(share, samples=400):
        stream = SegmentStream(episodes, 20, np.zeros(17), np.ones(17), rtg_scale=10.0, quality="expert", seed=0,
                               samples=samples, start_share=share)
        return [s["timesteps"][0].item() if s["mask"][0] else -1 for s in stream]

    at_start = [f == 0 for f in firsts(0.5)]
    assert 0.4 < np.mean(at_start) < 0.6  # uniform windows alone open at step 0 once in 200
    assert all(f == 0 for f in firsts(1.0, samples=20))
    default = SegmentStream(episodes, 20, np.zeros(17), np.ones(17), rtg_scale=10.0, quality="expert", seed=0, samples=400)
    assert [s["timesteps"][-1].item() for s in default] == [
        s["timesteps"][-1].item() for s in SegmentStream(episodes, 20, np.zeros(17), np.ones(17), rtg_scale=10.0,
                                                          quality="expert", seed=0, samples=400, start_share=0.0)]
    assert np.mean([f == 0 for f in firsts(0.0)]) < 0.05
    with pytest.raises(ValueError, match=r"start_share must be a share in \[0, 1\].*got 1.5"):
        CheetahVelDataModule(start_share=1.5)


def test_segments_per_trajectory_share_a_trajectory_and_tasks_stay_balanced():
    rng = np.random.default_rng(0)
    episodes = {t: [_fake_episode(t, 30, rng) for _ in range(4)] for t in range(3)}
    for t, eps in episodes.items():
        for i, e in enumerate(eps):
            e.meta["description"] = f"task {t} trajectory {i}. This demonstration yields a return of {i}.0."
    stream = SegmentStream(episodes, 5, np.zeros(17), np.ones(17), rtg_scale=10.0, quality="expert", seed=0,
                           samples=12, segments_per_trajectory=2)
    samples = list(stream)
    assert len(samples) == 12
    for a, b in zip(samples[::2], samples[1::2]):
        assert a["description"] == b["description"]  # consecutive pairs: one trajectory
    assert sorted(s["task"] for s in samples) == [0] * 4 + [1] * 4 + [2] * 4
    with pytest.raises(ValueError, match="segments_per_trajectory must be a positive integer, got 0"):
        CheetahVelDataModule(segments_per_trajectory=0)


def test_evaluation_loaders_hand_over_the_test_tasks_only():
    dm = CheetahVelDataModule(collect_missing=False)
    assert list(dm.val_dataloader()) == [[2, 7, 15, 23, 26]] == list(dm.test_dataloader())
    assert (dm.state_dim, dm.act_dim, dm.context_length) == (17, 6, 20)
    assert dm.evaluation_context() is None  # nothing loaded yet: no statistics to hand out


def _stream_of(episodes, **kwargs):
    return SegmentStream(episodes, 5, np.zeros(17), np.ones(17), rtg_scale=500.0, quality="expert", seed=0, **kwargs)


def _with_return(episode, value):
    episode.rewards = np.full(episode.length, value / episode.length)
    episode.meta["description"] = f"Run. This demonstration yields a return of {value:.1f}."
    return episode


def test_same_task_negative_quotes_a_visibly_different_return():
    """Never the trajectory's own text, and at least negative_gap away: a 20-step window can see it."""
    rng = np.random.default_rng(0)
    close = {0: [_with_return(_fake_episode(0, 30, rng), r) for r in (512.3, 498.1, 505.0)]}  # medium-like
    lone = {1: [_with_return(_fake_episode(1, 30, rng), 80.0)]}  # one episode: no other trajectory at all
    spread = {2: [_with_return(_fake_episode(2, 30, rng), r) for r in (0.0, 40.0, 300.0, 900.0)]}  # mixed-like
    stream = _stream_of({**close, **lone, **spread}, negative_gap=100.0)
    quoted = lambda text: float(text.rsplit("return of ", 1)[1].rstrip("."))  # noqa: E731
    negatives = set(stream.negative_descriptions())
    seen_up = seen_down = False
    for _ in range(200):
        for task, episodes in stream.episodes.items():
            i = int(rng.integers(len(episodes)))
            own = episodes[i]
            negative = stream._other_return_description(task, i, rng)
            assert negative != own.meta["description"]
            assert abs(quoted(negative) - own.episode_return) >= 100.0 - 1e-6
            if task == 2:  # real trajectories far enough exist: one of theirs, verbatim
                assert negative in {e.meta["description"] for e in episodes}
            else:  # moved-return texts come from a small set the text encoder caches up front
                assert negative in negatives
                seen_up |= quoted(negative) > own.episode_return
                seen_down |= quoted(negative) < own.episode_return
    assert seen_up and seen_down
    assert len(negatives) <= 2 * 4  # 2 per episode of tasks 0 and 1 at most (task 2 needs none)


def test_datamodule_precomputes_every_text_a_batch_can_hold(zoo_env, tmp_path):
    collect("cheetah_dir", "expert", episodes=2, root=tmp_path, progress=False)
    dm = CheetahDirDataModule(quality="expert", batch_size=8, steps_per_epoch=20, data_root=str(tmp_path))
    dm.setup("fit")
    texts = set(dm.descriptions())
    own = set(dm.descriptions(negatives=False))  # what a model without TBM (language BC) caches
    assert own < texts
    for batch in dm.train_dataloader():
        assert set(batch["description"]) <= own and set(batch["same_task_negative"]) <= texts


def test_state_std_is_floored_and_normalised_states_are_clipped_in_training_and_acting():
    from tgdt.data.normalisation import STATE_CLIP, normalise_states, state_statistics

    rng = np.random.default_rng(0)
    observations = rng.normal(size=(500, 4)) * np.array([1.0, 2.0, 0.5, 0.0]) + np.array([0, 0, 0, 0.3])  # dim 3 constant
    mean, std = state_statistics(observations)
    assert std[3] == pytest.approx(1e-2 * observations.std(0).mean(), rel=1e-4)  # 1e-2 of the typical scale, not 1e-6
    np.testing.assert_allclose(std[:3], observations[:, :3].std(0), rtol=1e-5)
    test_state = np.array([0.0, 0.0, 100.0, 0.3 + 5.0])  # a test task moves the constant dim
    x = normalise_states(test_state, mean, std)
    assert np.all(np.abs(x) <= STATE_CLIP) and x[2] == STATE_CLIP and x[3] == STATE_CLIP
    # training segments go through the same function
    episode = _fake_episode(0, 30, rng)
    episode.observations[:, 0] = 1e6
    stream = SegmentStream({0: [episode]}, 20, np.zeros(17, np.float32), np.ones(17, np.float32), rtg_scale=10.0,
                           quality="expert", seed=0)
    sample = stream.segment(0, np.random.default_rng(0))
    assert sample["states"][sample["mask"]][:, 0].max().item() == STATE_CLIP
    # and so does the policy (a torch tensor path)
    t = normalise_states(torch.tensor(test_state, dtype=torch.float32), torch.tensor(mean), torch.tensor(std))
    np.testing.assert_allclose(t.numpy(), x.astype(np.float32), rtol=1e-6)


def test_action_targets_stay_inside_the_tanh_range():
    """Meta-World's actions are clipped to exactly +-1: a tanh head can only reach them at infinity."""
    from tgdt.data.normalisation import ACTION_LIMIT

    rng = np.random.default_rng(0)
    episode = _fake_episode(0, 30, rng, act_dim=4, obs_dim=39)
    episode.actions[::2] = 1.0
    episode.actions[1::2] = -1.0
    stream = SegmentStream({0: [episode]}, 20, np.zeros(39), np.ones(39), rtg_scale=10.0, quality="expert", seed=0)
    for _ in range(10):
        sample = stream.segment(0, rng)
        real = sample["actions"][sample["mask"]]
        assert real.abs().max().item() == pytest.approx(ACTION_LIMIT) and real.abs().max().item() < 1.0
        assert torch.isfinite(torch.atanh(real)).all()


def test_goal_words_fine_rewrites_the_training_descriptions_and_the_papers_give_back_the_stored_ones(tmp_path):
    from conftest import write_synthetic_data

    from tgdt.data.datamodule import AntDirDataModule

    write_synthetic_data(tmp_path, "ant_dir", episodes=2)
    paper = AntDirDataModule(quality="expert", data_root=str(tmp_path), collect_missing=False)
    paper.setup("fit")
    stored = {t: [e.meta["description"] for e in eps] for t, eps in paper.train_episodes.items()}
    paper._redescribe()  # the paper's words from the same statistics: the collection's own texts
    assert {t: [e.meta["description"] for e in eps] for t, eps in paper.train_episodes.items()} == stored
    fine = AntDirDataModule(quality="expert", data_root=str(tmp_path), collect_missing=False, goal_words="fine")
    fine.setup("fit")
    # task 1 is 24.4 degrees: "around 25 degrees" in the paper's words, "around 24 degrees" in fine ones
    assert "around 25 degrees" in stored[1][0] and "around 24 degrees" in fine.train_episodes[1][0].meta["description"]
    assert fine.evaluation_context()["goal_words"] == "fine"
    assert set(fine.descriptions()) - set(paper.descriptions())  # what the text encoder caches follows


def test_data_headings_summary_measures_each_trajectory_against_its_goal():
    """scripts/data_headings.py: a trajectory's heading is its mean planar torso velocity's, its error wraps at 360."""
    import sys
    from types import SimpleNamespace

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    import data_headings

    def episode(deg, ret):
        obs = np.zeros((5, 27), dtype=np.float32)
        obs[:, 13], obs[:, 14] = np.cos(np.radians(deg)), np.sin(np.radians(deg))
        return SimpleNamespace(observations=obs, episode_return=ret)

    suite = SimpleNamespace(parameters={7: np.radians(350.0)})
    got = data_headings.summary(suite, 7, [episode(10.0, 1.0), episode(300.0, 3.0)])
    assert got["goal_deg"] == 350.0
    assert got["headings_deg"] == [10.0, 300.0]
    assert got["mean_error_deg"] == pytest.approx((20.0 + 50.0) / 2, abs=1e-3)
    assert got["mean_return"] == 2.0

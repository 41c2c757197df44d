import os

# Tests run on the CPU with 2 cores; keep BLAS and torch from oversubscribing them.
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "disable")

# A frozen text encoder keeps its token states on disk; tests keep theirs out of the user's cache.
import tempfile  # noqa: E402

os.environ.setdefault("TGDT_TEXT_CACHE", tempfile.mkdtemp(prefix="tgdt-text-cache-"))


# ---- `tgdt fit` of a shipped config at a tiny budget ------------------------------------------
from pathlib import Path  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
TINY_FIT = [
    "--data.init_args.quality", "expert", "--data.init_args.collect_missing", "false",
    "--data.init_args.batch_size", "4", "--data.init_args.steps_per_epoch", "2", "--data.init_args.context_length", "5",
    "--model.width", "16", "--model.layers", "1", "--model.tbm_anchors", "2", "--model.warmup_steps", "2",
    "--model.eval_episodes", "2", "--trainer.max_steps", "4", "--trainer.check_val_every_n_epoch", "2",
    "--trainer.enable_progress_bar", "false", "--trainer.enable_model_summary", "false",
    "--model.dt_only_steps", "0",  # the configs' 600-step DT-only phase needs more than 4 steps
]


def tiny_fit(benchmark: str, data_root, out, *extra: str) -> list[str]:
    """``tgdt fit --config conf/<benchmark>.yaml`` argv at :data:`TINY_FIT`'s budget on ``data_root``'s expert
    data, logging to ``out``; ``extra`` comes last, so it overrides any of them (the last value wins)."""
    return ["fit", "--config", str(REPO / "conf" / f"{benchmark}.yaml"), "--data.init_args.data_root", str(data_root),
            "--trainer.default_root_dir", str(out), "--trainer.logger.init_args.save_dir", str(out), *TINY_FIT, *extra]


# ---- tiny synthetic datasets, written once per test session ---------------------------------
import numpy as np  # noqa: E402
import pytest  # noqa: E402


def write_synthetic_data(root, benchmark: str, episodes: int = 3, length: int = 12, constant_from: int | None = None,
                         test_tasks: bool = False):
    """Expert data of ``episodes`` short random episodes per training task, with real descriptions.

    ``test_tasks``: the test tasks get data too (what few-shot adaptation reads).

    Rewards are offset by task and episode so returns differ; observation dimensions from
    ``constant_from`` on are 0 throughout (Meta-World's unused object slots).
    """
    from tgdt import zoo
    from tgdt.data.store import FAMILY_DIMS, Episode, write_task_dataset
    from tgdt.tasks import TaskStats, describe_trajectory, load_suite

    suite = load_suite(benchmark)
    obs_dim, act_dim = FAMILY_DIMS[suite.family]
    rng = np.random.default_rng(0)
    for task in dict.fromkeys(suite.train_tasks + (suite.test_tasks if test_tasks else ())):
        data = []
        for e in range(episodes):
            observations = rng.normal(size=(length + 1, obs_dim)).astype(np.float32)
            if constant_from is not None:
                observations[:, constant_from:] = 0.0
            data.append(Episode(
                observations=observations,
                actions=rng.uniform(-1, 1, size=(length, act_dim)).astype(np.float32),
                rewards=rng.normal(size=length) + 5 * task + e,
                terminations=np.zeros(length, bool),
                truncations=np.r_[np.zeros(length - 1, bool), True],
                seed=e,
                meta={"task": task, "quality": "expert", "policy": "synthetic"},
            ))
        stats = TaskStats.from_episodes([x.episode_return for x in data], [x.length for x in data])
        for x in data:
            x.meta["return"] = x.episode_return
            x.meta["description"] = describe_trajectory(suite, task, stats, x.episode_return).text
        write_task_dataset(suite.family, "expert", task, data, suite.env_id, {"task": task},
                           zoo.registry_version(suite.family), algorithm="synthetic", root=root)
    return root


@pytest.fixture(scope="session")
def tiny_data(tmp_path_factory):
    """Cheetah-dir expert data: 3 episodes of 12 steps per task."""
    return write_synthetic_data(tmp_path_factory.mktemp("data"), "cheetah_dir")


@pytest.fixture(scope="session")
def tiny_ml10(tmp_path_factory):
    """ML10 expert data: 2 episodes of 12 steps of each of the 10 training tasks (39-d, 4-d)."""
    return write_synthetic_data(tmp_path_factory.mktemp("ml10"), "ml10", episodes=2, constant_from=20)


@pytest.fixture(scope="session")
def tiny_vel(tmp_path_factory):
    """Cheetah-vel expert data of every task, test tasks included (for few-shot adaptation): 3 x 12 steps each."""
    return write_synthetic_data(tmp_path_factory.mktemp("vel"), "cheetah_vel", test_tasks=True)


@pytest.fixture(scope="session")
def tiny_vel_ckpt(tmp_path_factory, tiny_vel):
    """A tiny TG-DT fitted by ``tgdt fit --config conf/cheetah_vel.yaml`` on :func:`tiny_vel` (4 steps)."""
    from tgdt.cli import main

    out = tmp_path_factory.mktemp("vel_fit")
    code = main(tiny_fit("cheetah_vel", tiny_vel, out, "--trainer.check_val_every_n_epoch", "100"))
    assert code == 0
    [ckpt] = out.glob("**/checkpoints/last.ckpt")
    return ckpt

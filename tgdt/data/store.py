"""Where the offline datasets live and how they are written and read: Minari, one dataset per task.

A dataset holds the episodes of one task of one family at one quality, under the Minari id
``tgdt/<family>/<quality>/task-<id>-v0`` (Meta-World ids are MT50 indices, so ``ml10`` and
``ml45`` share their common tasks' data). Each episode records, as Minari episode options, its
task id, task parameter, quality, behaviour policy, return and its templated description.

Root: ``$TGDT_DATA`` if set, else ``$MINARI_DATASETS_PATH``, else ``~/.cache/tgdt/datasets``.
Any Minari tool reads the data with that root: ``MINARI_DATASETS_PATH=<root> minari list local``.

Writes are atomic: a dataset is built under a staging root beside the real one and moved into
place in one rename, with a ``tgdt.json`` sidecar (format version, zoo registry version, shapes,
sha256 of the data) written first. A folder without a matching sidecar never loads.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np

FORMAT_VERSION = 1  # bump when what a dataset holds changes; old datasets then refuse to load
QUALITIES = ("expert", "medium", "mixed")
SIDECAR = "tgdt.json"
# (observation, action) widths of each family's environment; tests/test_data.py checks them against the envs
FAMILY_DIMS = {"cheetah_dir": (17, 6), "cheetah_vel": (17, 6), "ant_dir": (27, 8), "metaworld": (39, 4)}


def data_root() -> Path:
    """``$TGDT_DATA``, else ``$MINARI_DATASETS_PATH``, else ``~/.cache/tgdt/datasets``: a folder (or none yet)."""
    from tgdt.utils.io import check_folder

    for var in ("TGDT_DATA", "MINARI_DATASETS_PATH"):
        if os.environ.get(var):
            return check_folder(os.environ[var], f"{var}={os.environ[var]}", f"point {var} at a folder for the datasets")
    default = Path.home() / ".cache" / "tgdt" / "datasets"
    return check_folder(default, f"the data root {default}", "set TGDT_DATA to a folder for the datasets")


def dataset_id(family: str, quality: str, task: int) -> str:
    if quality not in QUALITIES:
        raise ValueError(f"unknown quality {quality!r}; qualities: {', '.join(QUALITIES)}")
    return f"tgdt/{family}/{quality}/task-{task:02d}-v0"


def dataset_dir(family: str, quality: str, task: int, root: Path | None = None) -> Path:
    return (root or data_root()) / dataset_id(family, quality, task)


@contextlib.contextmanager
def minari_root(root: Path) -> Iterator[None]:
    """Point Minari at ``root`` for the duration (it reads MINARI_DATASETS_PATH at each call)."""
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


@dataclass
class Episode:
    """One trajectory: ``observations`` has one more row than ``actions`` (the last next-state)."""

    observations: np.ndarray  # (T + 1, obs_dim)
    actions: np.ndarray  # (T, act_dim)
    rewards: np.ndarray  # (T,)
    terminations: np.ndarray  # (T,) bool
    truncations: np.ndarray  # (T,) bool
    success: np.ndarray | None = None  # (T,) Meta-World per-step success
    seed: int | None = None
    meta: dict = field(default_factory=dict)  # task, task_parameter, quality, policy, return, description

    @property
    def length(self) -> int:
        return len(self.actions)

    @property
    def episode_return(self) -> float:
        return float(self.rewards.sum())


@dataclass
class TaskDataset:
    """All episodes of one task at one quality, checked on load."""

    family: str
    quality: str
    task: int
    episodes: list[Episode]
    sidecar: dict

    @property
    def returns(self) -> np.ndarray:
        return np.array([e.episode_return for e in self.episodes])

    @property
    def lengths(self) -> np.ndarray:
        return np.array([e.length for e in self.episodes])


def write_task_dataset(
    family: str,
    quality: str,
    task: int,
    episodes: Sequence[Episode],
    env_id: str,
    env_kwargs: dict,
    registry_version: str,
    algorithm: str,
    root: Path | None = None,
) -> Path:
    """Write one task's dataset atomically; replaces an existing one."""
    import gymnasium
    import minari
    from minari.data_collector import EpisodeBuffer

    import tgdt.envs  # noqa: F401

    root = root or data_root()
    final = dataset_dir(family, quality, task, root)
    ds_id = dataset_id(family, quality, task)
    buffers = [
        EpisodeBuffer(
            id=i,
            seed=e.seed,
            options=_flat_meta(e.meta),
            observations=e.observations,
            actions=e.actions,
            rewards=e.rewards.astype(np.float64),
            terminations=e.terminations,
            truncations=e.truncations,
            infos={"success": e.success.astype(np.float64)} if e.success is not None else None,
        )
        for i, e in enumerate(episodes)
    ]
    spec = _spec_with_kwargs(gymnasium.spec(env_id), env_kwargs)  # recover_environment() rebuilds the task
    staging = Path(tempfile.mkdtemp(prefix=".staging-", dir=_ensure(root)))
    try:
        with minari_root(staging), _quiet_minari():
            minari.create_dataset_from_buffers(
                ds_id,
                buffers,
                env=spec,
                algorithm_name=algorithm,
                author="tgdt",
                author_email="none",
                code_permalink="tgdt (this repository)",
                description=f"tgdt {family} task {task}, {quality} quality: {len(buffers)} episodes",
                requirements=["tgdt"],
            )
        built = staging / ds_id
        first = episodes[0]
        sidecar = {
            "format_version": FORMAT_VERSION,
            "registry_version": registry_version,
            "family": family,
            "quality": quality,
            "task": task,
            "episodes": len(episodes),
            "steps": int(sum(e.length for e in episodes)),
            "obs_dim": int(first.observations.shape[1]),
            "act_dim": int(first.actions.shape[1]),
            "data_sha256": _sha256(built / "data" / "main_data.hdf5"),
        }
        (built / SIDECAR).write_text(json.dumps(sidecar, indent=2, sort_keys=True))
        final.parent.mkdir(parents=True, exist_ok=True)
        _copy_namespace_metadata(staging, root, ds_id)
        if final.exists():  # move the old one aside in one rename; never delete in place
            os.replace(final, staging / "replaced")
        os.replace(built, final)  # the one step that makes the new dataset visible
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return final


def load_task_dataset(
    family: str,
    quality: str,
    task: int,
    registry_version: str,
    obs_dim: int | None = None,
    act_dim: int | None = None,
    root: Path | None = None,
) -> TaskDataset:
    """Load and check one task's dataset; every problem is a one-line ``ValueError``.

    Observation and action widths are checked against the family's environment
    (``FAMILY_DIMS``) unless ``obs_dim`` / ``act_dim`` say otherwise.
    """
    root = root or data_root()
    path = dataset_dir(family, quality, task, root)
    ds_id = dataset_id(family, quality, task)
    sidecar_path = path / SIDECAR
    if not sidecar_path.exists():
        raise FileNotFoundError(f"no complete dataset {ds_id} under {root}; create it with `tgdt data collect`")
    try:
        sidecar = json.loads(sidecar_path.read_text())
        missing = [k for k in ("format_version", "registry_version", "episodes", "obs_dim", "act_dim", "task", "data_sha256") if k not in sidecar]
    except (json.JSONDecodeError, TypeError) as err:
        raise ValueError(f"{ds_id}: unreadable {SIDECAR} ({err}); re-collect it") from err
    if missing:
        raise ValueError(f"{ds_id}: {SIDECAR} lacks {', '.join(missing)}; re-collect it")
    if sidecar.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{ds_id}: format version {sidecar.get('format_version')}, this tgdt reads {FORMAT_VERSION}; re-collect it")
    if sidecar.get("registry_version") != registry_version:
        raise ValueError(
            f"{ds_id}: collected with zoo registry {sidecar.get('registry_version')!r}, the zoo is now "
            f"{registry_version!r}; re-collect with `tgdt data collect --force`"
        )
    if _sha256(path / "data" / "main_data.hdf5") != sidecar["data_sha256"]:
        raise ValueError(f"{ds_id}: data file does not match its recorded sha256 (corrupted or edited); re-collect it")
    default_obs, default_act = FAMILY_DIMS.get(family, (None, None))
    for name, want in (("obs_dim", obs_dim or default_obs), ("act_dim", act_dim or default_act)):
        if want is not None and sidecar[name] != want:
            raise ValueError(f"{ds_id}: {name} is {sidecar[name]}, the environment has {want}")
    try:
        episodes = _read_episodes(ds_id, root, sidecar)
    except (KeyError, OSError, RuntimeError) as err:  # h5py / Minari errors: one line naming the dataset
        raise ValueError(f"{ds_id}: cannot read the data ({type(err).__name__}: {err}); re-collect it") from err
    if len(episodes) != sidecar["episodes"]:
        raise ValueError(f"{ds_id}: {len(episodes)} episodes on disk, {sidecar['episodes']} recorded")
    return TaskDataset(family, quality, task, episodes, sidecar)


def _read_episodes(ds_id: str, root: Path, sidecar: dict) -> list[Episode]:
    import minari

    with minari_root(root):
        dataset = minari.load_dataset(ds_id)
        metas = list(dataset.storage.get_episode_metadata(range(dataset.total_episodes)))
        episodes = []
        for ep, meta in zip(dataset.iterate_episodes(), metas):
            success = ep.infos.get("success") if ep.infos else None
            episode = Episode(
                observations=np.asarray(ep.observations, dtype=np.float32),
                actions=np.asarray(ep.actions, dtype=np.float32),
                rewards=np.asarray(ep.rewards, dtype=np.float64),  # as written: returns must match the descriptions
                terminations=np.asarray(ep.terminations, dtype=bool),
                truncations=np.asarray(ep.truncations, dtype=bool),
                success=None if success is None else np.asarray(success, dtype=np.float32),
                seed=meta.get("seed"),
                meta=_unflat_meta(meta),
            )
            _check_episode(ds_id, ep.id, episode, sidecar)
            episodes.append(episode)
    return episodes


def list_datasets(root: Path | None = None) -> list[dict]:
    """Sidecars of every complete tgdt dataset under the root."""
    root = root or data_root()
    return [json.loads(p.read_text()) | {"path": str(p.parent)} for p in sorted((root / "tgdt").glob(f"*/*/*/{SIDECAR}"))]


def _check_episode(ds_id: str, episode_id: int, e: Episode, sidecar: dict) -> None:
    t = e.length
    expected = {
        "observations": (t + 1, sidecar["obs_dim"]),
        "actions": (t, sidecar["act_dim"]),
        "rewards": (t,),
        "terminations": (t,),
        "truncations": (t,),
    }
    for name, shape in expected.items():
        if getattr(e, name).shape != shape:
            raise ValueError(f"{ds_id} episode {episode_id}: {name} has shape {getattr(e, name).shape}, expected {shape}")
    for name in ("observations", "actions", "rewards"):
        if not np.isfinite(getattr(e, name)).all():
            raise ValueError(f"{ds_id} episode {episode_id}: {name} holds non-finite values")
    if e.meta.get("task") != sidecar["task"]:
        raise ValueError(f"{ds_id} episode {episode_id}: recorded task {e.meta.get('task')!r}, dataset task {sidecar['task']}")


def _flat_meta(meta: dict) -> dict:
    return {k: v for k, v in meta.items() if v is not None}


def _unflat_meta(meta: dict) -> dict:
    """Minari hands episode options back as a dict of numpy scalars: make them plain Python."""
    out = {}
    for key, value in meta.get("options", {}).items():
        value = value.item() if isinstance(value, np.generic) else value
        out[key] = value.decode() if isinstance(value, bytes) else value
    return out


def _spec_with_kwargs(spec, kwargs: dict):
    import copy

    spec = copy.deepcopy(spec)
    spec.kwargs = {**spec.kwargs, **kwargs}
    return spec


def _copy_namespace_metadata(staging: Path, root: Path, ds_id: str) -> None:
    """Minari marks each namespace level with a namespace_metadata.json: carry them over once."""
    parts = ds_id.split("/")[:-1]
    for depth in range(1, len(parts) + 1):
        rel = Path(*parts[:depth]) / "namespace_metadata.json"
        if (staging / rel).exists() and not (root / rel).exists():
            (root / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(staging / rel, root / rel)


def _ensure(path: Path) -> Path:
    path.mkdir(parents=True, exist_ok=True)
    return path


@contextlib.contextmanager
def _quiet_minari():
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=UserWarning, module="minari")
        yield


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()

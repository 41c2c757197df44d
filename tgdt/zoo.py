"""The zoo: registered weights, resolved local file first, then the Hugging Face Hub.

``zoo/registry.json`` names every published file with its sha256 and how it was made: the
behaviour policies that regenerate the offline datasets (``files``; for each family which of them
make each dataset quality, ``datasets``) and the pretrained TG-DT models (``models``: one folder
``<benchmark>-<quality>`` of config.json, model.safetensors (or its shards and their index) and a
README.md model card each; see :mod:`tgdt.model.hub`). A file is looked for in the zoo folder
(``$TGDT_ZOO``, else the ``zoo/`` beside this package in a checkout); if absent it comes from ``huggingface_hub``'s download path,
which reads the local Hugging Face cache first and the Hub repo ``$TGDT_HUB_REPO`` only when it must
(``HF_HUB_OFFLINE=1``: never). Either way its sha256 is checked before use.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from pathlib import Path

REGISTRY_FILE = "registry.json"
MAX_FILE_BYTES = 7 * 2**20  # a zoo model's weights are sharded to files of at most this (the repository takes 8 MiB a file)
DEFAULT_HUB_REPO = "tgdt/zoo"  # where published files would live; override with $TGDT_HUB_REPO


def zoo_dir() -> Path:
    if os.environ.get("TGDT_ZOO"):
        return Path(os.environ["TGDT_ZOO"]).expanduser()
    return Path(__file__).resolve().parents[1] / "zoo"


@functools.lru_cache(maxsize=4)
def _registry_at(path: str) -> dict:
    registry_path = Path(path) / REGISTRY_FILE
    if not registry_path.exists():
        raise FileNotFoundError(f"no zoo registry at {registry_path}; set TGDT_ZOO to a folder holding {REGISTRY_FILE}")
    return json.loads(registry_path.read_text())


def registry() -> dict:
    return _registry_at(str(zoo_dir()))


def registry_version(family: str) -> str:
    """Identifies what makes ``family``'s datasets: its sources and the sha256 of their files.

    Datasets record it and refuse to load under another, so republishing one family's policies
    invalidates that family's data only.
    """
    reg = registry()
    if family not in reg["datasets"]:
        raise ValueError(f"the zoo has no behaviour for family {family!r}; families: {', '.join(reg['datasets'])}")
    entry = reg["datasets"][family]
    policies = sorted({s["policy"] for q in entry.values() if isinstance(q, dict) for s in q.get("sources", []) if "policy" in s})
    content = json.dumps({"datasets": entry, "files": [reg["files"][p]["sha256"] for p in policies]}, sort_keys=True)
    return hashlib.sha256(content.encode()).hexdigest()[:12]


def resolve(name: str) -> Path:
    """Local path of registered file ``name`` (fetched from the Hub if not local), sha256-checked."""
    entries = registry()["files"]
    if name not in entries:
        raise ValueError(f"{name!r} is not in the zoo registry; registered: {', '.join(sorted(entries)) or 'none'}")
    entry = entries[name]
    path = zoo_dir() / entry["file"]
    if not path.exists():
        path = _download(entry["file"], f"zoo file {entry['file']}")
    _check_sha256(path, entry["sha256"], f"zoo file {entry['file']}")
    return path


def _download(filename: str, what: str) -> Path:
    """``filename`` of the zoo's Hub repo through huggingface_hub: its local cache, else the Hub."""
    from huggingface_hub import hf_hub_download
    from huggingface_hub.errors import EntryNotFoundError, LocalEntryNotFoundError

    repo = os.environ.get("TGDT_HUB_REPO", DEFAULT_HUB_REPO)
    try:
        return Path(hf_hub_download(repo_id=repo, filename=filename,
                                    endpoint=os.environ.get("HF_ENDPOINT")))  # read now, not at import
    except LocalEntryNotFoundError as err:  # offline, or the Hub unreachable, and not in the cache
        raise ValueError(f"{what}: not in the zoo folder {zoo_dir()} nor the local Hugging Face cache, and the Hub "
                         f"repo {repo} cannot be reached (HF_HUB_OFFLINE set, or no network)") from err
    except EntryNotFoundError as err:  # (LocalEntryNotFoundError is one: it is caught first)
        raise ValueError(f"{what}: not in the zoo folder {zoo_dir()}, and the Hub repo {repo} has no {filename}") from err


def _check_sha256(path: Path, expected: str, what: str) -> None:
    digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    if digest != expected:
        raise ValueError(f"{what} has sha256 {digest[:12]}..., the registry says {expected[:12]}... "
                         f"(tampered or truncated: delete {path} to fetch it again)")


# ---- pretrained TG-DT models --------------------------------------------------------------
def model_names() -> list[str]:
    """The registered pretrained TG-DT models, ``<benchmark>-<quality>``."""
    try:
        return sorted(registry().get("models", {}))
    except FileNotFoundError:
        return []


def model_entry(name: str) -> dict:
    models = registry().get("models", {})
    if name not in models:
        raise ValueError(f"{name!r} is not a zoo model; zoo models: {', '.join(sorted(models)) or 'none'}")
    return models[name]


def resolve_model(name: str) -> Path:
    """The local folder of pretrained model ``name`` (fetched if not local), every file sha256-checked."""
    entry = model_entry(name)
    local = zoo_dir() / entry["folder"]
    paths = {}
    for file, sha in entry["files"].items():
        path = local / file
        if not path.exists():
            path = _download(f"{entry['folder']}/{file}", f"zoo model {name}")
        _check_sha256(path, sha, f"zoo model {name}: {file}")
        paths[file] = path
    folders = {p.parent for p in paths.values()}
    if len(folders) != 1:  # some files local and some downloaded: the model loads from one folder
        raise ValueError(f"zoo model {name}: its files are split between {sorted(map(str, folders))}; "
                         f"remove the partial copy in {local}")
    return folders.pop()


def behaviour_sources(family: str, quality: str) -> list[dict]:
    """What collects ``quality`` data for ``family``: policy names (MuJoCo) or noise levels (Meta-World)."""
    qualities = registry()["datasets"].get(family)
    if qualities is None:
        raise ValueError(f"the zoo has no behaviour for family {family!r}; families: {', '.join(registry()['datasets'])}")
    if not isinstance(qualities.get(quality), dict) or "sources" not in qualities[quality]:
        known = [q for q, v in qualities.items() if isinstance(v, dict) and "sources" in v]
        raise ValueError(f"the zoo has no {quality!r} behaviour for {family}; qualities: {', '.join(known)}")
    return qualities[quality]["sources"]

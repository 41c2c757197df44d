"""The zoo: registered weights, resolved local file first, then the Hugging Face Hub.

``zoo/registry.json`` names every published file with its sha256 and how it was made. This
release holds the behaviour policies that regenerate the offline datasets, and for each family
which of them make each dataset quality. A file is looked for in the zoo folder (``$TGDT_ZOO``,
else the ``zoo/`` beside this package in a checkout); if absent it is fetched from the Hub repo
``$TGDT_HUB_REPO`` with ``huggingface_hub``. Either way its sha256 is checked before use.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from pathlib import Path

REGISTRY_FILE = "registry.json"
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
        from huggingface_hub import hf_hub_download

        path = Path(
            hf_hub_download(
                repo_id=os.environ.get("TGDT_HUB_REPO", DEFAULT_HUB_REPO),
                filename=entry["file"],
                endpoint=os.environ.get("HF_ENDPOINT"),  # read now, not when huggingface_hub was imported
            )
        )
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    if digest != entry["sha256"]:
        raise ValueError(f"zoo file {entry['file']} has sha256 {digest[:12]}..., the registry says {entry['sha256'][:12]}...")
    return path


def behaviour_sources(family: str, quality: str) -> list[dict]:
    """What collects ``quality`` data for ``family``: policy names (MuJoCo) or noise levels (Meta-World)."""
    qualities = registry()["datasets"].get(family)
    if qualities is None:
        raise ValueError(f"the zoo has no behaviour for family {family!r}; families: {', '.join(registry()['datasets'])}")
    if not isinstance(qualities.get(quality), dict) or "sources" not in qualities[quality]:
        known = [q for q, v in qualities.items() if isinstance(v, dict) and "sources" in v]
        raise ValueError(f"the zoo has no {quality!r} behaviour for {family}; qualities: {', '.join(known)}")
    return qualities[quality]["sources"]

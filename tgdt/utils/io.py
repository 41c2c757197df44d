"""Atomic file writes: a reader never sees half a file, an interrupted write leaves nothing behind."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path`` in one rename.

    Works for a file or a directory written at the yielded path. On any error the temporary
    is removed and ``path`` is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)) / path.name
    try:
        yield tmp
        if path.is_dir() and tmp.is_dir():
            old = path.with_name(f".{path.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            os.replace(path, old)
            os.replace(tmp, path)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, path)
    finally:
        shutil.rmtree(tmp.parent, ignore_errors=True)


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def check_folder(path: str | os.PathLike, what: str, hint: str = "") -> Path:
    """``path`` (``~`` expanded) if it is a folder or can become one; else a one-line ``ValueError``.

    ``what`` names the path in the message (``"TGDT_DATA=/x"``); ``hint`` says what to do instead.
    """
    path = Path(path).expanduser()
    for p in (path, *path.parents):
        if p.exists():
            if not p.is_dir():
                where = "is a file" if p == path else f"lies under {p}, which is a file"
                raise ValueError(f"{what} {where}, not a folder" + (f"; {hint}" if hint else ""))
            break
    return path


def fill_between_markers(path: str | os.PathLike, name: str, text: str) -> None:
    """Replace what lies between ``<!-- name: start -->`` and ``<!-- name: end -->`` in ``path`` (atomically).

    How the README carries generated tables: a script fills its block, no figure is copied by hand.
    """
    path = Path(path)
    start, end = f"<!-- {name}: start -->", f"<!-- {name}: end -->"
    content = path.read_text()
    if start not in content or end not in content:
        raise ValueError(f"{path} has no {start} ... {end} block to fill")
    head, rest = content.split(start, 1)
    _, tail = rest.split(end, 1)
    write_text_atomic(path, head + start + "\n" + text.rstrip("\n") + "\n" + end + tail)

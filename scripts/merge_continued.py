"""Give a continued run (scripts/continue_runs.sh) the history of the run it continues.

    python scripts/merge_continued.py SOURCE_RUN CONTINUED_RUN

The continued run is the source run's training from its last step on, so its learning curve starts
with the source's: the source's zero-shot JSONs are copied beside the continued run's own, and its
metrics.csv gets the source's rows first (columns united), so scripts/acceptance_report.py tables the
whole run (TBM's ranks from the last steps that trained TBM). Written atomically; idempotent.
"""

from __future__ import annotations

import csv
import io
import shutil
import sys
from pathlib import Path


def latest(run: Path, pattern: str) -> Path | None:
    found = sorted(run.glob(pattern))
    return found[-1] if found else None


def merge(source: Path, out: Path) -> None:
    from tgdt.utils.io import atomic_path

    version = latest(out, "version_*")
    if version is None:
        raise SystemExit(f"{out}: no version_* folder (has the continued run finished?)")
    zero_shot = version / "zero_shot"
    zero_shot.mkdir(exist_ok=True)
    steps = {p.name for p in zero_shot.glob("*.json")}
    for path in sorted(source.glob("version_*/zero_shot/*.json")):
        if path.name not in steps:  # the continued run's own evaluation of a step wins
            shutil.copy2(path, zero_shot / path.name)
    src_csv, out_csv = latest(source, "version_*/metrics.csv"), version / "metrics.csv"
    if src_csv is None or not out_csv.exists():
        return
    (fields_src, rows_src), (fields_out, rows_out) = _read(src_csv), _read(out_csv)
    last = max((int(r["step"]) for r in rows_src if r.get("step")), default=-1)
    if rows_out and int(rows_out[0].get("step") or 0) <= last:  # merged already
        return
    fields = list(dict.fromkeys([*fields_src, *fields_out]))
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=fields)
    writer.writeheader()
    writer.writerows([*rows_src, *rows_out])
    with atomic_path(out_csv) as tmp:
        Path(tmp).write_text(text.getvalue())


def _read(path: Path) -> tuple[list[str], list[dict]]:
    """A CSV's columns and rows."""
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        return list(reader.fieldnames or []), list(reader)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__.splitlines()[2].strip())
    merge(Path(sys.argv[1]), Path(sys.argv[2]))

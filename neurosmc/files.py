"""Files written whole or not at all: what a run or a sweep leaves behind is never half-written."""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def replacing(path: str | Path) -> Iterator[Path]:
    """A temporary path of this process beside ``path`` (with its suffix, so that writers that go
    by it still can) to write to: renamed over ``path`` when the block ends, removed if it raises,
    so the target is either the old file or the whole new one."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` atomically (:func:`replacing`), flushed to disk before the rename."""
    with replacing(path) as tmp, open(tmp, "w") as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    return Path(path)


def write_json(path: str | Path, document: dict) -> Path:
    """``document`` as JSON, atomically (:func:`write_text`); NaN and inf are refused before anything
    is written."""
    return write_text(path, json.dumps(document, indent=2, allow_nan=False) + "\n")


def write_csv(path: str | Path, header: list[str], rows: list[list]) -> Path:
    """A table as CSV, atomically (:func:`write_text`): None as an empty cell, a list as its items
    separated by spaces."""
    import csv
    import io

    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(header)
    writer.writerows([["" if v is None else " ".join(map(str, v)) if isinstance(v, list) else v for v in row]
                      for row in rows])
    return write_text(path, buffer.getvalue())


def copy_results(source: str | Path, destination: str | Path, suffixes=(".md", ".csv", ".png")) -> list[Path]:
    """The tables and figures directly in ``source`` (files ending in one of ``suffixes``) copied
    into ``destination`` (made if missing), each written whole; returns the copies' paths."""
    import shutil

    destination = Path(destination)
    destination.mkdir(parents=True, exist_ok=True)
    copies = []
    for path in sorted(Path(source).iterdir()):
        if path.is_file() and path.suffix in suffixes and not path.name.startswith("."):
            with replacing(destination / path.name) as tmp:
                shutil.copyfile(path, tmp)
            copies.append(destination / path.name)
    return copies

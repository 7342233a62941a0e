"""Files written whole or not at all: what a run or a sweep leaves behind is never half-written."""

from __future__ import annotations

import json
import os
from pathlib import Path


def write_text(path: str | Path, text: str) -> Path:
    """Write atomically: a temporary file of this process in the same directory, flushed to disk,
    renamed over the target; on any failure the target is as it was and the temporary file is gone."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_json(path: str | Path, document: dict) -> Path:
    """``document`` as JSON, atomically (:func:`write_text`); NaN and inf are refused before anything
    is written."""
    return write_text(path, json.dumps(document, indent=2, allow_nan=False) + "\n")

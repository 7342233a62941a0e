"""Resuming a sweep (``resume=true``): which earlier sweep directory a re-run of the same command
continues, and whether one job's run directory is complete. Plain files in, answers out (no Hydra
state): the sweep's callback asks which directory to continue, each job whether to skip itself or
to set an earlier attempt's files aside and run.

A run directory is complete when a run wrote ``run_info.json`` (its last file, so a run cut short
has none) for the same resolved config, and ``metrics.json`` is there, whole, and not marked
``interrupted``. The ``resume`` key itself is not part of the comparison.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

COMPLETION_MARK = "run_info.json"  # written last by every run
RESUME_KEY = "resume"


@dataclasses.dataclass(frozen=True)
class RunState:
    """complete: whether a job can be skipped; reason: what was found, in words."""

    complete: bool
    reason: str


def _without_resume(overrides) -> list[str]:
    return [str(o) for o in overrides if not str(o).lstrip("+~").startswith(f"{RESUME_KEY}=")]


def latest_sweep(root: str | Path, config_name: str, overrides) -> Path | None:
    """The sweep directory under ``root`` (Hydra's ``multirun.yaml`` in it) that the same command
    started or resumed last: the same config name and the same task overrides as given (unresolved),
    ``resume=...`` aside; the last by the time its ``multirun.yaml`` was written."""
    root, wanted = Path(root), _without_resume(overrides)
    if not root.is_dir():
        return None
    records = sorted(root.glob("*/multirun.yaml"), key=lambda p: (p.stat().st_mtime_ns, p.parent.name), reverse=True)
    for record in records:
        try:
            hydra = OmegaConf.to_container(OmegaConf.load(record), resolve=False).get("hydra", {})
        except (OSError, ValueError, AttributeError, OmegaConfBaseException):
            continue
        job, task = hydra.get("job", {}), hydra.get("overrides", {}).get("task", [])
        if job.get("config_name") == config_name and _without_resume(task) == wanted:
            return record.parent
    return None


def comparable(config: dict) -> dict:
    """A resolved config as JSON would store it, the resume key left out."""
    return json.loads(json.dumps({k: v for k, v in config.items() if k != RESUME_KEY}))


def _interrupted(document: dict) -> bool:
    """Whether a metrics document, or one of its halves (a comparison's smc / nsmc), was cut short."""
    return bool(document.get("interrupted")) or any(
        isinstance(v, dict) and bool(v.get("interrupted")) for v in document.values())


def run_state(run_dir: str | Path, config: dict) -> RunState:
    """Whether ``run_dir`` holds a complete run of ``config`` (resolved, as a dict)."""
    run_dir = Path(run_dir)
    error = run_dir / "error.txt"
    if error.is_file():
        return RunState(False, f"failed before: {error.read_text().strip()}")
    metrics, mark = run_dir / "metrics.json", run_dir / COMPLETION_MARK
    if not metrics.is_file():
        return RunState(False, "no metrics.json")
    try:
        document = json.loads(metrics.read_text())
        info = json.loads(mark.read_text()) if mark.is_file() else None
    except (OSError, ValueError):
        return RunState(False, "unreadable metrics.json or run_info.json")
    if _interrupted(document):
        done = document.get("samples_done")
        return RunState(False, "interrupted" + (f" after {done} samples" if done is not None else ""))
    if info is None:
        return RunState(False, f"unfinished (no {COMPLETION_MARK})")
    earlier, now = comparable(info.get("config") or {}), comparable(config)
    if earlier != now:
        changed = sorted(k for k in earlier.keys() | now.keys() if earlier.get(k) != now.get(k))
        return RunState(False, f"its config differs ({', '.join(changed)})")
    return RunState(True, "complete")


# what a run writes in its directory (run.py, reproduce.py, a failed job's error.txt)
RUN_OUTPUTS = ("metrics.json", "run_info.json", "error.txt", "tables.md", "*.png", "events.out.tfevents.*",
               "tensorboard")
PREVIOUS_ATTEMPT = "previous_attempt"


def set_aside(run_dir: str | Path) -> list[str]:
    """Move what an earlier attempt of a run wrote in ``run_dir`` (the names of ``RUN_OUTPUTS``)
    into ``run_dir/previous_attempt/``, replacing an older one there, and remove the temporary
    file a killed attempt was writing (``.<name>.<pid>.tmp<suffix>``); anything else (Hydra's
    ``.hydra``, the job's log, a user's own file) stays. Returns the names moved."""
    run_dir = Path(run_dir)
    for stale in run_dir.glob(".*.tmp*"):  # a file a killed attempt was writing (files.replacing), never whole
        if stale.is_file():
            stale.unlink()
    found = sorted({p for pattern in RUN_OUTPUTS for p in run_dir.glob(pattern)})
    if not found:
        return []
    previous = run_dir / PREVIOUS_ATTEMPT
    if previous.is_dir() and not previous.is_symlink():
        shutil.rmtree(previous)
    previous.mkdir()
    for path in found:
        path.rename(previous / path.name)
    return [p.name for p in found]

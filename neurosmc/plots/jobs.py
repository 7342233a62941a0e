"""Independent figures drawn in two processes at once: on two cores a run's figures take half the
time."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path


class FigureJob:
    """A figure function with its arguments and the file it writes (for :func:`side_by_side`)."""

    def __init__(self, function: Callable[..., Path], *args, path: Path):
        self.function, self.args, self.path = function, args, Path(path)

    def __call__(self) -> Path:
        return self.function(*self.args, self.path)


def side_by_side(jobs: dict[str, FigureJob]) -> dict[str, Path]:
    """Run independent jobs that each write one file (figures), half of them in a forked child
    process while this one runs the other half. A job the child did not finish (no fork on this
    system, a crash) runs here afterwards, so the result is the same as running them one by one.
    Returns {name: path}."""
    names = list(jobs)
    if len(names) < 2 or not hasattr(os, "fork") or (os.cpu_count() or 1) < 2:
        return {name: jobs[name]() for name in names}
    there, here = names[::2], names[1::2]

    def child():
        for name in there:
            jobs[name]()

    import multiprocessing

    process = multiprocessing.get_context("fork").Process(target=child, daemon=True)
    process.start()
    done = {name: jobs[name]() for name in here}
    process.join()
    for name in there:  # the child's files, or this process's own run of a job it did not finish
        done[name] = jobs[name].path if process.exitcode == 0 and jobs[name].path.exists() else jobs[name]()
    return {name: done[name] for name in names}

"""Imported first by every entry script, before torch and Hydra load: Ctrl-C while the script
starts up (imports, composing the config) is one line and exit status 130, not a traceback, and
leaves no run directory. While a run runs, its own handler takes over
(``lifecycle.Interrupts``: stop at once before its loop, at a sample boundary inside it);
after it (a sweep between its jobs, or writing its summary) this one says so instead."""

from __future__ import annotations

import os
import signal
import sys

STARTING = "while starting up; nothing was run"
phase = STARTING  # what a Ctrl-C here interrupts (lifecycle.Interrupts says when a run has ended)
AFTER_A_RUN = "after a run, its files written (a sweep: resume=true runs the jobs that did not)"
AGAIN = "a second time: stopped at once (the first is what the run was asked to stop for)"


def _interrupted_while_starting(signum, frame) -> None:
    print(f"error: interrupted {phase}", file=sys.stderr, flush=True)
    try:  # Hydra may have made this job's directory already: it holds nothing but .hydra
        from lifecycle import remove_empty_run_dir

        remove_empty_run_dir()
    except Exception:  # on the way out: whatever is half-imported stays unused
        pass
    os._exit(128 + signum)


signal.signal(signal.SIGINT, _interrupted_while_starting)

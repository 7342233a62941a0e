"""Imported first by every entry script, before torch and Hydra load: Ctrl-C while the script
starts up (imports, composing the config) is one line and exit status 130, not a traceback, and
leaves no run directory. Once a run's loop starts, its own handler takes over
(``experiments.wiring.Interrupts``: stop at a sample boundary, keep what was done)."""

from __future__ import annotations

import os
import signal
import sys


def _interrupted_while_starting(signum, frame) -> None:
    print("error: interrupted while starting up; nothing was run", file=sys.stderr, flush=True)
    try:  # Hydra may have made this job's directory already: it holds nothing but .hydra
        from experiments.wiring import remove_empty_run_dir

        remove_empty_run_dir()
    except Exception:  # on the way out: whatever is half-imported stays unused
        pass
    os._exit(128 + signum)


signal.signal(signal.SIGINT, _interrupted_while_starting)

"""The entry scripts' process: Hydra's run directory, signals, exit codes and one-line errors
around the library's run (:mod:`neurosmc.run`: config -> spec -> run -> saved report).

Exit statuses: 0 done; 1 a crash (an exception of a component's own code, one line naming where);
2 bad input (refused before any work, nothing left behind); 3 every seed diverged (the metrics
written); 128 + the signal's number when SIGINT or SIGTERM stopped it.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import shutil
import signal
import sys
import warnings
from collections.abc import Callable
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from hydra.errors import HydraException, InstantiationException
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from neurosmc import resume as resume_state
from neurosmc.files import write_text
from neurosmc.run import from_config, run
from neurosmc.run.config import CONFIG_DIR, REFUSALS, ConfigError, check_finite, multirun_jobs, threads, without_hydra
from neurosmc.run.config_keys import check_keys
from neurosmc.simulation import FastPathFallback

log = logging.getLogger("neurosmc")



def choices_help() -> str:
    """``group: option, option, ...`` for each config group a user can choose from, the typed
    schemas the option files extend left out (the ``--help`` text's list, through the resolver
    ``neurosmc_choices``; the user's own groups and options on hydra.searchpath included)."""
    from hydra.core.global_hydra import GlobalHydra

    if not GlobalHydra.instance().is_initialized():
        return ""
    loader = GlobalHydra.instance().config_loader()
    lines = []

    def listed(group: str) -> None:  # a group's options, then its folders' (variant=readings/<option>)
        options = [o for o in loader.get_group_options(group) if not o.endswith("_schema")]
        if options:
            lines.append(f"{group}: {', '.join(options)}")
        for sub in sorted(loader.list_groups(group)):
            listed(f"{group}/{sub}")

    for group in sorted(g for g in loader.list_groups("") if g != "hydra"):
        listed(group)
    return "\n".join(lines)


if not OmegaConf.has_resolver("neurosmc_choices"):
    OmegaConf.register_new_resolver("neurosmc_choices", choices_help)


def in_multirun() -> bool:
    """Whether this process runs a job of a Hydra multirun."""
    return HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN


def run_dir() -> Path:
    """The Hydra run directory of this job (entry scripts only)."""
    return Path(HydraConfig.get().runtime.output_dir)


def job_overrides() -> dict[str, str]:
    """This job's command-line overrides as {key: value} (the swept parameters of a multirun)."""
    out = {}
    for item in HydraConfig.get().overrides.task:
        key, _, value = item.partition("=")
        out[key.lstrip("+~")] = value
    return out


def one_line_notices() -> None:
    """A fast-path fallback is one ``notice:`` line on stderr (not Python's two-line warning)."""
    default = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, FastPathFallback):
            print(f"notice: {message}", file=sys.stderr, flush=True)
        else:
            default(message, category, filename, lineno, file, line)

    warnings.showwarning = show


def execute(cfg: DictConfig, stop=None) -> dict:
    """The job: the library's spec of ``cfg``, run into Hydra's run directory (TensorBoard events,
    metrics, figures, run_info.json), its result said; returns the metrics document. torch's own
    threads (the work around the loop: inverse kinematics, figures) are one, or sim.num_threads
    when given; the loop sets its own. ``stop``: asked at the loop's sample boundaries."""
    torch.set_num_threads(threads(cfg.sim.num_threads) or 1)
    spec = from_config(cfg)  # built and checked before anything is written
    out = run_dir()
    what = {"comparison": f"SMC and neuro-SMC on {len(spec.seeds)} seeds each (one batch of {2 * len(spec.seeds)})",
            "grid": f"{spec.label}: a grid of {len(spec.grid or ())} cells x {len(spec.seeds)} seeds in one batch "
                    f"({', '.join(spec.grid.keys) if spec.grid else ''})",
            "single": f"{spec.label} on {len(spec.seeds)} seeds"}[spec.layout]
    log.info("%s, %.3g s at dt=%g, output %s", what, spec.settings.duration, spec.settings.dt, out)
    report = run(spec, out, stop=stop, hparams=job_overrides() if spec.layout != "grid" else None, argv=sys.argv)
    if report.interrupted:  # no result that reads like a finished run: the caller says it stopped
        return report.document()
    if spec.layout == "comparison":
        print(report.tables())
        print(f"Written to {out}")
    else:
        log.info("%s", report.summary_line())
    for line in report.warnings():
        print(line, file=sys.stderr, flush=True)
    return report.document()


def runs_of(document: dict) -> list[dict]:
    """The run documents in a metrics document: a comparison's halves, a grid's cells, or itself."""
    if "smc" in document and "nsmc" in document:
        return [document["smc"], document["nsmc"]]
    return document.get("cells", [document])


GUARDED = REFUSALS  # bad input: one-line errors
EXIT_CRASH = 1  # an exception of the code itself (a component's, say): one error line naming where
EXIT_BAD_INPUT = 2  # refused before any work: one error line, no run directory
EXIT_ALL_DIVERGED = 3  # ran, and every seed diverged: the metrics are written


def _one_line(exc: BaseException) -> str:
    """The first line of a config error and of its cause, e.g. "Could not override 'controller.Kx'.
    Key 'Kx' not in 'NeuroSlidingModeConfig'"."""
    parts = [str(exc).strip().splitlines()[0]] if str(exc).strip() else [type(exc).__name__]
    if exc.__cause__ is not None and str(exc.__cause__).strip():
        parts.append(str(exc.__cause__).strip().splitlines()[0])
    return " ".join(parts)


def preflight(config_name: str, argv: list[str] | None = None) -> None:
    """Compose the config of every job before Hydra does, so that a wrong key, type or option, or a
    key nothing reads (:mod:`neurosmc.run.config_keys`), is one ``error:`` line and exit status 2,
    for a plain run and for each job of a ``--multirun`` (before any job starts). Runs with other
    Hydra flags (--cfg, --help, ...) are left to Hydra."""
    args = sys.argv[1:] if argv is None else argv
    one_line_notices()
    multirun = any(a in ("-m", "--multirun") for a in args)
    overrides = [a for a in args if a not in ("-m", "--multirun")]
    if any(a.startswith("-") for a in overrides):
        return
    slurm = next((o for o in overrides if o in ("hydra/launcher=submitit_slurm", "hydra/launcher=slurm")), None)
    if multirun and slurm and shutil.which("srun") is None:
        print(f"error: {slurm} submits to a SLURM cluster, and no srun command was found on this machine "
              "(hydra/launcher=submitit_local runs the same jobs as local processes)", file=sys.stderr)
        sys.exit(2)
    try:
        jobs = multirun_jobs(overrides) if multirun else [overrides]
        with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
            for job in jobs:
                cfg = compose(config_name=config_name, overrides=job, return_hydra_config=True)
                check_finite(cfg)
                check_keys(cfg, ConfigError)  # +sim.delay=...: a key nothing reads is refused, not recorded
    except (HydraException, OmegaConfBaseException) as exc:
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        sys.exit(2)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)


def guarded(main_body):
    """Run ``main_body``; a refusal or a crash is one ``error:`` line on stderr, no traceback: bad
    input (``GUARDED``) exits with status 2, a crash (an exception of a component's own code, say)
    with status 1 and names where it was raised (``HYDRA_FULL_ERROR=1`` shows the traceback).

    A single run then removes what it had written (its run directory, when that holds nothing
    else), unless its metrics were written. In a multirun the job leaves its message in
    ``error.txt`` of its directory and returns, so the sweep goes on; the sweep summary reports the
    job as failed and the sweep exits non-zero.
    """
    before = _entries(run_dir()) if HydraConfig.initialized() else None
    try:
        return main_body()
    except GUARDED as exc:
        cause = exc.__cause__ if isinstance(exc, InstantiationException) and exc.__cause__ else exc
        return _failed(" ".join(str(cause).split()), before, EXIT_BAD_INPUT)
    except Exception as exc:  # a crash: one line too, and no half-run left behind
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        return _failed(crash_line(exc), before, EXIT_CRASH)


def crash_line(exc: BaseException) -> str:
    """``RuntimeError: <first line> (raised at my_networks/net.py:12 in forward; HYDRA_FULL_ERROR=1
    shows the traceback)``: where in code other than torch's, Hydra's or Python's the exception rose."""
    import sysconfig
    import traceback

    import omegaconf

    libraries = tuple(str(Path(m.__file__).resolve().parent) for m in (torch, omegaconf, sys.modules["hydra"]))
    libraries += (str(Path(sysconfig.get_paths()["stdlib"]).resolve()),)
    frames = traceback.extract_tb(exc.__traceback__)
    own = [f for f in frames if not str(Path(f.filename).resolve()).startswith(libraries)] or frames
    where = ""
    if own:
        frame = own[-1]
        try:
            shown = Path(frame.filename).resolve().relative_to(Path.cwd())
        except ValueError:
            shown = frame.filename
        where = f"raised at {shown}:{frame.lineno} in {frame.name}; "
    text = " ".join(str(exc).split()) or "no message"
    return f"{type(exc).__name__}: {text} ({where}HYDRA_FULL_ERROR=1 shows the traceback)"


def _entries(directory: Path) -> set[str] | None:
    try:
        return {p.name for p in directory.iterdir()}
    except OSError:
        return None


def _failed(message: str, before: set[str] | None, status: int):
    print(f"error: {message}", file=sys.stderr, flush=True)
    if in_multirun():
        write_text(run_dir() / "error.txt", message + "\n")
        return None
    if HydraConfig.initialized():
        _remove_what_this_run_wrote(run_dir(), before)
    sys.exit(status)


def _remove_what_this_run_wrote(directory: Path, before: set[str] | None) -> None:
    """A run that stopped before its metrics were written leaves nothing behind: what it added to
    ``directory`` since ``before`` (a log, event files) is removed, and the directory with it when
    nothing else but Hydra's record of the config (``.hydra``) is left. Anything there before the
    run is kept."""
    if before is None or (directory / "metrics.json").exists() and "metrics.json" not in before:
        return
    for handler in logging.getLogger().handlers:  # run.log: closed before it goes
        if isinstance(handler, logging.FileHandler) and Path(handler.baseFilename).parent == directory:
            handler.close()
    for name in _entries(directory) or set():
        if name in before:
            continue
        path = directory / name
        try:
            shutil.rmtree(path) if path.is_dir() and not path.is_symlink() else path.unlink()
        except OSError:
            pass
    _remove_if_only_hydras(directory)


class Interrupted(BaseException):
    """A signal outside the loop's deferring section: the run stops where it is."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


class Interrupts:
    """SIGINT and SIGTERM stop the run within a second at every stage. While the loop runs (inside
    :meth:`deferring`, which ``simulate`` enters around its loop because this object is its
    ``stop``), a signal is kept for the loop's next sample boundary, which the loop asks this
    object about: the run stops there and keeps the metrics of the samples done. At any other stage
    (solving the path's inverse kinematics, building the kernel, drawing the figures) it stops at
    once (:class:`Interrupted`): one ``error:`` line, exit status 128 + the signal's number, and
    what the run had written removed unless its metrics were. A second signal of the same kind acts
    as usual. A context manager: the handlers are installed inside it only, and only in the main
    thread."""

    def __init__(self):
        self.signal: int | None = None
        self._before: dict = {}
        self._deferring = 0
        self._entries: set[str] | None = None

    def __call__(self) -> bool:
        return self.signal is not None

    @contextlib.contextmanager
    def deferring(self):
        """Inside: a signal waits for the loop's next sample boundary."""
        self._deferring += 1
        try:
            yield self
        finally:
            self._deferring -= 1

    def _handle(self, signum, frame):
        self.signal = signum
        signal.signal(signum, self._before.get(signum, signal.SIG_DFL))  # the next one acts as usual
        startup = sys.modules.get("startup")
        if startup is not None:  # (which is the start-up's handler: it says this is the second)
            startup.phase = startup.AGAIN
        if not self._deferring:
            raise Interrupted(signum)

    def __enter__(self):
        import threading

        self._entries = _entries(run_dir()) if HydraConfig.initialized() else None
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM):
                self._before[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, kind, exc, traceback):
        for signum, handler in self._before.items():
            signal.signal(signum, handler)
        startup = sys.modules.get("startup")
        if startup is not None:  # a Ctrl-C from here on interrupts what comes after a run, not its start
            startup.phase = startup.AFTER_A_RUN
        if isinstance(exc, Interrupted):
            self._stopped(exc.signum)
        return False

    def _stopped(self, signum: int) -> None:
        name = signal.Signals(signum).name
        out = run_dir() if HydraConfig.initialized() else None
        metrics = None if out is None else out / "metrics.json"
        if metrics is not None and metrics.exists() and "metrics.json" not in (self._entries or set()):
            print(f"error: stopped by {name} after the run; its metrics are in {metrics} (its figures and "
                  "run_info.json not all written)", file=sys.stderr, flush=True)
        else:
            print(f"error: stopped by {name} before the run finished; nothing was written", file=sys.stderr,
                  flush=True)
            if out is not None:
                _remove_what_this_run_wrote(out, self._entries)
        sys.exit(128 + signum)

    def exit_status(self) -> int:
        """128 + the signal's number: 130 for SIGINT, 143 for SIGTERM."""
        return 128 + int(self.signal)


def exit_if_interrupted(interrupts: Interrupts, documents: list[dict]) -> None:
    """After a run that a signal stopped (its metrics written, marked interrupted): one line, and
    the signal's exit status."""
    if interrupts.signal is None:
        return
    name = signal.Signals(interrupts.signal).name
    done = [d.get("samples_done") for d in documents if d.get("interrupted")]
    where = run_dir() / "metrics.json" if HydraConfig.initialized() else "metrics.json"
    at = f" after {done[0]} samples" if done else ""
    print(f"error: stopped by {name}{at}; the metrics of the samples done are in {where}", file=sys.stderr)
    sys.exit(interrupts.exit_status())


def exit_if_all_diverged(documents: list[dict]) -> None:
    """A single run whose every seed diverged exits with status 3 after one line (its metrics are
    written); in a multirun the job returns and the sweep's summary marks it."""
    seeds = sum(d["num_seeds"] for d in documents)
    if seeds == 0 or sum(d["diverged"] for d in documents) < seeds:
        return
    if in_multirun():
        return
    where = run_dir() / "metrics.json" if HydraConfig.initialized() else "metrics.json"
    print(f"error: every seed diverged ({seeds} of {seeds}); the metrics are in {where}", file=sys.stderr)
    sys.exit(EXIT_ALL_DIVERGED)


def resumed(cfg: DictConfig) -> dict | None:
    """With ``resume=true`` in a multirun: the metrics document of this job's directory when a
    complete run of the same config is there (the job is skipped), else None, after setting what
    an earlier attempt wrote there aside (into ``previous_attempt/``; its log is kept and appended
    to). A single run ignores the option."""
    if not (cfg.get("resume") and in_multirun()):
        return None
    out = run_dir()
    state = resume_state.run_state(out, OmegaConf.to_container(cfg, resolve=True))
    if state.complete:
        log.info("resume: %s is complete, skipped", out)
        return json.loads((out / "metrics.json").read_text())
    if resume_state.set_aside(out):
        log.info("resume: %s is run again (%s); what it held is in %s", out, state.reason,
                 resume_state.PREVIOUS_ATTEMPT)
    return None


def run_and_exit(main: Callable[[], object]) -> None:
    """Run an entry script's ``main``, then exit at once with its status: everything it wrote is
    closed and flushed by then (files are written whole, the loggers closed, the log shut down, the
    exit handlers run: a launcher's worker processes are stopped), and Python's own teardown of
    torch's modules would add a second or more to every run."""
    try:
        main()
        status = 0
    except SystemExit as exc:
        if exc.code is None or isinstance(exc.code, int):
            status = exc.code or 0
        else:  # sys.exit("message"), as Python shows it
            print(exc.code, file=sys.stderr)
            status = 1
    if _children_alive():  # a launcher's worker processes (joblib's): Python's own exit stops them
        sys.exit(status)
    import atexit

    atexit._run_exitfuncs()  # (logging's shutdown among them)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)


def _children_alive() -> bool:
    """Whether this process has a child process running (True where the system cannot say)."""
    try:
        return any((task / "children").read_text().split() for task in Path(f"/proc/{os.getpid()}/task").iterdir())
    except OSError:
        return True


def dry_run(cfg: DictConfig) -> bool:
    """With ``dry_run`` (``debug=dry``): the resolved config printed (Hydra's own node left out),
    the run directory Hydra made removed; True. Else False."""
    if not cfg.get("dry_run"):
        return False
    print(OmegaConf.to_yaml(without_hydra(cfg), resolve=True), end="")
    remove_empty_run_dir()
    return True


def remove_empty_run_dir() -> None:
    """This job's run directory, removed when it holds nothing but ``.hydra`` (a start-up interrupted)."""
    if HydraConfig.initialized():
        _remove_if_only_hydras(run_dir())


def _remove_if_only_hydras(directory: Path) -> None:
    """A refused run leaves no run directory: removed when it holds nothing but Hydra's record of
    the config (``.hydra``), which Hydra writes before the job starts."""
    try:
        if directory.is_dir() and {p.name for p in directory.iterdir()} <= {".hydra"}:
            shutil.rmtree(directory)
    except OSError:
        pass

"""Running a :class:`~neurosmc.run.RunSpec`: one batched simulation of all its slices, a
:class:`~neurosmc.run.Report` back (saved into ``out_dir`` when one is given)."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import torch

from neurosmc.experiment import build_plant, check_components, run_slices
from neurosmc.metrics import TrackingMetrics
from neurosmc.progress import Progress
from neurosmc.run.report import Report, SliceReport
from neurosmc.run.spec import RunSpec

FIGURE_POINTS = 5000  # recorded points of a run with record_every=None: memory stays flat with its length
LONG_REFERENCE = 100_000  # control samples from which solving a Cartesian path is announced


def record_every(given: int | None, num_samples: int) -> int:
    """Samples between recorded points: ``given``, else (None) at most :data:`FIGURE_POINTS`
    points of a run of ``num_samples``."""
    return int(given) if given is not None else max(1, -(-num_samples // FIGURE_POINTS))


def solved(spec: RunSpec) -> RunSpec:
    """The spec with its reference trajectory; seconds of inverse kinematics over a long path are
    announced on stderr (``notice:`` lines) before and after."""
    if spec.reference is not None:
        return spec
    long = spec.settings.num_samples >= LONG_REFERENCE and not hasattr(spec.path, "joint_motion")
    if long:
        print(f"notice: solving the path's inverse kinematics over {spec.settings.num_samples} control samples",
              file=sys.stderr, flush=True)
    start = time.perf_counter()
    spec = spec.solved()
    if long:
        print(f"notice: the path's inverse kinematics took {time.perf_counter() - start:.1f} s", file=sys.stderr,
              flush=True)
    return spec


def last_lap_start(spec: RunSpec) -> float | None:
    """The time the path's last full lap of the run starts (the steady-state metrics' window):
    the run's duration less the path's period; None for a path without one or a run shorter."""
    period = getattr(spec.path, "period", None)
    duration = spec.settings.duration
    if period is None or not math.isfinite(period) or period > duration:
        return None
    return max(0.0, duration - period)


def check(spec: RunSpec) -> RunSpec:
    """The spec solved, after one eager control sample of its first seed at q0 (one-line
    ``ValueError``s for gains or a network that do not fit the arm, a component that changes its
    own attributes, a state outside the protocol: :func:`~neurosmc.experiment.check_components`).
    A grid's components hold a number per seed of the whole batch: :mod:`neurosmc.run.config`
    checks the config's own numbers instead."""
    spec = solved(spec)
    if spec.grid is None:
        first = {k: v[:1] if isinstance(v, torch.Tensor) and v.dim() == 1 else v for k, v in spec.perturbation.items()}
        check_components(build_plant(spec.robot, spec.friction, spec.seeds[:1], **first,
                                     actuator=spec.actuator_for(1), encoder=spec.encoder_for(spec.seeds[:1]),
                                     disturbance=spec.disturbance_for(spec.seeds[:1])),
                         spec.reference,
                         spec.controller, spec.q0, spec.network, spec.seeds[0])
    return spec


def run(spec: RunSpec, out_dir: str | Path | None = None, *, stop: Callable[[], bool] | None = None,
        progress: bool = True, hparams: Mapping[str, str] | None = None,
        argv: Sequence[str] | None = None) -> Report:
    """Run ``spec`` (checked first: :func:`check`) and return its report. With ``out_dir``, the
    spec's logger writes TensorBoard events there while it runs (``tensorboard/<slice>`` for a
    comparison's halves) and the report is saved there (:meth:`Report.save`, with ``hparams`` and
    ``argv``). ``stop``: asked at the loop's sample boundaries; True ends the run there, its metrics
    those of the samples done. ``progress``: a progress bar (or lines) on stderr."""
    spec = check(spec)
    loggers = _loggers(spec, Path(out_dir)) if out_dir is not None else {}
    try:
        report = _simulated(spec, loggers, stop, progress)
    except BaseException:
        for logger in loggers.values():
            logger.close()
        raise
    if out_dir is not None:
        report.save(out_dir, loggers, hparams, argv)
    return report


def _loggers(spec: RunSpec, out_dir: Path) -> dict:
    """The loggers observing the run's slices, by label (a grid's cells log after the run)."""
    if spec.logger is None or spec.layout == "grid":
        return {}
    if spec.layout == "comparison":
        return {half: spec.logger(out_dir / "tensorboard" / half) for half in ("smc", "nsmc")}
    return {spec.label: spec.logger(out_dir)}


def _progress_label(spec: RunSpec) -> str:
    return {"comparison": "SMC + neuro-SMC", "grid": f"grid of {len(spec.grid or ())}"}.get(spec.layout, spec.label)


def _simulated(spec: RunSpec, loggers: dict, stop, progress: bool) -> Report:
    slices = [part.observed_by(loggers[part.label]) if part.label in loggers else part for part in spec.slices()]
    outputs, result = run_slices(
        spec.plant, spec.reference, spec.controller, spec.settings, spec.q0, slices, network_factory=spec.network,
        learning=spec.learning, record_every=record_every(spec.record_every, spec.settings.num_samples),
        observers=spec.observers,
        progress=Progress(_progress_label(spec), spec.settings.duration) if progress else None,
        metrics=TrackingMetrics(**dict(spec.metrics), steady_from=last_lap_start(spec)), stop=stop)
    parts = tuple(SliceReport(part.label, dict(part.values), out.metrics, out.recording)
                  for part, out in zip(slices, outputs, strict=True))
    return Report(spec, parts, result)

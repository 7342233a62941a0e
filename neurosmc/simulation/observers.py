"""What the closed loop shows the code that watches it, and the three ways to watch.

Every observer has ``start(num_samples, batch, n_joints)``. Then it is one of:

- an **accumulator**: ``initial_state(batch, n_joints, dtype, device) -> dict`` of (B, ...) tensors
  and ``accumulate(state, sample) -> state``, ordinary torch code, elementwise per seed (the
  metrics); then ``finish(state)`` with the final state. The fused kernel is generated from
  ``accumulate`` and keeps the state inside it: watching costs no extra call.
- a **tap**: ``tap() -> Tap`` (which fields, of which seeds, every how many samples, and
  optionally quantities derived from them) and ``on_records(records)`` with a block of recorded
  samples (the recorder, the TensorBoard logger). The fused kernel writes those fields (and
  computes the derived quantities, from the tap's own torch code) at that cadence and hands them
  over in blocks.
- anything else: ``on_sample(sample)`` at every sample with a :class:`Sample` of every seed; the
  fused kernel then records every field of every sample (slower, but it works).

Records (``on_records``) are a dict: ``index`` (R,) the sample indices and ``time`` (R,) seconds;
per-seed fields (R, S, ...) for the tap's S seeds, in the tap's order: ``q qd e ed tau feedback
switching surface position active q_n update_norm weight_norm lyapunov sliding uncovered margin``
(the last four, :mod:`neurosmc.simulation.stability`, where the controller offers them); shared
ones (R, ...): ``q_d qd_d position_d``. The field ``state`` records every component's state at
the sample (:mod:`neurosmc.simulation.component_state`), each as ``state.<kind>.<name>`` (R, S,
...) in its own per-seed shape. A field the run does not have (q_n without a network) is
absent. With a ``derive`` (:class:`Tap`), also ``derived`` (R, C, S): its quantities flattened in
their order, seeds last (each quantity's seeds contiguous, as statistics over the seeds want
them), and ``columns``: the (name, size) of each quantity. The tensors may be views of buffers
the loop reuses: an observer copies what it keeps.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Protocol

import torch

from neurosmc.control import ControlOutput, tracking_errors
from neurosmc.simulation import stability


@dataclasses.dataclass(frozen=True)
class Field:
    """A per-seed record field: ``size`` per seed (``"n"``: one per joint; 0: one number, a (B,)
    tensor; else that many), ``needs`` (``network``, ``learning``, ``stability``, ``actuator`` or
    ``disturbance``: only runs that have one have the field), ``boolean`` (a (B,) bool tensor)."""

    size: int | str
    needs: str | None = None
    boolean: bool = False

    def per_seed(self, n: int) -> int:
        """Numbers per seed (1 for a scalar)."""
        return n if self.size == "n" else max(1, int(self.size))


# the per-seed fields of a sample, in record order: the one table every execution path reads
STABILITY_FIELDS = stability.STABILITY_FIELDS  # derived from a sample on first use (Sample.stability)
FIELDS = {
    **{name: Field("n") for name in ("q", "qd", "e", "ed", "tau", "feedback", "switching", "surface")},
    "position": Field(3), "active": Field(0, boolean=True), "q_n": Field("n", "network"),
    "update_norm": Field(0, "learning"), "weight_norm": Field(0, "learning"),
    **{name: Field("n" if name == "uncovered" else 0, "stability") for name in STABILITY_FIELDS},
    "applied": Field("n", "actuator"), "saturated": Field("n", "actuator"), "external": Field("n", "disturbance"),
}
PER_SEED_FIELDS = tuple(FIELDS)
STATE_FIELD = "state"  # a tap field: every component's state, recorded as state.<kind>.<name> (R, S, ...)
SHARED_FIELDS = ("q_d", "qd_d", "position_d")
NETWORK_FIELDS = tuple(name for name, field in FIELDS.items() if field.needs in ("network", "learning"))


@dataclasses.dataclass(frozen=True)
class Sample:
    """What observers see at control sample k (tensors (B, n) unless noted).

    time: t_k in seconds; q, qd: the true state; q_d, qd_d: desired (n,); e, ed: the errors the
    controller measured (q_d − q with the sensor's noise, if the plant has any); control: the
    controller's output (τ, v, switching term, s); q_n: network output or None;
    position: (B, 3) end effector; position_d: (3,) desired end effector or None;
    active: (B,) bool, False for diverged seeds; update_norm, weight_norm: (B,) norms of Δw and
    of the weights after this sample's update, or None without learning; state: the components'
    per-seed state at this sample (what the controller read), (B, ...) each, keyed
    ``<kind>.<name>`` (:mod:`neurosmc.simulation.component_state`; {} without); applied: the torque
    the motors apply at the sample (the actuator's per-sample stages, delay, rate limit and
    saturation, on the commanded τ; with a motor lag the lag's state), or None with the ideal
    actuator (τ acts as commanded);
    saturated: where the actuator's saturation cut the torque at this sample (B, n: 1.0, else 0.0),
    or None with the ideal actuator; external: the external joint torque on the arm over the
    sample (:mod:`neurosmc.simulation.disturbances`), or None without a disturbance.
    """

    index: int
    time: float
    q: torch.Tensor
    qd: torch.Tensor
    q_d: torch.Tensor
    qd_d: torch.Tensor
    e: torch.Tensor
    ed: torch.Tensor
    control: ControlOutput
    q_n: torch.Tensor | None
    position: torch.Tensor
    position_d: torch.Tensor | None
    active: torch.Tensor
    update_norm: torch.Tensor | None
    weight_norm: torch.Tensor | None = None
    qdd_d: torch.Tensor | None = None
    state: dict[str, torch.Tensor] = dataclasses.field(default_factory=dict)
    stability: Callable[[], dict[str, torch.Tensor]] | None = dataclasses.field(default=None, repr=False,
                                                                               compare=False)
    applied: torch.Tensor | None = None
    saturated: torch.Tensor | None = None
    external: torch.Tensor | None = None

    def __getattr__(self, name: str):
        """The stability quantities (:data:`STABILITY_FIELDS`: ``lyapunov``, ``sliding``,
        ``margin`` (B,), ``uncovered`` (B, n); :mod:`neurosmc.simulation.stability`), computed on
        first use from ``stability`` and kept; None when the run has none."""
        if name not in STABILITY_FIELDS:
            raise AttributeError(f"{type(self).__name__} has no field {name!r}")
        return self.stability_values().get(name)

    @property
    def true_error(self) -> torch.Tensor:
        """e = q_d − q (eq. 2) of the true state, (B, n): what the metrics judge (``e`` is what the
        controller measured; the same without sensor noise)."""
        return tracking_errors(self.q_d, self.qd_d, self.q, self.qd)[0]

    def stability_values(self) -> dict[str, torch.Tensor]:
        """Every stability quantity of this sample (empty when the run has none)."""
        values = self.__dict__.get("_stability_values")
        if values is None:
            make = self.__dict__.get("stability")
            values = {} if make is None else dict(make())
            object.__setattr__(self, "_stability_values", values)
        return values

    def field(self, name: str) -> torch.Tensor | None:
        """A per-seed or shared field by its record name (``tau`` is ``control.tau``)."""
        if name in ("tau", "feedback", "switching", "surface"):
            return getattr(self.control, name)
        return getattr(self, name)


class Observer(Protocol):
    """Sees every control sample; must not modify the tensors it is given."""

    def start(self, num_samples: int, batch: int, n_joints: int) -> None: ...
    def on_sample(self, sample: Sample) -> None: ...


Derive = Callable[[Sample], dict[str, torch.Tensor]]


@dataclasses.dataclass(frozen=True)
class Tap:
    """What a tap observer asks for: ``fields`` (record names) of ``seeds`` (batch indices; None:
    all) at every sample whose index is a multiple of ``every``; and, with ``derive``, quantities
    computed from each recorded sample: ``derive(sample) -> {name: (B,) or (B, k) tensor}``,
    ordinary torch code, elementwise per seed like an accumulator's ``accumulate`` (the fused
    kernel is generated from it and stores only its results; the eager loop calls it). The same
    names every sample, in the same order."""

    fields: tuple[str, ...]
    every: int = 1
    seeds: tuple[int, ...] | None = None
    derive: Derive | None = None

    def __post_init__(self):
        known = (*PER_SEED_FIELDS, *SHARED_FIELDS, STATE_FIELD)
        unknown = [f for f in self.fields if f not in known]
        if unknown:
            raise ValueError(f"unknown record fields {unknown}; known: {known}")
        if int(self.every) < 1:
            raise ValueError(f"a tap's cadence must be a positive number of samples, got {self.every}")


def kind(observer) -> str:
    """``accumulator``, ``tap`` or ``sample`` (see the module docstring)."""
    if hasattr(observer, "accumulate") and hasattr(observer, "initial_state"):
        return "accumulator"
    if hasattr(observer, "tap") and hasattr(observer, "on_records"):
        return "tap"
    return "sample"


def records_from_sample(sample: Sample, tap: Tap, dt: float) -> dict[str, torch.Tensor]:
    """The one-row records of ``sample`` for ``tap`` (what the eager loop hands a tap observer)."""
    seeds = None if tap.seeds is None else torch.tensor(tap.seeds, dtype=torch.long, device=sample.q.device)
    out = {"index": torch.tensor([sample.index]), "time": torch.tensor([sample.index * dt], dtype=torch.float64)}
    if tap.derive is not None:
        derived = derive_columns(tap.derive, sample)
        out["columns"] = [(name, value.shape[1]) for name, value in derived.items()]
        table = torch.cat([v.to(sample.q.dtype) for v in derived.values()], 1)  # (B, C), as numbers
        if seeds is not None:
            table = table.index_select(0, seeds)
        out["derived"] = table.t()[None]  # (1, C, S)
    if STATE_FIELD in tap.fields:
        for name, value in sample.state.items():
            out[f"{STATE_FIELD}.{name}"] = (value if seeds is None else value.index_select(0, seeds))[None]
    for name in tap.fields:
        if name == STATE_FIELD:
            continue
        value = sample.field(name)
        if value is None:
            continue
        if name in PER_SEED_FIELDS and seeds is not None:
            value = value.index_select(0, seeds)
        out[name] = value[None]
    return out


def derive_columns(derive: Derive, sample: Sample) -> dict[str, torch.Tensor]:
    """``derive(sample)`` with every quantity as (B, k) columns; a one-line error for anything else."""
    out = {}
    for name, value in derive(sample).items():
        batch = sample.q.shape[0]
        if not isinstance(value, torch.Tensor) or value.dim() not in (1, 2) or value.shape[0] != batch:
            shape = tuple(value.shape) if isinstance(value, torch.Tensor) else type(value).__name__
            raise ValueError(f"a tap's derive gave {name} of shape {shape}; it gives ({batch},) or ({batch}, k) "
                             "tensors per seed")
        out[name] = value.reshape(batch, -1)
    return out


def sample_from(index, time, fields: dict[str, torch.Tensor | None]) -> Sample:
    """A Sample from its fields by record name (absent ones None; stability quantities by their
    names too)."""
    control = ControlOutput(tau=fields["tau"], feedback=fields["feedback"], switching=fields["switching"],
                            surface=fields["surface"])
    given = {name: fields[name] for name in STABILITY_FIELDS if fields.get(name) is not None}
    state = {name[len(STATE_FIELD) + 1:]: value for name, value in fields.items()
             if name.startswith(f"{STATE_FIELD}.")}
    return Sample(index=index, time=time, control=control, qdd_d=fields.get("qdd_d"),
                  stability=(lambda: given) if given else None, state=state,
                  **{name: fields.get(name) for name in PER_SEED_FIELDS + SHARED_FIELDS
                     if name not in ("tau", "feedback", "switching", "surface", *STABILITY_FIELDS)})


def samples_from_records(records: dict[str, torch.Tensor]) -> list[Sample]:
    """The Samples of a block of every-field, every-seed records (for ``on_sample`` observers)."""
    return [sample_from(int(records["index"][r]), float(records["time"][r]),
                        {name: value[r] for name, value in records.items() if name not in ("index", "time")})
            for r in range(records["index"].shape[0])]


def every_field(seeds: Sequence[int] | None = None) -> Tap:
    """The tap that stands in for an ``on_sample`` observer: every field at every sample."""
    return Tap(fields=(*PER_SEED_FIELDS, *SHARED_FIELDS, STATE_FIELD), every=1,
               seeds=None if seeds is None else tuple(seeds))

"""An observer's view on a contiguous part of the batch, e.g. one half of a joint SMC/neuro-SMC run."""

from __future__ import annotations

import dataclasses

from neurosmc.control.sliding_mode import ControlOutput
from neurosmc.simulation.observers import (
    NETWORK_FIELDS,
    PER_SEED_FIELDS,
    STABILITY_FIELDS,
    Observer,
    Sample,
    Tap,
    kind,
)


class SeedSubset:
    """Shows ``observer`` the seeds ``seeds`` (a slice of the batch) as if they were the whole batch.

    A tap observer stays a tap (its seeds mapped into the slice), so it keeps the fused kernel's
    speed; any other observer sees every sample, sliced.

    Args:
        observer: any :class:`~neurosmc.simulation.Observer`.
        seeds: the slice of batch indices it sees, e.g. ``slice(0, B)``.
        network: False hides the network's quantities (q_n, update and weight norms), for seeds
            that run without one (the SMC half of :func:`~neurosmc.experiment.run_comparison`).
    """

    def __init__(self, observer: Observer, seeds: slice, network: bool = True):
        if seeds.step not in (None, 1):
            raise ValueError(f"SeedSubset takes a contiguous slice, got {seeds}")
        self.observer = observer
        self.seeds = seeds
        self.network = network
        if kind(observer) == "tap":  # only then does this view offer the tap protocol
            self.tap = self._tap
            self.on_records = self._on_records

    def start(self, num_samples: int, batch: int, n_joints: int) -> None:
        self._indices = range(batch)[self.seeds]
        self.observer.start(num_samples, len(self._indices), n_joints)

    def _tap(self) -> Tap:
        inner = self.observer.tap()
        seeds = range(len(self._indices)) if inner.seeds is None else inner.seeds
        fields = tuple(f for f in inner.fields if self.network or f not in NETWORK_FIELDS)
        derive = inner.derive
        if derive is not None and not self.network:
            def derive(sample, inner=inner.derive):  # what the observer derives, as if there were no network
                return inner(dataclasses.replace(sample, **{name: None for name in NETWORK_FIELDS}))
        return Tap(fields=fields, every=inner.every, seeds=tuple(self._indices[s] for s in seeds), derive=derive)

    def _on_records(self, records: dict) -> None:
        self.observer.on_records({k: v for k, v in records.items() if self.network or k not in NETWORK_FIELDS})

    def on_sample(self, sample: Sample) -> None:
        sl = self.seeds
        control = ControlOutput(*(None if getattr(sample.control, f.name) is None else getattr(sample.control,
                                                                                               f.name)[sl]
                                  for f in dataclasses.fields(ControlOutput)))

        def part(value):
            return None if value is None else value[sl]

        hidden = {name: None for name in NETWORK_FIELDS} if not self.network else {}
        stability = None if sample.stability is None else (
            lambda: {name: value[sl] for name, value in sample.stability_values().items()})
        self.observer.on_sample(dataclasses.replace(
            sample, control=control, stability=stability,
            **{name: part(getattr(sample, name)) for name in PER_SEED_FIELDS
               if name not in ("tau", "feedback", "switching", "surface", *STABILITY_FIELDS) and name not in hidden},
            **hidden,
        ))

"""An observer's view on a contiguous part of the batch, e.g. one half of a joint SMC/neuro-SMC run."""

from __future__ import annotations

import dataclasses

from neurosmc.control.sliding_mode import ControlOutput
from neurosmc.simulation.closed_loop import Observer, Sample


class SeedSubset:
    """Shows ``observer`` the seeds ``seeds`` (a slice of the batch) as if they were the whole batch.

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

    def start(self, num_samples: int, batch: int, n_joints: int) -> None:
        self.observer.start(num_samples, len(range(batch)[self.seeds]), n_joints)

    def on_sample(self, sample: Sample) -> None:
        sl = self.seeds
        control = ControlOutput(*(getattr(sample.control, f.name)[sl] for f in dataclasses.fields(ControlOutput)))

        def part(value):
            return None if value is None else value[sl]

        self.observer.on_sample(dataclasses.replace(
            sample, q=sample.q[sl], qd=sample.qd[sl], e=sample.e[sl], ed=sample.ed[sl], control=control,
            q_d=sample.q_d if sample.q_d.dim() == 1 else sample.q_d[sl],
            qd_d=sample.qd_d if sample.qd_d.dim() == 1 else sample.qd_d[sl],
            position=sample.position[sl], active=sample.active[sl],
            q_n=part(sample.q_n) if self.network else None,
            update_norm=part(sample.update_norm) if self.network else None,
            weight_norm=part(sample.weight_norm) if self.network else None,
        ))

"""The plant alone on the fast path: one control period on the entry-by-entry dynamics, compiled.

Used where the fused loop (:mod:`neurosmc.simulation.fused_loop`) cannot run: on a GPU, for
components it does not know, or with ``sim.backend=compiled``; the controller, network and learning rule
then run eagerly around it.

The plant's acceleration (its net torque, then the forward dynamics of
:mod:`neurosmc.robot.unrolled`, the same algorithms as :mod:`neurosmc.robot.dynamics`) is compiled
once per run by ``torch.compile`` into a single loop over the batch. The state travels batch-last,
(n, B), so that every joint's column is contiguous and the loop vectorises. The integrator's own
arithmetic is the same :mod:`neurosmc.simulation.integrators` code the eager path runs: it is
elementwise, so it does not care about the layout.

Compilation takes seconds to tens of seconds the first time for a given arm, batch size and dtype;
``torch.compile`` keeps its result in its on-disk cache, so later runs of the same shape start fast.
"""

from __future__ import annotations

import importlib.util
import time

import torch

from neurosmc.codegen import torch_api
from neurosmc.robot import unrolled
from neurosmc.simulation.integrators import INTEGRATORS, integrate
from neurosmc.simulation.plant import Plant
from neurosmc.simulation.settings import SimulationSettings


class CompiledPlantIntegrator:
    """(q, q̇, τ) -> (q, q̇) after one control period with τ held, like the eager integrator.

    Args:
        plant: the arm (possibly with per-seed payloads) and its friction.
        settings: the integrator, the plant step and the number of substeps.
        batch: B, fixed for the run (the compiled loop is specialised to it).

    Shapes: q, qd, tau: (B, n) in and out.
    """

    def __init__(self, plant: Plant, settings: SimulationSettings, batch: int):
        robot = plant.robot
        if robot.device.type == "cuda" and importlib.util.find_spec("triton") is None:
            raise ValueError("sim.backend=compiled on a CUDA device needs Triton (torch.compile's GPU code "
                             "generator); install a torch build with it, or run with sim.backend=eager")
        self.model, self.n, self.batch = robot.model, robot.n_joints, batch
        self.step = INTEGRATORS[settings.integrator]
        self.h, self.substeps = settings.plant_dt, settings.substeps
        self.plant = plant
        unrolled.model_constants(self.model)  # read the model's numbers now, outside the compiled region
        # torch.compile counts the versions of one function per process (8 by default, then fails with
        # fullgraph=True); a sweep in one process compiles one per batch size, dtype and arm
        torch_api.raise_recompile_limit(256)
        self._accel = torch.compile(self._acceleration, fullgraph=True, dynamic=False)
        start = time.perf_counter()
        with torch.no_grad():  # compile now, for the tensors the closed loop will pass
            self._accel(*(torch.zeros(self.n, batch, dtype=robot.dtype, device=robot.device) for _ in range(3)))
        self.compile_time_s = time.perf_counter() - start

    def _acceleration(self, q: torch.Tensor, qd: torch.Tensor, tau: torch.Tensor) -> torch.Tensor:
        """q, qd, tau: (n, B) -> q̈: (n, B)."""
        tau = self.plant.net_torque(q.t(), qd.t(), tau.t()).t()  # the plant's own code, on the (B, n) views
        q_rows, qd_rows, tau_rows = list(q.unbind(0)), list(qd.unbind(0)), list(tau.unbind(0))
        return torch.stack(unrolled.forward_dynamics_rows(self.model, q_rows, qd_rows, tau_rows), 0)

    def __call__(self, q: torch.Tensor, qd: torch.Tensor, tau: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        # fresh batch-last copies: (n, B) contiguous
        q, qd, tau = (x.t().clone(memory_format=torch.contiguous_format) for x in (q, qd, tau))

        q, qd = integrate(self.step, lambda qq, qqd: self._accel(qq, qqd, tau), q, qd, self.h, self.substeps)
        return q.t(), qd.t()

"""The fused closed loop: every control sample of every seed in one generated C++ loop.

Nothing here re-derives an equation. The kernel is composed from the same code the eager loop
runs, captured for one seed (:mod:`neurosmc.codegen.capture`) and lowered onto SIMD lanes
(:mod:`neurosmc.codegen.lowering`; a component's tensors above the unroll limit as the loops of
:mod:`neurosmc.codegen.arrays`):

- steps 1–4 of a sample, :func:`~neurosmc.simulation.control_sample.control_sample`: the errors,
  the network's forward pass and its VJP as torch autograd computes it, the controller, the
  learning rule's update (and its norms, only where an observer records them);
- the plant's friction (its module's own torch code) and the entry-by-entry dynamics of
  :mod:`neurosmc.robot.unrolled` (run directly on symbolic values), integrated by the same
  ``rk4_step``; the end effector from the same unrolled kinematics;
- step 7, :func:`~neurosmc.simulation.control_sample.advance` (divergence);
- the accumulating observers' ``accumulate`` (the metrics), whose state lives in the kernel;
- the tap observers' records, written at their cadence into buffers handed over in blocks.

A seed group (one SIMD vector of seeds) keeps its state, weights and constants in registers or
cache for as many samples as a call runs. Tensors the components hold are run-time data (rows of
the kernel's tables): the per-seed ones (a network's buffers, per-seed friction or learning rates,
payloads) and the shared ones (gains, λ, the learning rate), so a sweep over them builds one
kernel. Python numbers in the code are compiled in.

The stages, one module each, in the order :class:`FusedClosedLoop` runs them:

1. :mod:`~neurosmc.simulation.fused_loop.checks`: whether the run can be fused, and the
   network's shapes and seed independence;
2. :mod:`~neurosmc.simulation.fused_loop.components`: every component captured for one seed;
3. :mod:`~neurosmc.simulation.fused_loop.codegen`: the kernel's functions generated (the data
   tables of :mod:`~neurosmc.simulation.fused_loop.tables` filled as the code reads them);
4. :mod:`~neurosmc.simulation.fused_loop.source`: the C++ source around them, built by
   :mod:`neurosmc.codegen.cpu_kernel`;
5. :mod:`~neurosmc.simulation.fused_loop.runtime`: the calls over the run and the taps' hand-over.

:mod:`~neurosmc.simulation.fused_loop.spec` holds what every stage reads.

Shapes: q, qd: (B, n) at the public methods; tables: (R, padded) inside, padded a multiple of the
vector width (the padding repeats the last seed).
"""

from neurosmc.codegen.cpu_kernel import vector_width
from neurosmc.simulation.fused_loop.checks import CTYPES, NotFusable, refuse_non_finite, unsupported
from neurosmc.simulation.fused_loop.loop import FusedClosedLoop

__all__ = ["CTYPES", "FusedClosedLoop", "NotFusable", "refuse_non_finite", "unsupported", "vector_width"]

"""Whether a configuration runs on the fast path (the fused kernel), and why not, without running it:

    python experiments/check.py network=sequential controller=smc

It takes run.py's overrides, builds the components and the kernel the run would build (so the run
then loads it from the cache), and prints one line: ``fused: ...`` (exit status 0) or ``not fused:
<the reason>`` (exit status 1; the run would fall back to the eager loop, or fail under
sim.backend=fused), each with the components' per-seed state (``state: controller.integral (3,)``, or
``none``). A bad override, or a component outside a protocol (one that changes itself when
called), is one ``error:`` line and exit status 2, as for run.py.
"""

from __future__ import annotations  # noqa: I001 (startup first, below)

import startup  # noqa: F401 - first: Ctrl-C while torch and Hydra load is one line
import sys

import torch

from lifecycle import GUARDED, one_line_notices, preflight, run_and_exit
from neurosmc.experiment import check_fast_path, sliced_learning
from neurosmc.metrics import TrackingMetrics
from neurosmc.run import compose, from_config
from neurosmc.run.config import threads


def check(overrides: list[str]) -> int:
    """Print the verdict for run.py's config with ``overrides``; the exit status."""
    cfg = compose("run", overrides)
    torch.set_num_threads(threads(cfg.sim.num_threads) or 1)
    spec = from_config(cfg)
    seeds = spec.batch_seeds()
    verdict = check_fast_path(spec.plant(seeds), spec.reference, spec.controller, spec.settings, spec.q0, seeds,
                              spec.network, sliced_learning(spec.learning, spec.slices()),
                              TrackingMetrics(**spec.metrics))
    if verdict.fused:
        print(f"fused: {verdict.components} (kernel {verdict.kernel}, {verdict.build_s:.1f} s); state: {verdict.state}")
        return 0
    print(f"not fused: {verdict.reason}; state: {verdict.state}")
    return 1


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if any(a.startswith("-") for a in args):
        print("error: check.py takes run.py's overrides only (key=value ...), no flags", file=sys.stderr)
        return 2
    preflight("run", args)  # a wrong key, type or option: one error line, exit 2
    one_line_notices()
    try:
        return check(args)
    except GUARDED as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    run_and_exit(lambda: sys.exit(main()))

"""One row of the benchmark's network-size section, in a process of its own (the benchmark runs it
with an empty kernel cache, so that the build is timed and the compiler's memory is this
process's children's alone):

    python -m benchmarks.network_size --network mlp --hidden 64 64 --batch 1024 --seconds 3

Prints one JSON object: learned parameters, the flops of one sample's products (the network's
forward pass and its VJP, counted by ``torch.utils.flop_counter``: 2 per multiply-add), the kernel's
build time and the compiler's peak resident memory, and the unwatched loop's rate at B (the median
of ``--repeats`` runs, each learning from the initial weights, after the build; each run long
enough, ``--seconds``, that the hand-over of B copies of the weights is a small part of it, as
in a real run: a short run at B first gives the rate that sets the number of samples).

The kernel does not depend on B, so it is built by a run of 8 seeds and one sample first: the
compiler is this process's child, and a child's peak memory counts what it shares with its
parent before it starts the compiler (a process holding B copies of a large network would
inflate it).
"""

from __future__ import annotations

import argparse
import functools
import json
import resource
import statistics
import sys

import torch

from benchmarks import throughput as tp
from neurosmc.control import NeuroSlidingModeController
from neurosmc.experiment import build_plant, make_network
from neurosmc.learning import MomentumFeedbackLearning
from neurosmc.networks import MLPNetwork, RBFLikeNetwork, learned_parameters
from neurosmc.robot import JointFriction
from neurosmc.simulation import SimulationSettings, simulate
from neurosmc.simulation.control_sample import control_sample

PROBE_SAMPLES = 50  # the short run that sets the samples of the timed ones
# η′ by network: the rule's default for the paper's; for the MLPs one at which their seeds stay on
# track for a timed run (at 0.002 the MLP [64]'s seeds diverge after about 250 samples)
LEARNING_RATES = {"rbf_like": 0.002, "mlp": 0.0005}


def factory(network: str, hidden: list[int]):
    if network == "rbf_like":
        return RBFLikeNetwork
    return functools.partial(MLPNetwork, hidden=hidden)


def _vector_product_flops(a_shape, b_shape, *args, out_shape=None, **kwargs) -> int:
    """2 m n for a (m, n) matrix times an (n,) vector (aten.mv), 2 n for a dot product (aten.dot):
    the products of one seed's module, which torch's flop counter leaves out."""
    rows = a_shape[0] if len(a_shape) == 2 else 1
    return 2 * rows * a_shape[-1]


def product_flops(law, network_factory, robot) -> int:
    """Flops of one seed's sample of products (forward and VJP), by torch's flop counter (with the
    matrix-vector and dot products of a single-seed module counted too)."""
    from torch.utils.flop_counter import FlopCounterMode

    network = make_network(network_factory, law, [0], robot)
    rule = MomentumFeedbackLearning()
    params = {k: p.detach().clone() for k, p in network.named_parameters()}
    zero = torch.zeros(1, robot.n_joints, dtype=robot.dtype)
    vector_products = {torch.ops.aten.mv: _vector_product_flops, torch.ops.aten.dot: _vector_product_flops}
    with FlopCounterMode(display=False, custom_mapping=vector_products) as counter:
        control_sample(law, network, rule, zero, zero, zero + 0.1, zero, zero, params, rule.initial_memory(params),
                       torch.ones(1, dtype=torch.bool))
    return int(counter.get_total_flops())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--network", choices=["rbf_like", "mlp"], required=True)
    parser.add_argument("--hidden", type=int, nargs="*", default=[])
    parser.add_argument("--batch", type=int, default=1024)
    parser.add_argument("--samples", type=int, default=None, help="control samples of each run (default: --seconds)")
    parser.add_argument("--seconds", type=float, default=3.0, help="about how long each run takes")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--learning-rate", type=float, default=None,
                        help=f"η′ of the momentum rule (default: {LEARNING_RATES})")
    args = parser.parse_args(argv)
    law = NeuroSlidingModeController(lam=tp.LAM, Kc=tp.KC, Ks=tp.KS)
    network_factory = factory(args.network, args.hidden)
    rate = LEARNING_RATES[args.network] if args.learning_rate is None else args.learning_rate
    seeds = list(range(args.batch))
    q0 = torch.tensor(tp.PAPER_Q0)
    robot, reference = tp.reference_arrays(PROBE_SAMPLES)
    plant = build_plant(robot, JointFriction(tp.K1, tp.K2), seeds)

    def run(samples, batch_seeds, reference):
        settings = SimulationSettings(dt=tp.DT, duration=samples * tp.DT, substeps=tp.SUBSTEPS)
        run_plant = plant if batch_seeds is seeds else build_plant(robot, JointFriction(tp.K1, tp.K2), batch_seeds)
        return simulate(run_plant, reference, law, settings, q0, batch=len(batch_seeds),
                        network=make_network(network_factory, law, batch_seeds, robot),
                        learning=MomentumFeedbackLearning(learning_rate=rate))

    built = run(1, list(range(8)), reference)  # the build: a small run (the same kernel)
    if built.path != "fused":
        raise SystemExit(f"error: the {args.network} network did not run fused ({built.fallback})")
    build_s, compiler = built.setup_time_s, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    probe = run(PROBE_SAMPLES, seeds, reference)
    samples = args.samples or max(PROBE_SAMPLES, round(args.seconds * PROBE_SAMPLES / probe.wall_time_s))
    _, reference = tp.reference_arrays(samples)
    rates = []
    for _ in range(args.repeats):
        result = run(samples, seeds, reference)
        if result.path != "fused" or result.kernel != "cached":
            raise SystemExit(f"error: the {args.network} network's run at B = {args.batch} did not load the kernel "
                             f"built at 8 seeds ({result.path}, {result.kernel})")
        rates.append(args.batch * samples / result.wall_time_s)
    network = make_network(network_factory, law, [0], robot)
    print(json.dumps({"learned_parameters": learned_parameters(network), "samples": samples, "build_s": build_s,
                      "compiler_peak_mib": compiler, "samples_per_s": statistics.median(rates),
                      "product_flops_per_sample": product_flops(law, network_factory, robot),
                      "threads": result.threads, "diverged": int(result.diverged.sum()),
                      "kernel": built.kernel, "learning_rate": rate}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

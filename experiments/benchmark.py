"""Benchmarks, printed as a table (and written as markdown and JSON). Timings are medians over
repeats run side by side, alternating the variants, so a noisy machine affects them alike.

    python experiments/benchmark.py                      # all sections
    python experiments/benchmark.py --section logging --repeats 5 --duration 1.0

Sections:
  logging  the closed loop with and without the TensorBoard logger at its default cadence
           (the cost of logging as a fraction of the run's wall time).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import torch

from neurosmc.control import NeuroSlidingModeController
from neurosmc.experiment import build_plant, build_reference, run_configuration
from neurosmc.learning import MomentumFeedbackLearning
from neurosmc.loggers import TensorBoardLogger
from neurosmc.networks import RBFLikeNetwork
from neurosmc.robot import JointFriction, RigidBodyRobot, asset_path
from neurosmc.simulation import SimulationSettings
from neurosmc.trajectories import SlantedCircle

PAPER_Q0 = (0.6378, 0.8260, -1.2445)


def logging_overhead(duration: float, num_seeds: int, repeats: int, every: int) -> dict:
    """Wall time of the neuro-SMC loop without a logger and with TensorBoardLogger(every)."""
    robot = RigidBodyRobot.from_urdf(asset_path("three_link_rods.urdf"))
    settings = SimulationSettings(duration=duration)
    q0 = torch.tensor(PAPER_Q0)
    reference = build_reference(robot, SlantedCircle(), settings, q0)
    seeds = list(range(num_seeds))
    plant = build_plant(robot, JointFriction(), seeds)
    times: dict[str, list[float]] = {"no logger": [], f"tensorboard, every {every}": []}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(repeats + 1):  # the first round warms up and is not counted
            for label in times:
                observers = []
                if label != "no logger":
                    observers = [TensorBoardLogger(Path(tmp) / f"r{rep}", every=every)]
                start = time.perf_counter()
                run_configuration(plant, reference, NeuroSlidingModeController(), settings, q0, seeds,
                                  RBFLikeNetwork, MomentumFeedbackLearning(), record_seeds=(), observers=observers)
                for obs in observers:
                    obs.close()
                if rep:
                    times[label].append(time.perf_counter() - start)
    medians = {k: statistics.median(v) for k, v in times.items()}
    base = medians["no logger"]
    return {
        "section": "logging",
        "setup": {"duration_s": duration, "num_seeds": num_seeds, "repeats": repeats, "every": every,
                  "threads": torch.get_num_threads()},
        "rows": [{"variant": k, "median_s": m, "overhead": m / base - 1.0} for k, m in medians.items()],
    }


def to_markdown(result: dict) -> str:
    setup = ", ".join(f"{k}={v}" for k, v in result["setup"].items())
    lines = [f"### {result['section']} ({setup})", "", "| variant | median wall time (s) | overhead |", "|---|---|---|"]
    for row in result["rows"]:
        lines.append(f"| {row['variant']} | {row['median_s']:.3f} | {100 * row['overhead']:+.1f}% |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--section", choices=["logging", "all"], default="all")
    parser.add_argument("--duration", type=float, default=1.0, help="simulated seconds per run")
    parser.add_argument("--num-seeds", type=int, default=32)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--every", type=int, default=10, help="logger cadence (samples)")
    parser.add_argument("--out", type=Path, default=Path("outputs/benchmark"))
    args = parser.parse_args(argv)
    if args.duration <= 0 or args.num_seeds < 1 or args.repeats < 1 or args.every < 1:
        print("error: --duration, --num-seeds, --repeats and --every must be positive", file=sys.stderr)
        return 2
    torch.set_num_threads(1)
    results = [logging_overhead(args.duration, args.num_seeds, args.repeats, args.every)]
    text = "\n".join(to_markdown(r) for r in results)
    print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "benchmark.md").write_text(text)
    (args.out / "benchmark.json").write_text(json.dumps(results, indent=2) + "\n")
    print(f"Written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

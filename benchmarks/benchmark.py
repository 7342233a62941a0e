"""Benchmarks, printed as tables (and written as markdown, JSON and a figure).

    python -m benchmarks.benchmark                                  # all sections
    python -m benchmarks.benchmark --section throughput --batch-sizes 1 64 1024
    python -m benchmarks.benchmark --section logging --repeats 5 --duration 1.0

Sections:
  throughput  control samples per second (seeds × samples / wall time) of the full closed loop
              for each batch size: neurosmc SMC and neuro-SMC, eager and on the fast path, float64
              and float32, against MuJoCo (threaded RK4 rollout, open loop; SMC driven from Python),
              Pinocchio (abaInParallel in the same SMC loop) and a one-seed Python/NumPy loop. The
              float64 fused rows come in pairs timed alternately, unwatched and observed as run.py
              runs (metrics, recorder, progress): medians of 5 runs each; other fused rows the
              median of 3 unwatched runs; an eager rate the median over the chunks between progress
              reports of one run after the first (the kernel's build reported on its own); a peer's
              its whole run (MuJoCo's rollout: the median of 2 after a warm-up). Every fused row
              must run fused. Ratios are to the best neurosmc float64 rate at the same B (to the
              best neurosmc rate when float64 is not run). Peers need the ``bench`` extra.
              With a GPU (``--gpu``, on by default when there is one) neurosmc's rows are run there
              too, eager and on the fast path (the compiled plant on a GPU; it needs Triton).
  logging     the closed loop with and without the TensorBoard logger at its default cadence
              (the cost of logging as a fraction of the run's wall time): the median over rounds
              of each round's ratio (the two runs of a round back to back), and its range.
  monitors    the same loop with and without the stability monitors of its metrics (their cost),
              measured as the logging section measures.
  constants   the unwatched neuro-SMC kernel with the components' tensor constants as run-time
              data (as runs have them: a sweep over a gain builds one kernel) against compiled in.
  memory      the peak resident memory of run.py as a user runs it (default options: the fused
              kernel, metrics, stability monitors, figures, TensorBoard) at --memory-seeds seeds
              for each of --memory-durations simulated seconds, each run a process of its own.
  reproduce   the wall time of experiments/reproduce.py as a user runs it (default options: the
              paper's tables, figures, animation, TensorBoard), in a process of its own: once with
              an empty kernel cache (it builds its kernels), then --repeats times cached.
  networks    the network's size against the fused kernel: for the paper's network and the MLP
              at [16], [64], [64, 64] and [256, 256] (tanh, every layer learning), neuro-SMC at
              --network-seeds seeds, each in a process of its own with an empty kernel cache
              (benchmarks/network_size.py): learned weights, the kernel's build time and the
              compiler's peak memory, samples/s unwatched, and the share of the cores' arithmetic
              peak that the products of the network's forward pass and VJP reach (flops counted
              by torch.utils.flop_counter, 2 per multiply-add; the peak: cores x 2 FMA units x
              the vector's doubles x 2 flops x the clock /proc/cpuinfo gives).
  grid        run.py with grid= (12 cells of Ks x momentum in one batch of --num-seeds seeds a
              cell) against the same cells as a --multirun (a job per cell), default options
              otherwise, each a process, kernels cached: wall times and the ratio.

Every run writes a record of its machine (CPU, instruction set, cores, clock), versions and
numbers to benchmarks/results/ (--record; the committed records are what the documentation quotes:
``--readme`` rewrites its benchmark tables, README and docs/, from the newest record of each section).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

from benchmarks import records
from benchmarks.render import _cpu_name, _row_line, to_markdown
from neurosmc import paper
from neurosmc.codegen import torch_api
from neurosmc.control import NeuroSlidingModeController
from neurosmc.experiment import build_plant, build_reference, run_configuration
from neurosmc.files import write_text
from neurosmc.learning import MomentumFeedbackLearning
from neurosmc.loggers import TensorBoardLogger
from neurosmc.metrics import TrackingMetrics
from neurosmc.networks import RBFLikeNetwork
from neurosmc.plots.throughput import figure_throughput
from neurosmc.robot import JointFriction, RigidBodyRobot, asset_path
from neurosmc.simulation import SimulationSettings
from neurosmc.trajectories import SlantedCircle

ROOT = Path(__file__).resolve().parent.parent
EXPERIMENTS = ROOT / "experiments"  # the entry scripts the benchmark runs as a user would

PAPER_Q0 = paper.Q0


def _paper_setup(duration: float, num_seeds: int, eager: bool = False):
    """(plant, reference, settings, q0, seeds) of the neuro-SMC loop as run.py runs it on the paper's arm."""
    robot = RigidBodyRobot.from_urdf(asset_path("three_link_rods.urdf"))
    settings = SimulationSettings(duration=duration, backend="eager" if eager else "auto")
    q0 = torch.tensor(PAPER_Q0)
    reference = build_reference(robot, SlantedCircle(), settings, q0)
    seeds = list(range(num_seeds))
    return build_plant(robot, JointFriction(), seeds), reference, settings, q0, seeds


def _alternating(labels: tuple[str, str], run_one, repeats: int) -> tuple[dict, list[float], object]:
    """The loop's own time (its kernel's build left out) of ``run_one(label, round)`` for both
    labels, round after round in alternating order, the first round a warm-up. Returns the times
    by label, each round's ratio second / first, and the last run's result.

    On a shared machine the load drifts over seconds: a ratio of neighbours cancels what the
    medians of each side keep, so an overhead is the median of these ratios."""
    times: dict[str, list[float]] = {label: [] for label in labels}
    for rep in range(repeats + 1):
        for label in labels if rep % 2 else labels[::-1]:
            start = time.perf_counter()
            result = run_one(label, rep)
            if rep:
                times[label].append(time.perf_counter() - start - result.setup_time_s)
    ratios = [second / first for first, second in zip(times[labels[0]], times[labels[1]], strict=True)]
    return times, ratios, result


def _overhead_rows(labels: tuple[str, str], times: dict, ratios: list[float]) -> list[dict]:
    return [{"variant": labels[0], "median_s": statistics.median(times[labels[0]]), "overhead": 0.0},
            {"variant": labels[1], "median_s": statistics.median(times[labels[1]]),
             "overhead": statistics.median(ratios) - 1.0, "overhead_range": [min(ratios) - 1.0, max(ratios) - 1.0]}]


def logging_overhead(duration: float, num_seeds: int, repeats: int, every: int, eager: bool = False) -> dict:
    """Wall time of the neuro-SMC loop as run.py runs it (metrics, the figures' recorder, default
    options: the fused kernel) without a logger and with TensorBoardLogger(every); ``eager``: the
    eager loop instead."""
    from benchmarks import throughput as tp

    plant, reference, settings, q0, seeds = _paper_setup(duration, num_seeds, eager)
    labels = ("no logger", f"tensorboard, every {every}")
    with tempfile.TemporaryDirectory() as tmp:
        def run_one(label, rep):
            observers = [] if label == labels[0] else [TensorBoardLogger(Path(tmp) / f"r{rep}", every=every)]
            output = run_configuration(plant, reference, NeuroSlidingModeController(), settings, q0, seeds,
                                       RBFLikeNetwork, MomentumFeedbackLearning(), observers=observers,
                                       progress=tp.no_progress)
            for observer in observers:
                observer.close()
            return output.result

        times, ratios, result = _alternating(labels, run_one, repeats)
    return {"section": "logging",
            "setup": {"duration_s": duration, "num_seeds": num_seeds, "repeats": repeats, "every": every,
                      "threads": result.threads, "path": result.path},
            "rows": _overhead_rows(labels, times, ratios)}


def monitors_overhead(duration: float, num_seeds: int, repeats: int) -> dict:
    """Wall time of the neuro-SMC loop as run.py runs it, its metrics without the stability
    monitors (``metrics.stability=false``) and with them (the default)."""
    from benchmarks import throughput as tp

    plant, reference, settings, q0, seeds = _paper_setup(duration, num_seeds)
    labels = ("metrics.stability=false", "metrics.stability=true")

    def run_one(label, rep):
        return run_configuration(plant, reference, NeuroSlidingModeController(), settings, q0, seeds,
                                 RBFLikeNetwork, MomentumFeedbackLearning(), progress=tp.no_progress,
                                 metrics=TrackingMetrics(stability=label == labels[1])).result

    times, ratios, result = _alternating(labels, run_one, repeats)
    return {"section": "monitors",
            "setup": {"duration_s": duration, "num_seeds": num_seeds, "repeats": repeats, "threads": result.threads,
                      "path": result.path},
            "rows": _overhead_rows(labels, times, ratios)}


REFERENCE_SAMPLES = 20000
SHARED_THREADS_FROM = 4096  # batch size from which neurosmc runs on all --threads


PATHS = ("fast", "eager", "compiled plant")  # fused kernel; op by op; torch.compile of the plant alone
OBSERVED = " observed"  # suffix of the rows timed as run.py runs (its observers on)


def neurosmc_variants(dtypes: list[str], paths: tuple[str, ...] = ("fast", "eager")) -> list[tuple[str, str, str]]:
    return [(c, path, dtype) for dtype in dtypes for path in paths for c in ("nsmc", "smc")]


def _label(controller: str, path: str, dtype: str) -> str:
    return f"neurosmc {'neuro-SMC' if controller == 'nsmc' else 'SMC'} {path} {dtype}"


def _samples_for(rate: float, batch: int, seconds: float, minimum: int, maximum: int) -> int:
    return int(min(maximum, max(minimum, seconds * rate / batch)))


def throughput(batch_sizes: list[int], seconds: float, threads: int, max_python_seeds: int,
               peers: bool = True, dtypes: tuple[str, ...] = ("float64", "float32"),
               paths: tuple[str, ...] = ("fast", "eager"), devices: tuple[str, ...] = ("cpu",),
               echo=print) -> dict:
    """Every method at every batch size; rows as dicts (see the module docstring)."""
    from benchmarks import throughput as tp

    rows = []
    torch_dtypes = {"float64": torch.float64, "float32": torch.float32}
    _, reference = tp.reference_arrays(REFERENCE_SAMPLES)
    check = None
    if peers:
        try:
            check = tp.mujoco_matches()
        except ImportError:
            check = None
    for batch in batch_sizes:
        # below a few thousand seeds a step's loops are too short to share between threads: one thread
        torch.set_num_threads(1 if batch < SHARED_THREADS_FROM else threads)
        # short probes size every run at this B to about `seconds` of wall time (eager, and fast: the
        # fast path's calls then run several samples each, as a long run's do)
        probe = tp.neurosmc_rate("nsmc", False, torch.float64, batch, 4, reference)["samples_per_s"]
        n = _samples_for(probe, batch, seconds, 12, 5000)
        fast_probe = tp.neurosmc_rate("nsmc", True, torch.float64, batch, 50, reference)["samples_per_s"]
        n_fast = _samples_for(fast_probe, batch, seconds, 100, REFERENCE_SAMPLES)
        for controller, path, dtype in neurosmc_variants(list(dtypes), paths):
            samples = n if path == "eager" else n_fast
            if path == "fast" and dtype == "float64":  # unwatched and watched as run.py watches, alternating
                pair = tp.neurosmc_fast_pair(controller, batch, samples, reference)
                labels = (_label(controller, path, dtype), _label(controller, path, dtype) + OBSERVED)
                notes = ("", "; metrics, recorder, progress")
            else:
                pair = (tp.neurosmc_rate(controller, path != "eager", torch_dtypes[dtype], batch, samples, reference,
                                         fuse=path == "fast"),)
                labels, notes = (_label(controller, path, dtype),), ("",)
            for result, label, note in zip(pair, labels, notes, strict=True):
                threads_used = result.pop("threads")
                result["note"] = f"{threads_used} thread{'s' if threads_used > 1 else ''}{note}"
                rows.append({"batch": batch, "method": label, "samples": samples, **result})
                echo(_row_line(rows[-1]))
        if "cuda" in devices:  # the same loop on the GPU: eager, and the fast path (the compiled plant there)
            probe = tp.neurosmc_rate("nsmc", False, torch.float64, batch, 4, reference, device="cuda")
            n_gpu = _samples_for(probe["samples_per_s"], batch, seconds, 12, 5000)
            for controller, path, dtype in neurosmc_variants(list(dtypes), ("fast", "eager")):
                result = tp.neurosmc_rate(controller, path != "eager", torch_dtypes[dtype], batch, n_gpu, reference,
                                          device="cuda")
                result["note"] = torch.cuda.get_device_name()
                rows.append({"batch": batch, "method": _label(controller, path, dtype) + " cuda", "samples": n_gpu,
                             **result})
                echo(_row_line(rows[-1]))
        if not peers:
            continue
        peer_runs = [  # (label, function, arguments)
            ("MuJoCo rollout RK4 (open loop)", tp.mujoco_rollout_rate, (batch, n, threads)),
            ("MuJoCo + Python SMC", tp.mujoco_python_smc_rate, (batch, min(n, 2000), reference, max_python_seeds)),
            ("Pinocchio abaInParallel + NumPy SMC", tp.pinocchio_rate, (batch, n, reference, threads)),
            ("Python/NumPy one seed", tp.numpy_one_seed_rate, (min(n * batch, 500), reference)),
        ]
        for label, function, arguments in peer_runs:
            try:
                result = function(*arguments)
            except ImportError as exc:
                result = {"samples_per_s": None, "compile_s": 0.0, "memory_per_seed_bytes": 0.0, "seeds_run": 0,
                          "note": f"not installed ({exc.name}); pip install -e '.[bench]'"}
            rows.append({"batch": batch, "method": label, "samples": n, **result})
            echo(_row_line(rows[-1]))
    for batch in batch_sizes:
        ours = [r for r in rows if r["batch"] == batch and r["method"].startswith("neurosmc")]
        best = max(r["samples_per_s"] for r in ([r for r in ours if "float64" in r["method"]] or ours))
        for r in rows:
            if r["batch"] == batch:
                r["ratio_to_best_neurosmc_f64"] = None if r["samples_per_s"] is None else r["samples_per_s"] / best
    return {"section": "throughput",
            "setup": {"batch_sizes": batch_sizes, "seconds_per_run": seconds, "threads": threads,
                      "cpu": _cpu_name(), "torch": torch.__version__},
            "mujoco_check": check, "rows": rows}


def constants_section(batch: int, repeats: int) -> dict:
    """What passing the components' constants as data costs, at ``batch`` seeds."""
    from benchmarks import throughput as tp

    num_samples = 2000
    cost = tp.constants_cost(batch, num_samples, repeats)
    base = cost["compiled in"]["median_s"]
    return {"section": "constants", "setup": {"batch": batch, "samples": num_samples, "repeats": repeats},
            "rows": [{"variant": k, "median_s": v["median_s"], "overhead": v["median_s"] / base - 1.0}
                     for k, v in cost.items()]}


def memory_section(durations: list[float], num_seeds: int, echo=print) -> dict:
    """Peak resident memory (the child's maximum RSS, from the kernel's accounting of the process)
    and wall time of ``experiments/run.py sim.num_seeds=<num_seeds> sim.duration=<T>`` for each T,
    into a temporary run directory; the size of what the run wrote there too."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        # a short run first builds the kernel (its size does not depend on T): the compiler, a child
        # process whose memory the measured runs would otherwise count, does not run in them
        subprocess.run([sys.executable, str(EXPERIMENTS / "run.py"), f"hydra.run.dir={tmp}/warm",
                        f"sim.num_seeds={num_seeds}", "sim.duration=0.01"], check=True, capture_output=True)
        for duration in durations:
            out = Path(tmp) / f"T{duration:g}"
            command = [sys.executable, str(EXPERIMENTS / "run.py"), f"hydra.run.dir={out}",
                       f"sim.num_seeds={num_seeds}", f"sim.duration={duration}"]
            start = time.perf_counter()
            with open(Path(tmp) / "stderr.txt", "w") as stderr:
                proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=stderr)
                _, status, usage = os.wait4(proc.pid, 0)
                proc.returncode = os.waitstatus_to_exitcode(status)
            wall = time.perf_counter() - start
            if proc.returncode != 0:
                raise RuntimeError(f"run.py at T = {duration:g} s exited with {proc.returncode}: "
                                   f"{(Path(tmp) / 'stderr.txt').read_text().strip().splitlines()[-1:]}")
            document = json.loads((out / "metrics.json").read_text())
            dt = json.loads((out / "run_info.json").read_text())["config"]["sim"]["dt"]
            written = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
            rows.append({"duration_s": duration, "num_seeds": num_seeds,
                         "samples": round(duration / dt),
                         "peak_rss_mib": usage.ru_maxrss / 1024, "wall_s": wall, "loop_s": document["wall_time_s"],
                         "written_mib": written / 2**20, "path": document["execution"]["path"]})
            echo(f"  T={duration:g} s  B={num_seeds}  peak RSS {rows[-1]['peak_rss_mib']:.0f} MiB  "
                 f"{wall:.1f} s wall")
    first = rows[0]["peak_rss_mib"]
    for row in rows:
        row["rss_ratio_to_first"] = row["peak_rss_mib"] / first
    return {"section": "memory", "setup": {"num_seeds": num_seeds, "durations_s": durations}, "rows": rows}


NETWORKS = (("the paper's RBF-like network (6 hidden)", "rbf_like", ()), ("mlp [16]", "mlp", (16,)),
            ("mlp [64]", "mlp", (64,)), ("mlp [64, 64]", "mlp", (64, 64)), ("mlp [256, 256]", "mlp", (256, 256)))


def peak_flops() -> dict:
    """The cores' float64 arithmetic peak: cores x 2 FMA units x doubles per vector x 2 flops x
    the clock (/proc/cpuinfo's first ``cpu MHz``)."""
    from neurosmc.codegen.cpu_kernel import available_cores, vector_width

    mhz = None
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("cpu MHz"):
                mhz = float(line.split(":", 1)[1])
                break
    except OSError:
        pass
    cores, width = available_cores(), vector_width("double")
    return {"cores": cores, "doubles_per_vector": width, "mhz": mhz,
            "flops_per_s": None if mhz is None else cores * 2 * width * 2 * mhz * 1e6}


_WARM_UP = "from neurosmc.codegen.cpu_kernel import vector_width; vector_width('double'); vector_width('float')"


def network_section(batch: int, seconds: float, repeats: int, echo=print) -> dict:
    """Each of :data:`NETWORKS` in a process of its own with empty kernel caches (this project's
    and torch's), after a process that built only the probes (so the compiler's precompiled
    header exists, as on any machine that has built one kernel, and the measured process's
    compiler is the network kernel's alone). Beside each, in this process: the traffic floors of
    its learned arrays (:mod:`benchmarks.roofline`), against the peak measured here."""
    from benchmarks import roofline
    from neurosmc.codegen.cpu_kernel import available_cores

    peak = peak_flops()
    threads = available_cores() if batch >= 64 else 1  # as sim.num_threads=auto gives the kernel at B
    peak["threads"] = threads
    measured = []  # the peak before each network and after the last: a core's speed varies on a shared machine
    rows = []
    for label, network, hidden in NETWORKS:
        measured.append(roofline.measured_peak(threads))
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "NEUROSMC_CACHE_DIR": f"{cache}/neurosmc", "TORCHINDUCTOR_CACHE_DIR": f"{cache}/torch"}
            subprocess.run([sys.executable, "-c", _WARM_UP], capture_output=True, check=True, env=env,
                           cwd=Path(__file__).resolve().parent.parent)
            command = [sys.executable, "-m", "benchmarks.network_size", "--network", network,
                       "--batch", str(batch), "--seconds", str(seconds), "--repeats", str(repeats)]
            if hidden:
                command += ["--hidden", *map(str, hidden)]
            done = subprocess.run(command, capture_output=True, text=True, env=env, cwd=ROOT)
        if done.returncode != 0:
            raise RuntimeError(f"{label}: {done.stderr.strip().splitlines()[-1:]}")
        row = {"network": label, "hidden": list(hidden), **json.loads(done.stdout.strip().splitlines()[-1])}
        for key, passes in (("floor_kernel_passes", roofline.KERNEL_PASSES), ("floor_fewest_passes",
                                                                              roofline.EXACT_PASSES)):
            row[key] = {"samples_per_s": roofline.traffic_floor(passes, row["learned_parameters"], batch, threads)}
        rows.append(row)
        echo(f"  {label:<42} {row['learned_parameters']:>6} weights  build {row['build_s']:.1f} s "
             f"({row['compiler_peak_mib']:.0f} MiB)  {row['samples_per_s']:.3g} samples/s  "
             f"(its traffic floor {row['floor_fewest_passes']['samples_per_s']:.3g})")
    measured.append(roofline.measured_peak(threads))
    peak["measured_flops_per_s"], peak["measured_flops_per_s_each"] = max(measured), measured
    echo(f"  measured peak: {max(measured) / 1e9:.1f} GFlop/s on {threads} threads (the highest of "
         f"{', '.join(f'{m / 1e9:.1f}' for m in measured)})")
    for row in rows:
        flops = row["product_flops_per_sample"] * row["samples_per_s"]
        row["peak_share"] = flops / peak["measured_flops_per_s"]
        row["nominal_peak_share"] = None if peak["flops_per_s"] is None else flops / peak["flops_per_s"]
        for key in ("floor_kernel_passes", "floor_fewest_passes"):
            row[key]["peak_share"] = row["product_flops_per_sample"] * row[key]["samples_per_s"] / max(measured)
    return {"section": "networks", "setup": {"batch": batch, "seconds": seconds, "repeats": repeats, **peak},
            "rows": rows}


def reproduce_section(repeats: int, echo=print) -> dict:
    """experiments/reproduce.py with default options: its first run with an empty kernel cache of
    this project's (torch's compiler caches as they are), then ``repeats`` runs with it cached."""
    rows = []
    script = EXPERIMENTS / "reproduce.py"
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "NEUROSMC_CACHE_DIR": f"{tmp}/cache"}
        for run in range(1 + repeats):
            start = time.perf_counter()
            done = subprocess.run([sys.executable, str(script), f"hydra.run.dir={tmp}/run{run}"], env=env,
                                  capture_output=True, text=True)
            wall = time.perf_counter() - start
            if done.returncode != 0:
                raise RuntimeError(f"reproduce.py exited with {done.returncode}: "
                                   f"{done.stderr.strip().splitlines()[-1:]}")
            rows.append({"cache": "empty" if run == 0 else "cached", "wall_s": wall})
            echo(f"  reproduce.py, kernel cache {rows[-1]['cache']}: {wall:.1f} s")
    return {"section": "reproduce", "setup": {"repeats": repeats}, "rows": rows}


GRID = {"controller.Ks": [5, 10, 20, 50, 100, 200], "learning.momentum": [0, 0.9]}


def grid_section(seeds: int, repeats: int, echo=print) -> dict:
    """experiments/run.py with ``grid=`` (:data:`GRID`'s cells in one batch) against the same cells
    as a Hydra multirun (one job per cell, Hydra's basic launcher), both on ``seeds`` seeds and
    otherwise default options, as processes with the kernels cached (a first run of each builds
    them); ``repeats`` alternating pairs."""
    script = str(EXPERIMENTS / "run.py")
    cells = math.prod(len(v) for v in GRID.values())
    literal = "{" + ", ".join(f"{k}: [{', '.join(map(str, v))}]" for k, v in GRID.items()) + "}"
    commands = {
        "grid": [sys.executable, script, f"grid={literal}", f"sim.num_seeds={seeds}"],
        "multirun": [sys.executable, script, "--multirun", *(f"{k}={','.join(map(str, v))}" for k, v in GRID.items()),
                     f"sim.num_seeds={seeds}"],
    }
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(1 + repeats):  # the first pair builds the kernels
            for name, command in commands.items():
                where = f"hydra.run.dir={tmp}/{name}{run}" if name == "grid" else f"hydra.sweep.dir={tmp}/{name}{run}"
                start = time.perf_counter()
                done = subprocess.run([*command, where], capture_output=True, text=True)
                wall = time.perf_counter() - start
                if done.returncode != 0:
                    last = done.stderr.strip().splitlines()[-1:]
                    raise RuntimeError(f"{name}: exited with {done.returncode}: {last}")
                if run:
                    rows.append({"variant": name, "wall_s": wall})
                    echo(f"  {name}: {wall:.1f} s")
    return {"section": "grid", "setup": {"grid": GRID, "cells": cells, "seeds_per_cell": seeds, "repeats": repeats},
            "rows": rows}


REAL_ARM = ["experiment=real_arm", "disturbance.step_time=0.5"]  # every option on; its load step within a 1 s run
OTHER_AMOUNTS = ["actuator.effort=[150,100,50]", "actuator.delay=1", "actuator.time_constant=0.0008",
                 "sensor.counts_per_revolution=32768", "disturbance.noise_std=1.0", "disturbance.step_time=0.3"]
PLANT_GRID = {"actuator.effort": [40, 80, 120, 200], "actuator.delay": [0, 1, 2]}


# controller: its target, a share of SMC's rate or samples a second (None: none set)
BASELINES = {"pd_gravity": ("of SMC's", 0.70), "integral_smc": ("of SMC's", 0.70),
             "super_twisting": ("of SMC's", 0.70), "tde": ("of SMC's", 0.70),
             "dob_smc": None, "slotine_li": ("samples/s", 1e6), "lewis": ("samples/s", 1e6)}
BASELINE_OVERRIDES = {"lewis": ["variant=baselines/lewis"]}  # a baseline whose set-up is more than controller=


def baselines_section(batch: int, repeats: int, echo=print) -> dict:
    """Each baseline controller as run.py runs it (metrics and the figures' recorder, fused, 1 s
    simulated) beside the paper's SMC (``controller=smc``), alternating, at ``batch`` seeds: its rate
    and its ratio to SMC's, with the issue's target where it sets one (:data:`BASELINES`)."""
    from neurosmc.run import from_overrides, run

    base = ["sim.duration=1", "logger=none", "figures=false", f"sim.num_seeds={batch}"]
    names = ["smc", *BASELINES]
    specs = {name: from_overrides([*base, *BASELINE_OVERRIDES.get(name, [f"controller={name}"])]) for name in names}
    rates: dict[str, list[float]] = {name: [] for name in names}
    for rep in range(repeats + 1):  # the first round builds the kernels
        for name in names if rep % 2 else names[::-1]:
            report = run(specs[name], progress=False)
            assert report.execution["path"] == "fused", (name, report.execution)
            if rep:
                rates[name].append(specs[name].settings.num_samples * batch / report.slices[0].metrics["wall_time_s"])
    rows = []
    for name in names:
        ratios = [rate / smc for rate, smc in zip(rates[name], rates["smc"], strict=True)]
        rows.append({"controller": name, "batch": batch, "samples_per_s": statistics.median(rates[name]),
                     "ratio_to_smc": statistics.median(ratios), "target": BASELINES.get(name)})
        echo(f"  B={batch} {name:<13} {rows[-1]['samples_per_s']:.3g} samples/s "
             f"({100 * rows[-1]['ratio_to_smc']:.0f}% of SMC's)")
    return {"section": "baselines", "setup": {"batch": batch, "repeats": repeats, "duration_s": 1.0}, "rows": rows}


def plant_section(batch_sizes: list[int], repeats: int, grid_seeds: int, echo=print) -> dict:
    """The paper's neuro-SMC as run.py runs it (metrics and the figures' recorder, fused) on the ideal
    plant and with every option of ``experiment=real_arm`` on, side by side at each batch size
    (alternating, 1 s simulated, the loop's own time); whether a change of the real arm's amounts
    alone builds a kernel; and a saturation x delay grid (:data:`PLANT_GRID`) on the real arm in
    one batch against each cell run on its own."""
    from neurosmc.run import from_overrides, run

    base = ["sim.duration=1", "logger=none", "figures=false"]
    rows = []
    for batch in batch_sizes:
        specs = {"ideal plant": from_overrides([*base, f"sim.num_seeds={batch}"]),
                 "real arm": from_overrides([*base, *REAL_ARM, f"sim.num_seeds={batch}"])}
        rates: dict[str, list[float]] = {label: [] for label in specs}
        for rep in range(repeats + 1):  # the first round builds the kernels
            for label in specs if rep % 2 else list(specs)[::-1]:
                report = run(specs[label], progress=False)
                assert report.execution["path"] == "fused", (label, report.execution)
                if rep:
                    rates[label].append(specs[label].settings.num_samples * batch
                                        / report.slices[0].metrics["wall_time_s"])
        ratios = [real / ideal for ideal, real in zip(rates["ideal plant"], rates["real arm"], strict=True)]
        for label in specs:
            rows.append({"kind": "rate", "batch": batch, "variant": label,
                         "samples_per_s": statistics.median(rates[label]),
                         "ratio_to_ideal": 1.0 if label == "ideal plant" else statistics.median(ratios)})
            echo(f"  B={batch:<6} {label:<12} {rows[-1]['samples_per_s']:.3g} samples/s "
                 f"({100 * rows[-1]['ratio_to_ideal']:.0f}% of the ideal plant's)")
    other = run(from_overrides([*base, *REAL_ARM, *OTHER_AMOUNTS, f"sim.num_seeds={batch_sizes[0]}"]), progress=False)
    rows.append({"kind": "rebuild", "variant": "real arm, other amounts", "kernel": other.execution["kernel"]})
    echo(f"  real arm with other amounts: kernel {other.execution['kernel']}")
    literal = "{" + ", ".join(f"{k}: [{', '.join(map(str, v))}]" for k, v in PLANT_GRID.items()) + "}"
    start = time.perf_counter()
    grid = run(from_overrides([*base, *REAL_ARM, f"sim.num_seeds={grid_seeds}", f"grid={literal}"]), progress=False)
    grid_wall = time.perf_counter() - start
    worst, alone_wall = 0.0, 0.0
    for cell in grid.slices:
        start = time.perf_counter()
        alone = run(from_overrides([*base, *REAL_ARM, f"sim.num_seeds={grid_seeds}",
                                    *(f"{key}={value}" for key, value in cell.values.items())]), progress=False)
        alone_wall += time.perf_counter() - start
        for key in ("rms_joint_error", "saturated_fraction"):
            a, b = (torch.tensor(x.metrics[key]["per_seed"], dtype=torch.float64) for x in (cell, alone.slices[0]))
            worst = max(worst, float(((a - b).abs() / b.abs().clamp_min(1e-12)).max()))
    rows.append({"kind": "grid", "variant": "grid", "cells": len(grid.slices), "seeds": grid_seeds,
                 "wall_s": grid_wall, "separate_wall_s": alone_wall, "max_relative_difference": worst})
    echo(f"  grid of {len(grid.slices)} cells x {grid_seeds} seeds: {grid_wall:.1f} s in one batch, "
         f"{alone_wall:.1f} s cell by cell, cells equal to their own runs to {worst:.1e}")
    return {"section": "plant", "setup": {"batch_sizes": batch_sizes, "repeats": repeats, "duration_s": 1.0,
                                          "real_arm": REAL_ARM, "grid": PLANT_GRID, "grid_seeds": grid_seeds},
            "rows": rows}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--section", choices=["throughput", "logging", "monitors", "constants", "memory", "networks",
                                              "baselines",
                                              "reproduce", "grid", "plant", "all"], default="all")
    parser.add_argument("--network-seeds", type=int, default=1024, help="networks: seeds of each run")
    parser.add_argument("--network-seconds", type=float, default=3.0,
                        help="networks: about how long each timed run takes (its samples follow)")
    parser.add_argument("--record", type=Path, default=records.RESULTS,
                        help="where the run's record goes (default benchmarks/results)")
    parser.add_argument("--no-record", action="store_true", help="write no record")
    parser.add_argument("--readme", action="store_true",
                        help="rewrite the documentation's benchmark tables from the committed records, and run nothing")
    parser.add_argument("--batch-sizes", type=int, nargs="+", default=[1, 64, 1024, 16384, 65536])
    parser.add_argument("--seconds", type=float, default=2.0, help="about how long each throughput run takes")
    parser.add_argument("--threads", type=int, default=2, help="torch, MuJoCo and Pinocchio threads")
    parser.add_argument("--max-python-seeds", type=int, default=64,
                        help="seeds the sequential MuJoCo + Python loop runs (its rate does not depend on B)")
    parser.add_argument("--no-peers", action="store_true", help="neurosmc only")
    parser.add_argument("--dtypes", nargs="+", choices=["float64", "float32"], default=["float64", "float32"])
    parser.add_argument("--duration", type=float, default=1.0, help="simulated seconds per run")
    parser.add_argument("--num-seeds", type=int, default=32)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--every", type=int, default=10, help="logger cadence (samples)")
    parser.add_argument("--eager", action="store_true", help="logging: run the eager loop (default: as run.py, fused)")
    parser.add_argument("--compiled-plant", action="store_true",
                        help="throughput: also run backend=compiled (torch.compile of the plant alone)")
    parser.add_argument("--gpu", choices=["auto", "yes", "no"], default="auto",
                        help="throughput: also run neurosmc on the GPU (auto: when there is one)")
    parser.add_argument("--memory-durations", type=float, nargs="+", default=[10.0, 600.0],
                        help="memory: simulated seconds of each run.py run")
    parser.add_argument("--memory-seeds", type=int, default=1024, help="memory: seeds of each run.py run")
    parser.add_argument("--out", type=Path, default=Path("outputs/benchmark"))
    args = parser.parse_args(argv)
    if args.readme:
        changed = records.update_readme()
        print("the documentation's benchmark tables " + ("rewritten from " + ", ".join(changed) if changed else
                                                        "already match the records"))
        return 0
    numbers = [args.duration, args.num_seeds, args.repeats, args.every, args.seconds, args.threads,
               args.max_python_seeds, *args.batch_sizes, args.memory_seeds, *args.memory_durations]
    if any(x <= 0 for x in numbers):
        print("error: --duration, --num-seeds, --repeats, --every, --seconds, --threads, --max-python-seeds, "
              "--batch-sizes, --memory-seeds and --memory-durations must be positive", file=sys.stderr)
        return 2
    if args.gpu == "yes" and not torch.cuda.is_available():
        print("error: --gpu yes: this machine has no CUDA device (or torch was built without CUDA)", file=sys.stderr)
        return 2
    gpu = args.gpu == "yes" or (args.gpu == "auto" and torch.cuda.is_available())
    devices = ("cpu", "cuda") if gpu else ("cpu",)
    results = []
    if args.section in ("throughput", "all"):
        # one compiled plant per batch size and dtype, all in this process: more than torch.compile's default 8
        torch_api.raise_recompile_limit(64)
        torch.set_num_threads(args.threads)
        print(f"throughput at B = {args.batch_sizes} ({args.threads} threads); compiling the fast path takes "
              "a few seconds per batch size and dtype", flush=True)
        results.append(throughput(sorted(args.batch_sizes), args.seconds, args.threads, args.max_python_seeds,
                                  peers=not args.no_peers, dtypes=tuple(args.dtypes),
                                  paths=PATHS if args.compiled_plant else PATHS[:2], devices=devices,
                                  echo=lambda line: print(line, flush=True)))
    if args.section in ("logging", "all"):
        torch.set_num_threads(1)
        results.append(logging_overhead(args.duration, args.num_seeds, args.repeats, args.every, args.eager))
    if args.section in ("monitors", "all"):
        torch.set_num_threads(1)
        results.append(monitors_overhead(args.duration, args.num_seeds, args.repeats))
    if args.section in ("constants", "all"):
        results.append(constants_section(max(args.batch_sizes), args.repeats))
    if args.section in ("memory", "all"):
        print(f"memory: run.py at B = {args.memory_seeds} for T = {args.memory_durations} s", flush=True)
        results.append(memory_section(args.memory_durations, args.memory_seeds,
                                      echo=lambda line: print(line, flush=True)))
    if args.section in ("reproduce", "all"):
        print("reproduce: experiments/reproduce.py with an empty kernel cache, then cached", flush=True)
        results.append(reproduce_section(min(args.repeats, 3), echo=lambda line: print(line, flush=True)))
    if args.section in ("networks", "all"):
        print(f"networks: neuro-SMC at B = {args.network_seeds}, each network's kernel built from an empty cache",
              flush=True)
        results.append(network_section(args.network_seeds, args.network_seconds, min(args.repeats, 3),
                                       echo=lambda line: print(line, flush=True)))
    if args.section in ("grid", "all"):
        print(f"grid: run.py grid= against --multirun, {args.num_seeds} seeds a cell", flush=True)
        results.append(grid_section(args.num_seeds, min(args.repeats, 3), echo=lambda line: print(line, flush=True)))
    if args.section in ("plant", "all"):
        print("plant: the ideal plant against the real arm's, fused, side by side", flush=True)
        results.append(plant_section([1024, 16384], min(args.repeats, 3), args.num_seeds,
                                     echo=lambda line: print(line, flush=True)))
    if args.section in ("baselines", "all"):
        print("baselines: each baseline controller beside SMC, fused, side by side", flush=True)
        results.append(baselines_section(1024, min(args.repeats, 3), echo=lambda line: print(line, flush=True)))
    text = "\n".join(to_markdown(r) for r in results)
    print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    write_text(args.out / "benchmark.md", text)
    write_text(args.out / "benchmark.json", json.dumps(results, indent=2) + "\n")
    for r in results:
        if r["section"] == "throughput":
            figure_throughput(r["rows"], args.out / "throughput.png")
    print(f"Written to {args.out}")
    if not args.no_record:
        print(f"Recorded in {records.write(results, args.record)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

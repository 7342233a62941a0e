"""The benchmark's tables as Markdown, from a section's result or a committed record: what
``python -m benchmarks.benchmark`` prints and ``--readme`` writes into the documentation pages."""

from __future__ import annotations

import os
import statistics
from pathlib import Path


def _row_line(r: dict) -> str:
    rate = "—" if r["samples_per_s"] is None else f"{r['samples_per_s']:.3g}"
    return f"  B={r['batch']:<6} {r['method']:<40} {rate:>10} samples/s  {r['note']}"


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip() + f" ({os.cpu_count()} logical CPUs)"
    except OSError:
        pass
    return f"{os.cpu_count()} logical CPUs"


def throughput_markdown(result: dict) -> str:
    setup = result["setup"]
    lines = [f"### throughput (control samples/s; {setup['cpu']}, {setup['threads']} threads, torch {setup['torch']})",
             ""]
    if result.get("mujoco_check"):
        c = result["mujoco_check"]
        lines += [f"MuJoCo's model against ours: max |ΔM| = {c['max_mass_matrix_difference']:.1e}, "
                  f"max |Δ(C q̇ + G)| = {c['max_bias_difference']:.1e} at 16 random states.", ""]
    lines += ["| B | method | samples/s | ratio to best neurosmc f64 | compile (s) | memory/seed | note |",
              "|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        rate = "—" if r["samples_per_s"] is None else f"{r['samples_per_s']:.3g}"
        ratio = "—" if r.get("ratio_to_best_neurosmc_f64") is None else f"{r['ratio_to_best_neurosmc_f64']:.3g}"
        compile_s = f"{r['compile_s']:.1f}" if r["compile_s"] else ""
        memory = f"{r['memory_per_seed_bytes'] / 1024:.1f} KiB" if r["memory_per_seed_bytes"] else ""
        lines.append(f"| {r['batch']} | {r['method']} | {rate} | {ratio} | {compile_s} | {memory} | {r['note']} |")
    return "\n".join(lines) + "\n"


def memory_markdown(result: dict) -> str:
    lines = [f"### memory (run.py, default options, B = {result['setup']['num_seeds']})", "",
             "| T (s) | control samples | peak RSS (MiB) | ratio to the first | wall (s) | loop (s) | written (MiB) |",
             "|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        lines.append(f"| {r['duration_s']:g} | {r['samples']} | {r['peak_rss_mib']:.0f} "
                     f"| {r['rss_ratio_to_first']:.2f} | {r['wall_s']:.1f} | {r['loop_s']:.1f} "
                     f"| {r['written_mib']:.1f} |")
    return "\n".join(lines) + "\n"


def networks_markdown(result: dict) -> str:
    setup = result["setup"]
    measured = setup.get("measured_flops_per_s")
    nominal = ""
    if setup.get("flops_per_s"):
        nominal = (f"; nominal {setup['flops_per_s'] / 1e9:.1f} GFlop/s = {setup['cores']} cores x 2 FMA x "
                   f"{setup['doubles_per_vector']} doubles x 2 x {setup['mhz']:.0f} MHz")
    each = setup.get("measured_flops_per_s_each", [])
    spread = f", the highest of {len(each)} measurements from {min(each) / 1e9:.1f}" if len(each) > 1 else ""
    peak = (f"; peak {measured / 1e9:.1f} GFlop/s measured on {setup['threads']} threads{spread}{nominal}" if measured
            else nominal)
    lines = [f"### networks (neuro-SMC, B = {setup['batch']}, float64{peak})", ""]
    floors = all("floor_fewest_passes" in r for r in result["rows"])
    header = ("| network | learned weights | kernel build (s) | compiler peak (MiB) | samples/s | product flops "
              "per sample | share of peak | η′ | seeds diverged |")
    if floors:
        header += " traffic floor, the kernel's 4 passes | the fewest passes (3) |"
    lines += [header, "|---" * header.count(" | ") + "|---|"]
    for r in result["rows"]:
        share = "—" if r["peak_share"] is None else f"{100 * r['peak_share']:.1f}%"
        line = (f"| {r['network']} | {r['learned_parameters']} | {r['build_s']:.1f} | "
                f"{r['compiler_peak_mib']:.0f} | {r['samples_per_s']:.3g} | {r['product_flops_per_sample']} "
                f"| {share} | {r.get('learning_rate', '—')} | {r.get('diverged', '—')} of {setup['batch']} |")
        if floors:
            line += "".join(f" {r[k]['samples_per_s']:.3g} ({100 * r[k]['peak_share']:.0f}%) |"
                            for k in ("floor_kernel_passes", "floor_fewest_passes"))
        lines.append(line)
    return "\n".join(lines) + "\n"


def grid_markdown(result: dict) -> str:
    setup = result["setup"]
    walls = {v: [r["wall_s"] for r in result["rows"] if r["variant"] == v] for v in ("grid", "multirun")}
    grid, multirun = statistics.median(walls["grid"]), statistics.median(walls["multirun"])
    keys = " x ".join(f"{k} ({len(v)})" for k, v in setup["grid"].items())
    return (f"### grid ({setup['cells']} cells of {keys}, {setup['seeds_per_cell']} seeds each, run.py defaults)\n\n"
            "| how | wall time (s), median of " + str(len(walls["grid"])) + " | |\n|---|---|---|\n"
            f"| `grid=` (one batch of {setup['cells'] * setup['seeds_per_cell']} seeds) | {grid:.1f} | "
            f"{multirun / grid:.1f}x faster |\n"
            f"| `--multirun` (one job per cell) | {multirun:.1f} | |\n")


def reproduce_markdown(result: dict) -> str:
    cached = [r["wall_s"] for r in result["rows"] if r["cache"] == "cached"]
    first = [r["wall_s"] for r in result["rows"] if r["cache"] == "empty"]
    span = f"{min(cached):.1f}–{max(cached):.1f} s over {len(cached)} runs" if len(cached) > 1 else f"{cached[0]:.1f} s"
    return ("### reproduce (experiments/reproduce.py, default options)\n\n"
            f"**{span}** with its kernels cached; {first[0]:.1f} s for the first run, which builds them.\n")


def plant_markdown(result: dict) -> str:
    setup, rows = result["setup"], result["rows"]
    lines = [f"### plant (the paper's neuro-SMC as run.py runs it, fused, {setup['duration_s']:g} s simulated; "
             f"the real arm: {' '.join(setup['real_arm'])})", "",
             "| B | ideal plant (samples/s) | real arm (samples/s) | real arm / ideal |", "|---|---|---|---|"]
    for batch in setup["batch_sizes"]:
        ideal, real = (next(r for r in rows if r["kind"] == "rate" and r["batch"] == batch and r["variant"] == v)
                       for v in ("ideal plant", "real arm"))
        lines.append(f"| {batch} | {ideal['samples_per_s']:.3g} | {real['samples_per_s']:.3g} | "
                     f"{100 * real['ratio_to_ideal']:.0f}% |")
    rebuild = next(r for r in rows if r["kind"] == "rebuild")
    grid = next(r for r in rows if r["kind"] == "grid")
    keys = " x ".join(f"{k} ({len(v)})" for k, v in setup["grid"].items())
    lines += ["", f"The real arm with other amounts of every option: its kernel {rebuild['kernel']}. A grid of "
              f"{keys} on the real arm, {grid['cells']} cells x {grid['seeds']} seeds in one batch: "
              f"{grid['wall_s']:.1f} s against {grid['separate_wall_s']:.1f} s cell by cell, every cell's per-seed "
              f"errors and saturated fractions equal to its own run's to {grid['max_relative_difference']:.1e}."]
    return "\n".join(lines) + "\n"


def baselines_markdown(result: dict) -> str:
    setup = result["setup"]
    lines = [f"### baselines (each controller as run.py runs it, fused, {setup['duration_s']:g} s simulated, "
             f"B = {setup['batch']})", "", "| controller | samples/s | of SMC's rate | target |", "|---|---|---|---|"]
    for row in result["rows"]:
        kind, value = row["target"] or (None, None)
        target = ("" if kind is None else f"≥ {100 * value:.0f}% of SMC's" if kind == "of SMC's"
                  else f"≥ {value:.0e} samples/s")
        lines.append(f"| {row['controller']} | {row['samples_per_s']:.3g} | {100 * row['ratio_to_smc']:.0f}% | "
                     f"{target} |")
    return "\n".join(lines) + "\n"


def to_markdown(result: dict) -> str:
    if result["section"] == "baselines":
        return baselines_markdown(result)
    if result["section"] == "reproduce":
        return reproduce_markdown(result)
    if result["section"] == "throughput":
        return throughput_markdown(result)
    if result["section"] == "memory":
        return memory_markdown(result)
    if result["section"] == "networks":
        return networks_markdown(result)
    if result["section"] == "grid":
        return grid_markdown(result)
    if result["section"] == "plant":
        return plant_markdown(result)
    setup = ", ".join(f"{k}={v}" for k, v in result["setup"].items())
    lines = [f"### {result['section']} ({setup})", "", "| variant | median wall time (s) | overhead |", "|---|---|---|"]
    for row in result["rows"]:
        spread = row.get("overhead_range")
        within = f" ({100 * spread[0]:+.1f}% to {100 * spread[1]:+.1f}%)" if spread else ""
        lines.append(f"| {row['variant']} | {row['median_s']:.3f} | {100 * row['overhead']:+.1f}%{within} |")
    return "\n".join(lines) + "\n"

"""The benchmark's records: what each run measured, on which machine, with which versions.

A run of ``benchmarks/benchmark.py`` writes one JSON file to ``benchmarks/results/`` (committed):
``{"date", "machine": {cpu, isa, doubles_per_vector, cores, logical_cpus, mhz}, "versions":
{python, torch, numpy, mujoco, pinocchio, commit}, "results": [one dict per section]}``. The
documentation's benchmark tables (on any page: the README, ``docs/``) sit between ``<!--
benchmark:<name> -->`` and ``<!-- /benchmark:<name> -->`` and are generated from the newest record
holding the section they show (:func:`update_readme`; ``tests/test_benchmark.py`` checks that the
committed pages and records agree).
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
_BLOCK = re.compile(r"(<!-- benchmark:(\w+) -->\n)(.*?)(<!-- /benchmark:\2 -->)", re.S)


def machine() -> dict:
    """This machine as the records name it: CPU model, the instruction set the kernels are built
    for (torch's choice, ``ATEN_CPU_CAPABILITY``), doubles per vector, cores this process may use,
    logical CPUs, the clock /proc/cpuinfo gives."""
    import torch

    from neurosmc.codegen.cpu_kernel import available_cores, vector_width

    cpu, mhz = platform.processor() or "unknown CPU", None
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name") and cpu in ("unknown CPU", platform.processor()):
                cpu = line.split(":", 1)[1].strip()
            if line.startswith("cpu MHz") and mhz is None:
                mhz = float(line.split(":", 1)[1])
    except OSError:
        pass
    return {"cpu": cpu, "isa": torch.backends.cpu.get_cpu_capability(), "doubles_per_vector": vector_width("double"),
            "cores": available_cores(), "logical_cpus": os.cpu_count(), "mhz": mhz}


def versions() -> dict:
    import numpy
    import torch

    out = {"python": platform.python_version(), "torch": torch.__version__, "numpy": numpy.__version__}
    for name in ("mujoco", "pinocchio"):
        try:
            out[name] = __import__(name).__version__
        except ImportError:
            out[name] = None
    try:
        out["commit"] = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                       text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        out["commit"] = None
    return out


def write(results: list[dict], directory: Path = RESULTS) -> Path:
    """The run's record, ``<date>-<isa>-<sections>.json`` in ``directory`` (a number appended when
    such a file exists)."""
    from neurosmc.files import write_text

    now = datetime.datetime.now(datetime.timezone.utc)
    record = {"date": now.strftime("%Y-%m-%d %H:%M UTC"), "machine": machine(), "versions": versions(),
              "results": results}
    directory.mkdir(parents=True, exist_ok=True)
    stem = f"{now:%Y-%m-%d}-{record['machine']['isa']}-{'-'.join(r['section'] for r in results)}"
    path, n = directory / f"{stem}.json", 1
    while path.exists():
        n += 1
        path = directory / f"{stem}-{n}.json"
    write_text(path, json.dumps(record, indent=2) + "\n")
    return path


def load(directory: Path = RESULTS) -> list[tuple[Path, dict]]:
    """Every record, oldest first (by date, then file name)."""
    found = [(path, json.loads(path.read_text())) for path in sorted(directory.glob("*.json"))]
    return sorted(found, key=lambda item: (item[1]["date"], item[0].name))


def newest(section: str, directory: Path = RESULTS) -> tuple[Path, dict, dict] | None:
    """(path, record, the section's result) of the newest record holding ``section``."""
    for path, record in reversed(load(directory)):
        for result in record["results"]:
            if result["section"] == section:
                return path, record, result
    return None


def source_line(path: Path, record: dict) -> str:
    m, v = record["machine"], record["versions"]
    clock = f", {m['mhz']:.0f} MHz" if m.get("mhz") else ""
    return (f"*From `{path.relative_to(ROOT)}` ({record['date']}): {m['cpu']}, {m['cores']} cores, "
            f"{m['isa']} ({m['doubles_per_vector']} doubles a vector){clock}; torch {v['torch']}, "
            f"commit {v['commit']}.*")


def _pivot(result: dict) -> str:
    """The throughput rows as a method × B table of samples/s."""
    batches = result["setup"]["batch_sizes"]
    methods = list(dict.fromkeys(r["method"] for r in result["rows"]))
    rate = {(r["method"], r["batch"]): r["samples_per_s"] for r in result["rows"]}
    lines = ["| method | " + " | ".join(f"B = {b}" for b in batches) + " |", "|---|" + "---|" * len(batches)]
    for method in methods:
        cells = [("—" if rate.get((method, b)) is None else f"{rate[(method, b)]:.3g}") for b in batches]
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _ratios(result: dict) -> str:
    """What the throughput table says, as ratios read from it."""
    rate = {(r["method"], r["batch"]): r["samples_per_s"] for r in result["rows"]}
    fused, observed = "neurosmc neuro-SMC fast float64", "neurosmc neuro-SMC fast float64 observed"
    lines = []
    for b in result["setup"]["batch_sizes"]:
        if rate.get((fused, b)) and rate.get((observed, b)) and b >= 1024:
            lines.append(f"- B = {b}: observed as run.py runs it, {100 * rate[(observed, b)] / rate[(fused, b)]:.0f}% "
                         f"of the unwatched kernel ({rate[(observed, b)] / 1e6:.2f} M against "
                         f"{rate[(fused, b)] / 1e6:.2f} M samples/s)")
    top = max(result["setup"]["batch_sizes"])
    for peer in ("MuJoCo rollout RK4 (open loop)", "Pinocchio abaInParallel + NumPy SMC",
                 "neurosmc neuro-SMC eager float64"):
        if rate.get((fused, top)) and rate.get((peer, top)):
            lines.append(f"- B = {top}: the fused neuro-SMC loop at {rate[(fused, top)] / rate[(peer, top)]:.0f}x "
                         f"{peer}")
    return "\n".join(lines)


def _targets(directory: Path) -> str:
    """The network-size targets against the newest networks and throughput records."""
    found = newest("networks", directory)
    if found is None:
        return "No networks record yet."
    rows = {r["network"]: r for r in found[2]["rows"]}
    lines = ["| target | measured | |", "|---|---|---|"]
    for label, limit in (("mlp [64, 64]", 30.0), ("mlp [256, 256]", 120.0)):
        if label in rows:
            r = rows[label]
            lines.append(f"| `network=mlp network.hidden={label[4:].replace(' ', '')}` builds in under {limit:g} s | "
                         f"{r['build_s']:.1f} s, the compiler at {r['compiler_peak_mib']:.0f} MiB | "
                         f"{'met' if r['build_s'] < limit else 'not met'} |")
    if "mlp [64, 64]" in rows and rows["mlp [64, 64]"]["peak_share"] is not None:
        share = rows["mlp [64, 64]"]["peak_share"]
        r = rows["mlp [64, 64]"]
        floor = (f"; moving its weights and memory through the fewest passes an exact kernel makes allows "
                 f"{100 * r['floor_fewest_passes']['peak_share']:.0f}%" if "floor_fewest_passes" in r else "")
        measured = "measured " if "measured_flops_per_s" in found[2]["setup"] else ""
        lines.append(f"| [64, 64] at B = {found[2]['setup']['batch']}: at least 25% of the cores' arithmetic peak | "
                     f"{100 * share:.1f}% of the {measured}peak (its products' flops){floor} | "
                     f"{'met' if share >= 0.25 else 'not met'} |")
    throughput = newest("throughput", directory)
    if throughput is not None:
        rate = {(r["method"], r["batch"]): r["samples_per_s"] for r in throughput[2]["rows"]}
        for b in (1024, 16384):
            fused, observed = rate.get(("neurosmc neuro-SMC fast float64", b)), rate.get(
                ("neurosmc neuro-SMC fast float64 observed", b))
            if fused and observed:
                lines.append(f"| run.py (default metrics and monitors) at B = {b}: at least 80% of the unwatched "
                             f"kernel ({throughput[1]['machine']['isa']}) | {100 * observed / fused:.0f}% | "
                             f"{'met' if observed >= 0.8 * fused else 'not met'} |")
    return "\n".join(lines)


def block(name: str, directory: Path = RESULTS) -> str:
    """The documentation's block ``name`` (``throughput``, ``networks``, ``memory``, ``targets``) as
    generated from the records."""
    from benchmarks.render import (
        baselines_markdown,
        grid_markdown,
        memory_markdown,
        networks_markdown,
        plant_markdown,
        reproduce_markdown,
    )

    if name == "targets":
        sources = [source_line(found[0], found[1]) for section in ("networks", "throughput")
                   if (found := newest(section, directory)) is not None]
        return "\n\n".join([*sources, _targets(directory)]) + "\n"
    found = newest(name, directory)
    if found is None:
        return f"No {name} record yet: `python -m benchmarks.benchmark --section {name}` writes one.\n"
    path, record, result = found
    if name == "throughput":
        body = _pivot(result) + "\n\n" + _ratios(result)
    elif name == "networks":
        body = networks_markdown(result).split("\n", 2)[2].rstrip()
    elif name == "memory":
        body = memory_markdown(result).split("\n", 2)[2].rstrip()
    elif name == "reproduce":
        body = reproduce_markdown(result).split("\n", 2)[2].rstrip()
    elif name == "grid":
        body = grid_markdown(result).split("\n", 2)[2].rstrip()
    elif name == "plant":
        body = plant_markdown(result).split("\n", 2)[2].rstrip()
    elif name == "baselines":
        body = baselines_markdown(result).split("\n", 2)[2].rstrip()
    else:
        raise ValueError(f"no benchmark block {name!r}")
    return f"{source_line(path, record)}\n\n{body}\n"


def readme_blocks(text: str) -> dict[str, str]:
    """The benchmark blocks of a page's ``text`` by name, as they stand."""
    return {m.group(2): m.group(3) for m in _BLOCK.finditer(text)}


def update_readme(readme: Path | None = None, directory: Path = RESULTS) -> list[str]:
    """Rewrite every benchmark block of the documentation (``readme``: one page instead; default:
    every page, :func:`docs_tools.pages.pages`) from the records; the names of those that changed."""
    from docs_tools.pages import pages

    changed = []
    for page in [readme] if readme is not None else pages():
        changed += _update_page(page, directory)
    return changed


def _update_page(readme: Path, directory: Path) -> list[str]:
    from neurosmc.files import write_text

    text = readme.read_text()
    changed = []

    def replace(m):
        new = block(m.group(2), directory)
        if new != m.group(3):
            changed.append(m.group(2))
        return m.group(1) + new + m.group(4)

    updated = _BLOCK.sub(replace, text)
    if changed:
        write_text(readme, updated)
    return changed

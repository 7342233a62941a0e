"""The on-disk kernel cache, as real processes: an entry cut short (a build killed midway) is
rebuilt, never loaded; processes building the same kernel at once get one build."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from neurosmc.codegen import torch_api

pytestmark = [pytest.mark.skipif(torch_api.missing() is not None, reason="no C++ tool chain"),
              pytest.mark.slow]  # processes building kernels: left out of make test-fast

SCRIPT = r"""
import os, sys, time, torch
from pathlib import Path
from neurosmc.codegen import cpu_kernel
source = 'extern "C" void kernel(double* x, int64_t n) { for (int64_t i = 0; i < n; ++i) x[i] = 2.0 * x[i] + %s; }'
if len(sys.argv) > 2:  # a barrier: every process calls build once all of them are ready
    ready, count = Path(sys.argv[2]), int(sys.argv[3])
    ready.mkdir(exist_ok=True)
    (ready / str(os.getpid())).touch()
    while len(list(ready.iterdir())) < count:
        time.sleep(0.01)
built = []
start = time.time()
kernel, _ = cpu_kernel.build(source % sys.argv[1], ["double*", "int64_t"], built=built)
end = time.time()
x = torch.ones(3, dtype=torch.float64)
kernel(x, 3)
print("built" if built[0] else "cached", float(x[2]), start, end)
"""


def _start(cache: Path, constant: str, *barrier: str) -> subprocess.Popen:
    env = {**os.environ, "NEUROSMC_CACHE_DIR": str(cache), "TORCHINDUCTOR_CACHE_DIR": str(cache / "torch")}
    return subprocess.Popen([sys.executable, "-c", SCRIPT, constant, *barrier], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


def _timed(proc: subprocess.Popen) -> tuple[str, float, float, float]:
    """(built or cached, the kernel's result, when its build call started, when it returned)."""
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    word, value, start, end = out.split()
    return word, float(value), float(start), float(end)


def _result(proc: subprocess.Popen) -> tuple[str, float]:
    return _timed(proc)[:2]


def test_a_cut_short_cache_entry_is_rebuilt_not_loaded(tmp_path):
    cache = tmp_path / "cache"
    assert _result(_start(cache, "5.0")) == ("built", 7.0)
    assert _result(_start(cache, "5.0")) == ("cached", 7.0)
    (entry,) = (cache / "kernels").glob("*.so")
    entry.write_bytes(entry.read_bytes()[: entry.stat().st_size // 2])  # as a build killed midway leaves it
    assert _result(_start(cache, "5.0")) == ("built", 7.0)
    assert _result(_start(cache, "5.0")) == ("cached", 7.0)


def test_processes_building_the_same_kernel_at_once_get_one_build(tmp_path):
    """Three processes call the build at once (a barrier), so all of them ask while it is being
    built: one builds, the other two wait for it and load it."""
    cache = tmp_path / "cache"
    procs = [_start(cache, "11.0", str(tmp_path / "ready"), "3") for _ in range(3)]
    results = sorted(_timed(p) for p in procs)
    assert [r[:2] for r in results] == [("built", 13.0), ("cached", 13.0), ("cached", 13.0)]
    # every build call was under way at one moment (the last to start began before the first to
    # return ended): the two that loaded the kernel asked for it while it was being built, and waited
    assert max(start for _, _, start, _ in results) < min(end for _, _, _, end in results)

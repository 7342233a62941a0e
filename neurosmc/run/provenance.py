"""What a run's numbers depend on besides its config: versions, the commit, the CPU's vector width
(``run_info.json``, written beside the metrics)."""

from __future__ import annotations

import platform
import subprocess
from importlib import metadata
from pathlib import Path

PACKAGES = ("torch", "numpy", "hydra-core", "pytorch-kinematics", "omegaconf")
_HERE = Path(__file__).resolve().parent


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(["git", *args], capture_output=True, text=True, timeout=5, cwd=_HERE)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout if out.returncode == 0 else None


def git_commit() -> str | None:
    """The checkout's commit (None outside a git checkout)."""
    out = _git("rev-parse", "HEAD")
    return out.strip() or None if out is not None else None


def git_dirty() -> bool | None:
    """Whether the work tree has changes not committed (None outside a git checkout)."""
    out = _git("status", "--porcelain", "--untracked-files=no")
    return None if out is None else bool(out.strip())


def versions() -> dict[str, str | None]:
    """The versions a run's numbers depend on."""
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def vector_width() -> dict[str, int] | None:
    """Seeds per SIMD vector of the fused kernel, float64 and float32 (None without a compiler)."""
    from neurosmc.codegen.cpu_kernel import KernelBuildError
    from neurosmc.simulation import fused_loop

    try:
        return {"float64": fused_loop.vector_width("double"), "float32": fused_loop.vector_width("float")}
    except KernelBuildError:
        return None


def run_info(config: dict | None, seeds: list[int] | None = None, execution: dict | None = None,
             argv: list[str] | None = None) -> dict:
    """Provenance written beside the metrics: the resolved config (None for a run built in code),
    the seeds, the versions, the vector width, how the run executed, the git commit and whether the
    work tree was dirty, the command line (``argv``, given by an entry script)."""
    return {"config": config, "seeds": seeds, "versions": versions(), "vector_width": vector_width(),
            "execution": execution, "git_commit": git_commit(), "git_dirty": git_dirty(), "argv": argv}

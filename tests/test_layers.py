"""The library's architecture as its import graph: every import inside ``neurosmc`` (at a module's
top or inside a function alike) goes from a package to one below it in :data:`LAYERS`, so data flow
one way (config -> components -> simulation loop -> metrics / logs / plots) and no cycle exists;
nothing in ``neurosmc`` imports the entry scripts, and only the run layer's config modules import
Hydra (its ``instantiate`` and compose API: :mod:`neurosmc.run.config`). Outside it, the tests,
the benchmark and the docs tooling import no entry script nor a module beside one (the scripts run
as Python runs them), and the benchmark and the docs tooling import no test."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "neurosmc"
SCRIPT_MODULES = {p.stem for p in (ROOT / "experiments").glob("*.py")}  # imported by bare name beside them
# lowest first: each may import only those before it (and itself)
LAYERS = ["paper", "files", "progress", "codegen", "robot", "trajectories", "control", "networks", "learning",
          "simulation", "metrics", "loggers", "plots", "resume", "experiment", "grid", "config_schema", "run"]
HYDRA_DOORS = ("run/config.py", "run/config_keys.py")  # the library's only modules that import Hydra


def _imports(root: Path = PACKAGE) -> list[tuple[str, str, str, int]]:
    """(importing module's package, imported name, file, line) for every import under ``root``."""
    found = []
    for path in sorted(root.rglob("*.py")):
        relative = path.relative_to(root)
        package = relative.parts[0].removesuffix(".py") if relative.parts != ("__init__.py",) else "__init__"
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            else:
                continue
            found += [(package, name, str(relative), node.lineno) for name in names]
    return found


def test_every_package_is_placed_in_the_layers():
    packages = {p.name.removesuffix(".py") for p in PACKAGE.iterdir()
                if (p.suffix == ".py" and p.name != "__init__.py") or (p / "__init__.py").exists()}
    assert packages == set(LAYERS), f"place these in LAYERS: {packages - set(LAYERS)}; gone: {set(LAYERS) - packages}"


@pytest.mark.parametrize("package", LAYERS)
def test_a_package_imports_only_the_layers_below_it(package):
    below = set(LAYERS[: LAYERS.index(package)])
    upward = [f"{where}:{line} imports {name}" for importer, name, where, line in _imports()
              if importer == package and name.startswith("neurosmc.")
              and name.split(".")[1] not in below | {package}]
    assert not upward, f"{package} imports from a layer above it: {upward}"


def test_the_library_imports_neither_the_entry_scripts_nor_hydra_but_at_its_door():
    outside = [f"{where}:{line} imports {name}" for _, name, where, line in _imports()
               if name.split(".")[0] in ("experiments", "benchmarks")
               or (name.split(".")[0] == "hydra" and where not in HYDRA_DOORS)]
    assert not outside, outside


@pytest.mark.parametrize("folder", ["tests", "benchmarks", "docs_tools"])
def test_nothing_outside_the_scripts_imports_them(folder):
    scripts = [f"{folder}/{where}:{line} imports {name}" for _, name, where, line in _imports(ROOT / folder)
               if name.split(".")[0] in {"experiments", *SCRIPT_MODULES}
               or (folder != "tests" and name.split(".")[0] == "tests")]
    assert not scripts, scripts

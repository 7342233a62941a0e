"""The torch internals the fast path uses: reached in one module, present in the supported floor."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import torch

from neurosmc.codegen import torch_api

ROOT = Path(__file__).resolve().parent.parent


def _resolve(dotted: str):
    """The object a dotted path names, importing modules on the way."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            value = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for attribute in parts[cut:]:
            value = getattr(value, attribute)
        return value
    raise ImportError(dotted)


def test_the_floor_of_the_torch_range_is_the_release_ci_pins_and_the_apis_were_checked_on():
    floor = re.search(r'"torch>=([0-9.]+)', (ROOT / "pyproject.toml").read_text()).group(1)
    pin = re.search(r"^torch==([0-9.]+)", (ROOT / "constraints.txt").read_text(), re.M).group(1)
    assert floor == torch_api.TESTED
    assert pin.startswith(floor + ".") or pin == floor  # CI runs the floor itself
    assert torch.__version__.startswith(pin)


def test_every_internal_api_is_there():
    for name in torch_api.APIS:
        assert _resolve(name) is not None, name
    assert torch_api.missing() is None


def test_private_torch_apis_are_reached_in_one_module():
    """No other module of the library or the scripts touches torch._inductor, torch._dynamo or make_fx."""
    pattern = re.compile(r"torch\._(inductor|dynamo|C\._dynamo)|torch\.fx\.experimental")
    offenders = []
    for path in [*(ROOT / "neurosmc").rglob("*.py"), *(ROOT / "experiments").rglob("*.py")]:
        if path.name == "torch_api.py":
            continue
        text = path.read_text()
        if pattern.search(text):
            offenders.append(str(path.relative_to(ROOT)))
    assert offenders == []


def test_a_missing_api_is_reported_and_auto_falls_back(monkeypatch, paper_arm):
    import warnings

    from conftest import PAPER_Q0

    from neurosmc.control import SlidingModeController
    from neurosmc.experiment import build_reference
    from neurosmc.simulation import FastPathFallback, Plant, SimulationSettings, simulate
    from neurosmc.trajectories import SlantedCircle

    monkeypatch.setattr(torch_api, "missing", lambda: "torch 9.9 has no CppPythonBindingsCodeCache.load_pybinding "
                                                      "(the fused kernel was tested with torch 2.13)")
    settings = SimulationSettings(duration=0.005)
    reference = build_reference(paper_arm, SlantedCircle(), settings, torch.tensor(PAPER_Q0))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = simulate(Plant(paper_arm), reference, SlidingModeController(), settings, torch.tensor(PAPER_Q0))
    assert result.path == "eager" and "load_pybinding" in result.fallback
    assert any(issubclass(w.category, FastPathFallback) and "tested with torch" in str(w.message) for w in caught)

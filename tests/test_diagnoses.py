"""Diagnoses that name the cause: an `if` on a tensor's value is named as such with the line of
the user's code; a non-finite network output at the probe stops the run as that, on every path
(never read as a reason to run eagerly)."""

from __future__ import annotations

import inspect
import warnings

import pytest
import torch
from conftest import PAPER_Q0, backend
from torch import nn

from neurosmc.control import NeuroSlidingModeController
from neurosmc.experiment import build_reference, make_network
from neurosmc.learning import MomentumFeedbackLearning
from neurosmc.networks import RBFLikeNetwork
from neurosmc.robot import JointFriction
from neurosmc.simulation import FastPathError, FastPathFallback, Plant, SimulationSettings, simulate
from neurosmc.trajectories import SlantedCircle

SEEDS = [0, 1, 2]


class Branches(nn.Module):
    """A single-seed network with a Python `if` on a value: its copies run under vmap, on every path."""

    def __init__(self, n_inputs, n_outputs):
        super().__init__()
        self.linear = nn.Linear(n_inputs, n_outputs)

    def forward(self, u):
        if u.sum() > 0:
            return self.linear(u)
        return -self.linear(u)


class BatchedBranches(NeuroSlidingModeController):
    """A controller (a batched component) with an `if` on a value over the whole batch: the eager
    loop runs it."""

    def __call__(self, e, ed, q_n=None):
        out = super().__call__(e, ed, q_n)
        if out.tau.abs().max() > 1e9:
            return super().__call__(e * 0, ed * 0, q_n)
        return out


class NaNs(nn.Module):
    def __init__(self, n_inputs, n_outputs):
        super().__init__()
        self.linear = nn.Linear(n_inputs, n_outputs)

    def forward(self, u):
        return self.linear(u) + torch.log(-torch.ones(()))


def _line(cls, text: str, method: str = "forward") -> str:
    """``test_diagnoses.py:<line> in forward (`<text>`)``: where ``text`` is in ``cls.<method>``."""
    lines, first = inspect.getsourcelines(getattr(cls, method))
    number = first + next(i for i, line in enumerate(lines) if text in line)
    return f"test_diagnoses.py:{number} in {method} (`{text}`)"


@pytest.fixture(scope="module")
def reference(paper_arm):
    return build_reference(paper_arm, SlantedCircle(), SimulationSettings(duration=0.01), torch.tensor(PAPER_Q0))


def _run(paper_arm, reference, factory, fast, controller=None):
    controller = controller or NeuroSlidingModeController()
    network = make_network(factory, controller, SEEDS, paper_arm, reference)
    return simulate(Plant(paper_arm, JointFriction()), reference, controller,
                    SimulationSettings(duration=0.01, backend=backend(fast)), torch.tensor(PAPER_Q0), batch=len(SEEDS),
                    network=network, learning=MomentumFeedbackLearning())


@pytest.mark.parametrize("fast", ["auto", False])
def test_an_if_on_a_value_is_named_with_the_users_line(paper_arm, reference, fast):
    with warnings.catch_warnings():
        warnings.simplefilter("error", FastPathFallback)  # refused, not run around
        with pytest.raises(ValueError) as refusal:
            _run(paper_arm, reference, Branches, fast)
    message = str(refusal.value)
    assert f"branches on a tensor's value at {_line(Branches, 'if u.sum() > 0:')}" in message, message
    assert "torch.where" in message and "inputs" not in message and "\n" not in message


def test_an_if_on_a_value_of_a_batched_component_runs_eagerly_with_its_line(paper_arm, reference):
    site = _line(BatchedBranches, "if out.tau.abs().max() > 1e9:", "__call__")
    with pytest.warns(FastPathFallback) as notice:
        result = _run(paper_arm, reference, RBFLikeNetwork, "auto", BatchedBranches())
    message = str(notice[0].message)
    assert result.path == "eager" and f"branches on a tensor's value at {site}" in message, message
    assert "one graph per sample" in message
    with pytest.raises(FastPathError) as refusal:
        _run(paper_arm, reference, RBFLikeNetwork, True, BatchedBranches())
    assert f"branches on a tensor's value at {site}" in str(refusal.value)


@pytest.mark.parametrize("fast", ["auto", False])
def test_a_non_finite_output_at_the_probe_stops_the_run_on_every_path(paper_arm, reference, fast):
    with warnings.catch_warnings():
        warnings.simplefilter("error", FastPathFallback)  # never read as a reason to run eagerly
        with pytest.raises(ValueError, match=r"NaNs gives a non-finite output \(nan\) on every seed at the first "
                                             r"sample, its inputs and weights finite") as refusal:
            _run(paper_arm, reference, NaNs, fast)
    assert "mixes seeds" not in str(refusal.value)


class Scaled(nn.Module):
    """One seed's linear network times a fixed per-seed scale (a buffer)."""

    def __init__(self, n_inputs, n_outputs, scale: float):
        super().__init__()
        self.weight = nn.Parameter(torch.zeros(n_outputs, n_inputs, dtype=torch.float64))
        self.register_buffer("scale", torch.tensor(scale, dtype=torch.float64))

    def forward(self, u):
        return self.weight @ u * self.scale


def nan_on_the_second_seed():
    """A factory whose second seed's module is NaN (its scale): not a bug of the network's for every
    seed, but a seed that diverges at its first sample."""
    made = []

    def factory(n_inputs, n_outputs):
        made.append(None)
        return Scaled(n_inputs, n_outputs, float("nan") if len(made) == 2 else 1.0)

    return factory


def test_a_network_that_fails_on_one_seed_runs_and_loses_that_seed_on_both_paths(paper_arm, reference):
    runs = {}
    with warnings.catch_warnings():
        warnings.simplefilter("error", FastPathFallback)
        for fast in ("auto", False):
            runs[fast] = _run(paper_arm, reference, nan_on_the_second_seed(), fast)
    assert runs["auto"].path == "fused" and runs[False].path == "eager"
    for result in runs.values():
        assert result.diverged.tolist() == [False, True, False] and int(result.diverged_at[1]) == 0
    torch.testing.assert_close(runs["auto"].q, runs[False].q, rtol=0, atol=1e-12)

"""A grid of gains and learning numbers inside one batch: each cell's metrics equal a separate run
of that cell, on the fused kernel and the eager loop; the grid's keys and values checked."""

from __future__ import annotations

import pytest
import torch
from conftest import PAPER_Q0, backend

from neurosmc.control import NeuroSlidingModeController
from neurosmc.experiment import build_plant, build_reference, run_configuration
from neurosmc.grid import Grid, run_grid
from neurosmc.learning import MomentumFeedbackLearning
from neurosmc.networks import RBFLikeNetwork
from neurosmc.robot import JointFriction
from neurosmc.simulation import SimulationSettings
from neurosmc.trajectories import SlantedCircle

SEEDS = [0, 1, 2]
METRICS = ("rms_joint_error", "rms_cartesian_error", "max_abs_torque", "chattering", "max_cartesian_error",
           "lyapunov_max", "stability_margin", "uncovered_max", "sliding_condition_fraction")


def _settings(fast) -> SimulationSettings:
    return SimulationSettings(dt=1e-3, duration=0.08, backend=backend(fast))


@pytest.fixture(scope="module")
def reference(paper_arm):
    return build_reference(paper_arm, SlantedCircle(), _settings(False), torch.tensor(PAPER_Q0))


def _plant_for(paper_arm):
    def plant_for(seeds):  # per-seed model error: each cell must see seed b's own plant
        return build_plant(paper_arm, JointFriction(1.0, 1.0), seeds, friction_scale_std=0.3, payload_mass_max=2.0)
    return plant_for


def _per_seed(stat):
    return torch.tensor(stat["per_seed"], dtype=torch.float64)


@pytest.mark.parametrize("fast", [True, False], ids=["fused", "eager"])
def test_each_cell_of_a_grid_is_the_run_of_that_cell(paper_arm, reference, fast):
    """Ks x momentum x a per-joint Kc, as one batch of 4 x 3 seeds: every cell's per-seed metrics are
    those of a separate run of its numbers on the same seeds (to round-off: the numbers are run-time
    data in both)."""
    grid = Grid.of({"controller.Ks": [20.0, 100.0], "learning.momentum": [0.0, 0.9],
                    "controller.Kc": [[1.0, 2.0, 1.5]]})
    assert len(grid) == 4 and grid.cell_of_seeds(len(SEEDS)) == [0] * 3 + [1] * 3 + [2] * 3 + [3] * 3
    args = grid.arguments("controller", len(SEEDS), 3)
    assert args["Ks"].shape == (12, 1) and args["Kc"].shape == (12, 3)
    controller = NeuroSlidingModeController(**args)
    learning = MomentumFeedbackLearning(**grid.arguments("learning", len(SEEDS), 3))
    settings = _settings(fast)
    out = run_grid(_plant_for(paper_arm), reference, controller, settings, torch.tensor(PAPER_Q0), SEEDS, grid,
                   network_factory=RBFLikeNetwork, learning=learning)
    assert out.result.path == ("fused" if fast else "eager")
    means = []
    for c, doc in enumerate(out.cells):
        values = grid.label(c)
        alone = run_configuration(_plant_for(paper_arm)(SEEDS), reference, NeuroSlidingModeController(
            Ks=values["controller.Ks"], Kc=values["controller.Kc"]), settings, torch.tensor(PAPER_Q0), SEEDS,
            network_factory=RBFLikeNetwork, learning=MomentumFeedbackLearning(momentum=values["learning.momentum"]))
        assert alone.result.path == out.result.path and doc["num_seeds"] == len(SEEDS)
        for key in METRICS:
            torch.testing.assert_close(_per_seed(doc[key]), _per_seed(alone.metrics[key]), rtol=1e-10, atol=1e-14,
                                       msg=f"cell {c} ({values}), {key}")
        means.append(doc["rms_joint_error"]["mean"])
    assert len({str(m) for m in means}) == 4  # the cells differ: the numbers reached the seeds


@pytest.mark.parametrize("fast", [True, False], ids=["fused", "eager"])
def test_each_cell_of_a_grid_of_plant_perturbations_is_the_run_of_that_cell(paper_arm, reference, fast):
    """The plant's amounts per seed (mass scale x sensor noise x a payload, 4 cells x 3 seeds): each
    cell's per-seed metrics are those of a separate run with the cell's amounts as plain numbers,
    every seed drawing what it draws alone (the draws do not depend on the amounts)."""
    grid = Grid.of({"perturbation.mass_scale_std": [0.0, 0.2], "perturbation.sensor_noise_q": [1e-4, 1e-3],
                    "perturbation.payload_mass_max": [1.0]})  # every cell noisy and loaded: one kernel for all
    amounts = grid.arguments("perturbation", len(SEEDS), 3)
    assert set(amounts) == {"mass_scale_std", "sensor_noise_q", "payload_mass_max"}
    assert amounts["mass_scale_std"].shape == (12,)

    def plant_for(seeds, **per_seed):
        return build_plant(paper_arm, JointFriction(1.0, 1.0), seeds, friction_scale_std=0.3, **per_seed)

    settings = _settings(fast)
    out = run_grid(lambda seeds: plant_for(seeds, **amounts), reference, NeuroSlidingModeController(), settings,
                   torch.tensor(PAPER_Q0), SEEDS, grid, network_factory=RBFLikeNetwork,
                   learning=MomentumFeedbackLearning())
    assert out.result.path == ("fused" if fast else "eager")
    means = []
    for c, doc in enumerate(out.cells):
        values = {k.partition(".")[2]: v for k, v in grid.label(c).items()}
        alone = run_configuration(plant_for(SEEDS, **values), reference, NeuroSlidingModeController(), settings,
                                  torch.tensor(PAPER_Q0), SEEDS, network_factory=RBFLikeNetwork,
                                  learning=MomentumFeedbackLearning())
        assert alone.result.path == out.result.path
        for key in METRICS:
            torch.testing.assert_close(_per_seed(doc[key]), _per_seed(alone.metrics[key]), rtol=1e-10, atol=1e-14,
                                       msg=f"cell {c} ({values}), {key}")
        means.append(doc["rms_joint_error"]["mean"])
    assert len({str(m) for m in means}) == 4  # the cells differ: the amounts reached the plant


def test_a_grid_of_plant_amounts_refuses_what_is_not_per_seed_and_bad_amounts(paper_arm):
    with pytest.raises(ValueError, match="the payload step's time is one sample for the whole batch"):
        Grid.of({"perturbation.payload_step_time": [2.0, 5.0]})
    with pytest.raises(ValueError, match="'perturbation.mass_scale_std': a perturbation's amount is non-negative, "
                                         "got -0.1"):
        Grid.of({"perturbation.mass_scale_std": [-0.1, 0.1]})
    with pytest.raises(ValueError, match=r"perturbation.mass_scale_std must be a non-negative number \(or one per "
                                         r"seed of the 2\), got per seed, shape \(3,\)"):
        build_plant(paper_arm, None, [0, 1], mass_scale_std=torch.tensor([0.1, 0.2, 0.3]))
    with pytest.raises(ValueError, match="perturbation.sensor_noise_qd must be a non-negative number"):
        build_plant(paper_arm, None, [0, 1], sensor_noise_qd=torch.tensor([0.1, -1.0]))


def test_a_grid_takes_only_numbers_a_component_holds_per_seed():
    with pytest.raises(ValueError, match="sweep anything else"):
        Grid.of({"network.hidden": [[8], [16]]})
    with pytest.raises(ValueError, match="every value must be a finite number, got"):
        Grid.of({"perturbation.mass_scale_std": [[0.1, 0.2]]})  # one amount a seed, not one per joint
    with pytest.raises(ValueError, match="needs a non-empty list"):
        Grid.of({"controller.Ks": []})
    with pytest.raises(ValueError, match="every value must be a finite number"):
        Grid.of({"learning.momentum": ["high"]})
    with pytest.raises(ValueError, match=r"every value must be a finite number \(or one per joint\)"):
        Grid.of({"controller.Ks": [float("nan")]})
    with pytest.raises(ValueError, match="the grid is empty"):
        Grid.of({})
    with pytest.raises(ValueError, match="2 values in one cell, the arm has 3 joints"):
        Grid.of({"controller.Ks": [[1.0, 2.0]]}).arguments("controller", 2, 3)
    grid = Grid.of({"learning.learning_rate": [0.001, 0.002], "controller.lam": [5.0, 10.0, 20.0]})
    assert len(grid) == 6 and grid.label(1) == {"learning.learning_rate": 0.001, "controller.lam": 10.0}
    rates = grid.arguments("learning", 2, 3)["learning_rate"]
    assert rates.shape == (12,) and rates[:6].eq(0.001).all() and rates[6:].eq(0.002).all()


@pytest.mark.parametrize("cells, count", [(10, 3), (7, 7), (5, 1), (1000, 8)])
def test_the_shards_of_a_grid_are_contiguous_even_blocks_that_cover_it_once(cells, count):
    grid = Grid.of({"controller.Ks": list(range(cells))})
    shards = [grid.shard(i, count) for i in range(count)]
    assert [cell for shard in shards for cell in shard.cells] == list(grid.cells)  # each once, in order
    assert [s.first for s in shards] == [sum(len(t) for t in shards[:i]) for i in range(count)]
    assert max(len(s) for s in shards) - min(len(s) for s in shards) <= 1
    assert shards[-1].cell_of_seeds(2)[-1] == cells - 1  # numbered as in the whole grid
    assert [s.shard_of for s in shards] == [(i, count) for i in range(count)]


def test_a_shard_outside_the_grid_is_refused_in_words():
    grid = Grid.of({"controller.Ks": [1.0, 2.0, 3.0]})
    with pytest.raises(ValueError, match=r"grid_shards=4: the grid's 3 cells are cut into 1 to 3 shards"):
        grid.shard(0, 4)
    with pytest.raises(ValueError, match=r"grid_shard=3: the shard this job runs, 0 to 2 .*range\(3\)"):
        grid.shard(3, 3)
    with pytest.raises(ValueError, match="a shard already"):
        grid.shard(0, 2).shard(0, 1)


def test_per_seed_gains_are_checked_like_shared_ones():
    with pytest.raises(ValueError, match="gain Ks must be finite and non-negative"):
        NeuroSlidingModeController(Ks=torch.tensor([[10.0], [-1.0]]))
    with pytest.raises(ValueError, match="lambda must be positive"):
        NeuroSlidingModeController(lam=torch.tensor([[10.0], [0.0]]))
    with pytest.raises(ValueError, match=r"momentum must be in \[0, 1\)"):
        MomentumFeedbackLearning(momentum=torch.tensor([0.5, 1.0]))
    law = NeuroSlidingModeController(Ks=torch.tensor([[10.0], [20.0]]))
    assert "Ks=per seed (2)" in repr(law)
    assert law.switching_bound(3, torch.float64, "cpu").tolist() == [10.0, 20.0]

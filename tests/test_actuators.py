"""The actuator between the controller and the arm (delay, rate limit, saturation, motor lag): an SMC
run on the eager loop against a NumPy loop on Pinocchio's dynamics whose drive is written here from
the stages' definitions (neurosmc.simulation.actuators), a per-seed delay against one-seed runs, the
refusals of bad amounts, and the fused kernel's one-line refusal."""

from __future__ import annotations

import re

import numpy as np
import pytest
import torch
from conftest import PAPER_Q0, assert_round_off
from numpy_loop import closed_loop, moving_starts

from neurosmc.control import NeuroSlidingModeController, SlidingModeController
from neurosmc.experiment import build_reference
from neurosmc.learning import MomentumFeedbackLearning
from neurosmc.metrics import TrackingMetrics
from neurosmc.networks import RBFLikeNetwork
from neurosmc.networks.stacked import stacked
from neurosmc.robot import JointFriction, asset_path
from neurosmc.run import from_overrides, run
from neurosmc.simulation import Plant, SimulationSettings, TrajectoryRecorder, simulate
from neurosmc.simulation.actuators import Actuator
from neurosmc.trajectories import SlantedCircle

SAMPLES, DT, SEEDS = 80, 1e-3, 3
LAM, KC, KS, PHI = 10.0, 1.0, 100.0, 0.5  # a wide boundary layer: round-off is not amplified by a chattering loop
EFFORT = np.array([40.0, 40.0, 40.0])  # N·m: this SMC's torque peaks at 66, 56, 84 N·m
RATE = np.array([2e3, 1e4, 2e4])  # N·m/s: at most 2, 10, 20 N·m a sample (it moves up to 4, 17, 50)
LAG = np.array([0.004, 0.003, 0.002])  # s


@pytest.fixture(scope="module")
def reference(paper_arm):
    return build_reference(paper_arm, SlantedCircle(), SimulationSettings(duration=SAMPLES * DT),
                           torch.tensor(PAPER_Q0))


class _Drive:
    """Stages 1-3 for one seed in NumPy: the torque commanded ``delay`` samples ago (0 before any),
    moved at most ``rate``·dt from the last one out, clipped to ±``effort``."""

    def __init__(self, delay=0, rate=None, effort=None):
        self.line = [np.zeros(3)] * delay
        self.rate, self.effort, self.last = rate, effort, np.zeros(3)
        self.cut = []  # per sample, where the saturation cut the torque

    def __call__(self, tau):
        line = [tau, *self.line]
        out, self.line = line[-1], line[:-1]
        if self.rate is not None:
            out = self.last + np.clip(out - self.last, -self.rate * DT, self.rate * DT)
        self.cut.append(np.zeros(3) if self.effort is None else (np.abs(out) > self.effort).astype(float))
        if self.effort is not None:
            out = np.clip(out, -self.effort, self.effort)
        self.last = out
        return out


def _smc_through_drive(k, e, ed, q_d, qd_d, qdd_d, drive):
    """Eq. (17) with tanh switching, then the drive (the law's state)."""
    s = ed + LAM * e
    return drive(KC * s + KS * np.tanh(s / PHI)), drive


def _eager(paper_arm, reference, actuator, q0=None, qd0=None, batch=SEEDS, metrics=None):
    q0, qd0 = moving_starts(batch) if q0 is None else (q0, qd0)
    recorder = TrajectoryRecorder(tuple(range(batch)), every=1)
    settings = SimulationSettings(dt=DT, duration=SAMPLES * DT, substeps=2, backend="eager")
    result = simulate(Plant(paper_arm, JointFriction(1.0, 1.0), actuator=actuator), reference,
                      SlidingModeController(switching="tanh", boundary_layer=PHI), settings, q0, qd0, batch=batch,
                      observers=[recorder, *([] if metrics is None else [metrics])])
    return result, recorder.data


def _numpy(reference, drive, lag=None):
    q_d, qd_d, qdd_d = (x[:SAMPLES].numpy() for x in (reference.q, reference.qd, reference.qdd))
    q0, qd0 = moving_starts(SEEDS)
    return [closed_loop(asset_path("three_link_rods.urdf"), q0[b].numpy(), q_d, qd_d, qdd_d, _smc_through_drive,
                        drive(), qd0=qd0[b].numpy(), lag=lag) for b in range(SEEDS)]


@pytest.mark.parametrize(("stages", "drive"), [
    ({"effort": EFFORT}, lambda: _Drive(effort=EFFORT)),
    ({"delay": 2}, lambda: _Drive(delay=2)),
    ({"rate_limit": RATE, "effort": EFFORT, "delay": 1}, lambda: _Drive(delay=1, rate=RATE, effort=EFFORT)),
])
def test_delay_rate_limit_and_saturation_match_a_numpy_loop(paper_arm, reference, stages, drive):
    """The final state, the applied torque at every sample and the actuator's metrics (computed here
    from the NumPy drive's torques) against the loop written in the test."""
    metrics = TrackingMetrics(stability=False, actuation=True)
    result, data = _eager(paper_arm, reference, Actuator(3, DT, **{k: torch.as_tensor(v) if isinstance(v, np.ndarray)
                                                                    else v for k, v in stages.items()}),
                          metrics=metrics)
    runs = _numpy(reference, drive)
    assert result.path == "eager" and result.plant_path == "kernel"
    assert_round_off(result.q, torch.tensor(np.stack([r[2] for r in runs])), 1e-9, "final q")
    assert_round_off(result.qd, torch.tensor(np.stack([r[3] for r in runs])), 1e-9, "final q-dot")
    applied = np.stack([r[1] for r in runs], 1)  # what the NumPy drive applied, (T, B, n)
    assert_round_off(data["applied"], torch.tensor(applied), 1e-9, "applied")
    steps = np.abs(np.diff(applied, axis=0))
    per_seed = metrics.per_seed()
    expected = {"max_abs_applied_torque": np.abs(applied).max(0), "applied_chattering": steps.mean(0),
                "max_applied_torque_rate": steps.max(0) / DT,
                "saturated_fraction": np.stack([np.mean(r[4].cut, 0) for r in runs])}
    for name, value in expected.items():
        assert_round_off(per_seed[name], torch.tensor(value), 1e-9, name)
    if "effort" in stages:
        assert np.isclose(np.abs(applied), EFFORT).any((0, 1)).all(), "every joint saturates at some sample"
    if "rate_limit" in stages:
        assert (steps <= RATE * DT + 1e-9).all() and np.isclose(steps, RATE * DT).any((0, 1)).all(), "it binds"
    if "delay" in stages:
        assert (applied[:stages["delay"]] == 0).all()  # nothing commanded before the run


def test_a_motor_lag_is_integrated_with_the_arm_as_in_a_numpy_loop(paper_arm, reference):
    actuator = Actuator(3, DT, effort=torch.as_tensor(EFFORT), time_constant=torch.as_tensor(LAG))
    result, _ = _eager(paper_arm, reference, actuator)
    runs = _numpy(reference, lambda: _Drive(effort=EFFORT), lag=LAG)
    assert_round_off(result.q, torch.tensor(np.stack([r[2] for r in runs])), 1e-9, "final q")
    lagged = torch.tensor(np.stack([r[5] for r in runs]))
    assert float(lagged.abs().max()) > 1.0  # the motors moved
    assert_round_off(result.state["motor.torque"], lagged, 1e-9, "applied torque")
    op_by_op = simulate(Plant(paper_arm, JointFriction(1.0, 1.0), actuator=actuator), reference,
                        SlidingModeController(switching="tanh", boundary_layer=PHI),
                        SimulationSettings(dt=DT, duration=SAMPLES * DT, substeps=2, backend="eager",
                                           plant_kernel=False), *moving_starts(SEEDS), batch=SEEDS)
    assert (result.plant_path, op_by_op.plant_path) == ("kernel", "eager")
    assert_round_off(result.state["motor.torque"], op_by_op.state["motor.torque"], 1e-12, "applied torque")


def test_a_delay_per_seed_is_each_seeds_run_with_its_delay(paper_arm, reference):
    delays = [0, 1, 3]
    q0, qd0 = moving_starts(SEEDS)
    batch, _ = _eager(paper_arm, reference, Actuator(3, DT, effort=torch.as_tensor(EFFORT), delay=torch.tensor(delays)))
    for b, delay in enumerate(delays):
        alone, _ = _eager(paper_arm, reference, Actuator(3, DT, effort=torch.as_tensor(EFFORT), delay=delay),
                          q0[b:b + 1], qd0[b:b + 1], batch=1)
        assert torch.equal(batch.q[b:b + 1], alone.q)


@pytest.mark.parametrize(("amounts", "said"), [
    ({"effort": -1.0}, "actuator.effort must be a positive number per joint"),
    ({"effort": [10.0, 20.0]}, "actuator.effort has 2 entries, the arm has 3 joints"),
    ({"rate_limit": 0.0}, "actuator.rate_limit must be a positive number per joint"),
    ({"time_constant": -0.01}, "actuator.time_constant must be a non-negative number per joint"),
    ({"time_constant": [0.01, 0.0, 0.01]}, "positive on every joint or zero on every joint"),
    ({"delay": 1.5}, "actuator.delay must be a whole number of control samples"),
    ({"delay": -1}, "actuator.delay must be a non-negative whole number of samples"),
])
def test_bad_amounts_are_one_line_errors_naming_the_key(amounts, said):
    with pytest.raises(ValueError, match=said) as caught:
        Actuator(3, DT, **amounts)
    assert "\n" not in str(caught.value)


def test_the_ideal_actuator_is_no_actuator_and_adds_no_metric(paper_arm):
    plant = Plant(paper_arm, actuator=Actuator(3, DT))
    assert plant.actuator is None  # every stage off: the run as before
    metrics = TrackingMetrics().for_plant(plant)  # the loop's accumulators as before: no actuator's
    assert metrics.actuation is None and not any(k.startswith("actuation") for k in metrics.initial_state(2, 3))
    with_one = TrackingMetrics().for_plant(Plant(paper_arm, actuator=Actuator(3, DT, delay=1)))
    assert {"saturated_fraction", "applied_chattering"} <= set(with_one.names(3))


def _both_paths(paper_arm, reference, actuator, controller):
    runs = {}
    for backend in ("fused", "eager"):
        recorder, metrics = TrajectoryRecorder(tuple(range(SEEDS)), every=1), TrackingMetrics(actuation=True)
        settings = SimulationSettings(dt=DT, duration=SAMPLES * DT, substeps=2, backend=backend)
        result = simulate(Plant(paper_arm, JointFriction(1.0, 1.0), actuator=actuator), reference, controller,
                          settings, *moving_starts(SEEDS), batch=SEEDS, observers=[recorder, metrics])
        runs[backend] = result, {**recorder.data, **{f"metric.{k}": v for k, v in metrics.per_seed().items()}}
    return runs


def test_every_stage_runs_fused_equal_to_eager_with_amounts_per_seed(paper_arm, reference):
    """Saturation and rate limits per seed and joint, a delay per seed and a motor lag: the fused
    kernel against the eager loop, the state, the applied torque and the actuator's state."""
    effort = torch.tensor(EFFORT) * torch.tensor([[1.0], [0.8], [1.2]])
    actuator = Actuator(3, DT, effort=effort, rate_limit=torch.tensor(RATE).expand(SEEDS, 3),
                        time_constant=torch.tensor(LAG), delay=torch.tensor([0, 2, 1]))
    runs = _both_paths(paper_arm, reference, actuator, SlidingModeController(switching="tanh", boundary_layer=PHI))
    (fused, fused_data), (eager, eager_data) = runs["fused"], runs["eager"]
    assert fused.path == "fused" and eager.path == "eager"
    assert_round_off(fused.q, eager.q, 1e-11, "q")
    assert_round_off(fused_data["applied"], eager_data["applied"], 1e-11, "applied")
    assert_round_off(fused_data["tau"], eager_data["tau"], 1e-11, "tau")
    for key in ("actuator.queue", "actuator.last", "motor.torque"):
        assert_round_off(fused.state[key], eager.state[key], 1e-11, key)
    metrics = [key for key in eager_data if key.startswith("metric.")]
    assert {"metric.saturated_fraction", "metric.max_applied_torque_rate", "metric.stability_margin"} <= set(metrics)
    for key in metrics:  # the actuator's metrics and the stability monitors under the applied torque too
        assert_round_off(fused_data[key], eager_data[key], 1e-11, key)
    assert (fused_data["applied"].abs() <= effort + 1e-12).all()
    assert not torch.equal(fused_data["applied"], fused_data["tau"])


def _neuro_smc_learning_from(torque, effort, hidden_weight, hidden_offset, rate=0.002, momentum=0.9):
    """Eq. (20) with tanh switching, the RBF-like network of eqs. (6)-(7) and the momentum rule of
    eqs. (25)-(26) in NumPy, the torque clipped to ±effort; the rule driven by Kc v (``commanded``)
    or by Kc (v + clip(τ) − τ), the part of v the limit lets through (``applied``)."""

    def law(k, e, ed, q_d, qd_d, qdd_d, state):
        w, b, dw_last, db_last = state
        psi = np.tanh(0.5 * (hidden_weight @ np.concatenate([q_d, qd_d, qdd_d]) + hidden_offset))
        s = ed + LAM * e
        v = KC * s + KS * np.tanh(s / PHI)
        tau = v + KC * LAM * (psi @ w + b)
        applied = np.clip(tau, -effort, effort)
        signal = KC * (v if torque == "commanded" else v + applied - tau)
        dw, db = rate * np.outer(psi, signal), rate * signal
        return applied, (w + dw + momentum * dw_last, b + db + momentum * db_last, dw, db)

    return law


@pytest.mark.parametrize("torque", ["commanded", "applied"])
@pytest.mark.parametrize("fast", [True, False])
def test_the_network_learns_from_the_commanded_or_the_applied_torque_as_a_numpy_loop(paper_arm, reference, torque,
                                                                                      fast):
    """learning.torque: neuro-SMC through a torque limit per seed (each seed its own), its weights
    after the run against the loop written here; the two signals learn different weights."""
    effort = np.array([[30.0, 30.0, 40.0], [40.0, 25.0, 60.0], [50.0, 40.0, 30.0]])
    controller = NeuroSlidingModeController(lam=LAM, Kc=KC, Ks=KS, switching="tanh", boundary_layer=PHI)
    network = stacked(RBFLikeNetwork, list(range(SEEDS)), controller.input_size(3), 3)
    hidden = [(network.input_weight[b].numpy(), network.input_offset[b].numpy()) for b in range(SEEDS)]
    result = simulate(Plant(paper_arm, JointFriction(1.0, 1.0), actuator=Actuator(3, DT, effort=torch.tensor(effort))),
                      reference, controller, SimulationSettings(dt=DT, duration=SAMPLES * DT, substeps=2,
                                                                backend="fused" if fast else "eager"),
                      *moving_starts(SEEDS), batch=SEEDS, network=network,
                      learning=MomentumFeedbackLearning(0.002, 0.9, torque=torque))
    assert result.path == ("fused" if fast else "eager")
    q_d, qd_d, qdd_d = (x[:SAMPLES].numpy() for x in (reference.q, reference.qd, reference.qdd))
    q0, qd0 = moving_starts(SEEDS)
    zeros = (np.zeros((6, 3)), np.zeros(3), np.zeros((6, 3)), np.zeros(3))
    runs = [closed_loop(asset_path("three_link_rods.urdf"), q0[b].numpy(), q_d, qd_d, qdd_d,
                        _neuro_smc_learning_from(torque, effort[b], *hidden[b]), zeros, qd0=qd0[b].numpy())
            for b in range(SEEDS)]
    applied = np.stack([r[1] for r in runs], 1)
    assert np.isclose(np.abs(applied), effort).any((0, 2)).all(), "every seed's limit binds"
    assert_round_off(result.q, torch.tensor(np.stack([r[2] for r in runs])), 1e-9, "final q")
    weights = torch.tensor(np.stack([r[4][0] for r in runs]))
    assert_round_off(network.weight.detach(), weights, 1e-9, "learned weights")
    other = "applied" if torque == "commanded" else "commanded"
    elsewise = [closed_loop(asset_path("three_link_rods.urdf"), q0[0].numpy(), q_d, qd_d, qdd_d,
                            _neuro_smc_learning_from(other, effort[0], *hidden[0]), zeros, qd0=qd0[0].numpy())]
    assert float(np.abs(elsewise[0][4][0] - runs[0][4][0]).max()) > 1e-3 * float(np.abs(runs[0][4][0]).max())


def test_learning_from_the_applied_torque_needs_a_limit(paper_arm, reference):
    controller = NeuroSlidingModeController()
    with pytest.raises(ValueError, match="learning.torque=applied learns from the torque the actuator's limit"):
        simulate(Plant(paper_arm, actuator=Actuator(3, DT, delay=1)), reference, controller,
                 SimulationSettings(dt=DT, duration=10 * DT), torch.tensor(PAPER_Q0),
                 network=stacked(RBFLikeNetwork, [0], controller.input_size(3), 3),
                 learning=MomentumFeedbackLearning(torque="applied"))


def test_a_change_of_amounts_builds_no_kernel(paper_arm, reference):
    kernels = []
    for scale in (1.0, 0.5):
        actuator = Actuator(3, DT, effort=torch.tensor(EFFORT) * scale, rate_limit=torch.tensor(RATE) * scale,
                            time_constant=torch.tensor(LAG) * scale, delay=1)
        result = simulate(Plant(paper_arm, JointFriction(1.0, 1.0), actuator=actuator), reference,
                          SlidingModeController(), SimulationSettings(dt=DT, duration=10 * DT, backend="fused"),
                          torch.tensor(PAPER_Q0))
        kernels.append(result.kernel)
    assert kernels[1] == "cached"


def test_a_grid_of_saturation_and_delay_is_each_cells_run_in_one_batch():
    """grid={actuator.effort, actuator.delay} from the config (3 x 2 cells x 2 seeds, one fused batch):
    each cell's per-seed metrics are a separate run's with the cell's amounts."""
    base = ["sim.num_seeds=2", "sim.duration=0.3", "logger=none", "figures=false"]
    grid = run(from_overrides([*base, "grid={actuator.effort: [20, 40, 80], actuator.delay: [0, 2]}"]), progress=False)
    assert grid.execution["path"] == "fused" and len(grid.slices) == 6
    means = set()
    for cell in grid.slices:
        effort, delay = cell.values["actuator.effort"], cell.values["actuator.delay"]
        alone = run(from_overrides([*base, f"actuator.effort={effort}", f"actuator.delay={delay}"]), progress=False)
        for key in ("rms_joint_error", "max_abs_applied_torque", "saturated_fraction", "applied_chattering"):
            torch.testing.assert_close(torch.tensor(cell.metrics[key]["per_seed"]),
                                       torch.tensor(alone.slices[0].metrics[key]["per_seed"]), rtol=1e-10, atol=1e-14,
                                       msg=f"{cell.values}: {key}")
        means.add(str(cell.metrics["rms_joint_error"]["mean"]))
        assert max(cell.metrics["max_abs_applied_torque"]["mean"]) <= effort + 1e-9
    assert len(means) == 6  # every cell ran its own amounts


def test_the_urdfs_effort_limits_saturate_the_panda():
    spec = from_overrides(["robot=panda", "actuator.effort=urdf", "sim.num_seeds=1", "sim.duration=0.01"])
    assert spec.actuator_for(1).effort.reshape(-1).tolist() == [87.0] * 4 + [12.0] * 3  # the Panda URDF's own


def test_a_urdf_without_an_effort_limit_is_refused_in_a_line(tmp_path):
    urdf = tmp_path / "no_effort.urdf"
    urdf.write_text(re.sub(r' effort="[^"]*"', ' effort="0"', asset_path("three_link_rods.urdf").read_text(), count=1))
    with pytest.raises(ValueError, match="no_effort.urdf gives no effort limit for joint"):
        from_overrides([f"robot.model.path={urdf}", "actuator.effort=urdf", "sim.num_seeds=1", "sim.duration=0.01"])


@pytest.mark.parametrize(("experiment", "limits"), [("real_arm", [200.0, 150.0, 60.0]),
                                                     ("panda_real", [87.0] * 4 + [12.0] * 3)])
def test_the_real_arm_experiments_run_fused_with_every_part_of_the_plant(experiment, limits):
    spec = from_overrides([f"experiment={experiment}", "sim.num_seeds=2", "sim.duration=0.5", "logger=none",
                           "figures=false", "disturbance.step_time=0.2"])
    plant = spec.plant(spec.seeds)
    assert plant.actuator is not None and plant.motor is not None and plant.sensor is not None
    assert plant.disturbance is not None and plant.actuator.longest_delay == 1
    assert plant.actuator.effort.reshape(-1).tolist() == limits
    report = run(spec, progress=False)
    assert report.execution["path"] == "fused"
    applied = report.slices[0].metrics["max_abs_applied_torque"]["mean"]
    assert all(a <= limit + 1e-9 for a, limit in zip(applied, limits, strict=True))


def test_the_comparison_runs_with_the_applied_torque_as_the_learning_signal():
    """compare=true with learning.torque=applied from the config: the SMC half at a rate of 0, the learning
    half learning from what the limit lets through, one fused batch; the network then changes the run."""
    report = run(from_overrides(["compare=true", "actuator.effort=[100,100,40]", "learning.torque=applied",
                                 "sim.num_seeds=2", "sim.duration=0.5", "logger=none", "figures=false"]),
                 progress=False)
    assert report.execution["path"] == "fused" and [s.label for s in report.slices] == ["smc", "nsmc"]
    errors = [s.metrics["rms_cartesian_error"]["per_seed"] for s in report.slices]
    assert errors[0] != errors[1]
    assert report.slices[0].metrics["network"]["learned_parameters"] == 0  # the SMC half has no network
    assert report.slices[1].metrics["network"]["learned_parameters"] > 0

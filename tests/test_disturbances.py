"""External joint torques (a step, an impulse, a sinusoid): an SMC run against a NumPy loop on
Pinocchio's dynamics whose torque adds the disturbance written here from its definition
(neurosmc.simulation.disturbances), fused against eager with amplitudes per seed, a seed's random
phase against its one-seed run, and the refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from conftest import PAPER_Q0, assert_round_off
from numpy_loop import closed_loop, moving_starts

from neurosmc.control import SlidingModeController
from neurosmc.experiment import build_reference
from neurosmc.robot import JointFriction, asset_path
from neurosmc.run import from_overrides, run
from neurosmc.simulation import Plant, SimulationSettings, TrajectoryRecorder, simulate
from neurosmc.simulation.disturbances import Disturbance
from neurosmc.trajectories import SlantedCircle

SAMPLES, DT, SEEDS = 80, 1e-3, 3
LAM, KC, KS, PHI = 10.0, 1.0, 100.0, 0.5
STEP, IMPULSE, SINE = np.array([5.0, -8.0, 3.0]), np.array([0.02, 0.01, -0.03]), np.array([4.0, 2.0, 6.0])
AMOUNTS = {"step_amplitude": STEP, "step_time": 0.0204, "impulse": IMPULSE, "impulse_time": 0.05,
           "sine_amplitude": SINE, "sine_frequency": 7.0, "sine_random_phase": True}


@pytest.fixture(scope="module")
def reference(paper_arm):
    return build_reference(paper_arm, SlantedCircle(), SimulationSettings(duration=SAMPLES * DT),
                           torch.tensor(PAPER_Q0))


def _disturbance(seeds=range(SEEDS), **changes):
    amounts = {**AMOUNTS, **changes}
    return Disturbance(list(seeds), 3, DT, SAMPLES * DT,
                       **{k: torch.as_tensor(v) if isinstance(v, np.ndarray) else v for k, v in amounts.items()})


def _run(paper_arm, reference, disturbance, backend="eager", q0=None, qd0=None, batch=SEEDS):
    q0, qd0 = moving_starts(batch) if q0 is None else (q0, qd0)
    recorder = TrajectoryRecorder(tuple(range(batch)), every=1)
    settings = SimulationSettings(dt=DT, duration=SAMPLES * DT, substeps=2, backend=backend)
    result = simulate(Plant(paper_arm, JointFriction(1.0, 1.0), disturbance=disturbance), reference,
                      SlidingModeController(switching="tanh", boundary_layer=PHI), settings, q0, qd0, batch=batch,
                      observers=[recorder])
    return result, recorder.data


def test_a_step_an_impulse_and_a_sinusoid_match_a_numpy_loop(paper_arm, reference):
    disturbance = _disturbance()
    result, data = _run(paper_arm, reference, disturbance)
    q_d, qd_d, qdd_d = (x[:SAMPLES].numpy() for x in (reference.q, reference.qd, reference.qdd))
    q0, qd0 = moving_starts(SEEDS)
    phases = disturbance.phase.numpy()[:, 0]  # each seed's own draw

    def external(k, phase):  # the module's definition: the first sample at or after each time
        return (STEP * (k >= math.ceil(0.0204 / DT)) + IMPULSE / DT * (k == math.ceil(0.05 / DT))
                + SINE * np.sin(2 * math.pi * 7.0 * k * DT + phase))

    def law(phase):
        def smc_and_disturbance(k, e, ed, q_d, qd_d, qdd_d, state):
            s = ed + LAM * e
            return KC * s + KS * np.tanh(s / PHI) + external(k, phase), state
        return smc_and_disturbance

    runs = [closed_loop(asset_path("three_link_rods.urdf"), q0[b].numpy(), q_d, qd_d, qdd_d, law(phases[b]), None,
                        qd0=qd0[b].numpy()) for b in range(SEEDS)]
    assert_round_off(result.q, torch.tensor(np.stack([r[2] for r in runs])), 1e-9, "final q")
    expected = np.stack([[external(k, phases[b]) for b in range(SEEDS)] for k in range(SAMPLES)])
    assert_round_off(data["tau"] + data["external"], torch.tensor(np.stack([r[1] for r in runs], 1)), 1e-9, "tau")
    assert_round_off(data["external"], torch.tensor(expected), 1e-12, "external")
    assert len(set(np.round(phases, 6))) == SEEDS and ((0 <= phases) & (phases < 2 * math.pi)).all()


def test_every_term_runs_fused_equal_to_eager_with_amplitudes_per_seed(paper_arm, reference):
    scale = torch.tensor([[1.0], [0.5], [2.0]])
    disturbance = _disturbance(step_amplitude=torch.tensor(STEP) * scale, sine_amplitude=torch.tensor(SINE) * scale)
    (fused, fused_data), (eager, eager_data) = (_run(paper_arm, reference, disturbance, backend)
                                                for backend in ("fused", "eager"))
    assert fused.path == "fused" and eager.path == "eager"
    assert_round_off(fused.q, eager.q, 1e-11, "q")
    for key in ("tau", "external"):
        assert_round_off(fused_data[key], eager_data[key], 1e-11, key)


def test_seed_b_draws_the_phase_of_its_one_seed_run(paper_arm, reference):
    q0, qd0 = moving_starts(SEEDS)
    batch, _ = _run(paper_arm, reference, _disturbance())
    alone, _ = _run(paper_arm, reference, _disturbance(seeds=[2]), q0=q0[2:], qd0=qd0[2:], batch=1)
    assert torch.equal(batch.q[2:], alone.q)


def test_the_config_group_and_a_grid_of_amplitudes():
    base = ["sim.num_seeds=2", "sim.duration=0.3", "logger=none", "figures=false", "disturbance.step_time=0.1",
            "disturbance.sine_frequency=3", "disturbance.sine_random_phase=true"]
    swept = "grid={disturbance.step_amplitude: [0, 20], disturbance.sine_amplitude: [0, 5]}"
    grid = run(from_overrides([*base, swept]), progress=False)
    assert grid.execution["path"] == "fused" and len(grid.slices) == 4
    for cell in grid.slices:
        step, sine = cell.values["disturbance.step_amplitude"], cell.values["disturbance.sine_amplitude"]
        alone = run(from_overrides([*base, f"disturbance.step_amplitude={step}", f"disturbance.sine_amplitude={sine}"]),
                    progress=False)
        torch.testing.assert_close(torch.tensor(cell.metrics["rms_joint_error"]["per_seed"]),
                                   torch.tensor(alone.slices[0].metrics["rms_joint_error"]["per_seed"]),
                                   rtol=1e-10, atol=1e-14, msg=str(cell.values))


@pytest.mark.parametrize(("changes", "said"), [
    ({"step_time": 0.5}, "disturbance.step_time must be a time in the run, 0 <= t < 0.08 s"),
    ({"impulse_time": -0.01}, "disturbance.impulse_time must be a time in the run"),
    ({"sine_frequency": 0.0}, "disturbance.sine_frequency must be a positive number of Hz"),
    ({"step_amplitude": [1.0, 2.0]}, "disturbance.step_amplitude has shape (2,)"),
    ({"sine_amplitude": float("nan")}, "disturbance.sine_amplitude must be a finite number per joint"),
])
def test_bad_amounts_are_one_line_errors_naming_the_key(changes, said):
    with pytest.raises(ValueError, match=said.replace("(", r"\(").replace(")", r"\)")) as caught:
        _disturbance(**changes)
    assert "\n" not in str(caught.value)


NOISE = np.array([2.0, 3.0, 1.0])  # N·m, its stationary standard deviation per joint


def test_band_limited_noise_matches_a_numpy_loop_and_has_its_std_and_bandwidth(paper_arm, reference):
    disturbance = _disturbance(noise_std=torch.tensor(NOISE), noise_bandwidth=20.0)
    result, data = _run(paper_arm, reference, disturbance)
    white = disturbance.white.block(0, SAMPLES).numpy()  # (T, n, B): the stream's standard normals
    keep = math.exp(-2 * math.pi * 20.0 * DT)
    x, noise = np.zeros((SEEDS, 3)), []
    for k in range(SAMPLES):  # x_k = α x_k−1 + √(1 − α²) σ w_k, from x = 0
        x = keep * x + math.sqrt(1 - keep**2) * NOISE * white[k].T
        noise.append(x)
    others = data["external"].numpy() - np.stack(noise)  # the step, impulse and sinusoid as before
    q_d, qd_d, qdd_d = (x[:SAMPLES].numpy() for x in (reference.q, reference.qd, reference.qdd))
    q0, qd0 = moving_starts(SEEDS)

    def law(b):
        def smc_and_disturbance(k, e, ed, q_d, qd_d, qdd_d, state):
            s = ed + LAM * e
            return KC * s + KS * np.tanh(s / PHI) + others[k, b] + noise[k][b], state
        return smc_and_disturbance

    runs = [closed_loop(asset_path("three_link_rods.urdf"), q0[b].numpy(), q_d, qd_d, qdd_d, law(b), None,
                        qd0=qd0[b].numpy()) for b in range(SEEDS)]
    assert_round_off(result.q, torch.tensor(np.stack([r[2] for r in runs])), 1e-9, "final q")
    no_noise = _run(paper_arm, reference, _disturbance())[1]["external"].numpy()
    assert_round_off(torch.tensor(others), torch.tensor(no_noise), 1e-12, "the other terms")
    assert_round_off(result.state["disturbance.noise"], torch.tensor(noise[-1]), 1e-12, "x")
    # the process alone over 20 000 samples of 64 seeds: its std and its lag-one correlation α
    long = Disturbance(range(64), 3, DT, 20.0, noise_std=torch.tensor(NOISE), noise_bandwidth=20.0)
    block = long.white.block(0, 20000)
    state, xs = {"noise": torch.zeros(64, 3, dtype=torch.float64)}, []
    for k in range(20000):
        torque, state = long.step(torch.tensor(float(k)), block[k].t(), state)
        xs.append(torque)
    xs = torch.stack(xs[1000:])  # past the start from x = 0
    assert torch.allclose(xs.std((0, 1)), torch.tensor(NOISE), rtol=0.03)
    lag_one = (xs[1:] * xs[:-1]).mean((0, 1)) / xs.var((0, 1))
    assert torch.allclose(lag_one, torch.full((3,), keep, dtype=torch.float64), atol=0.01)


def test_noise_and_sensor_noise_run_fused_equal_to_eager_from_their_own_streams(paper_arm, reference):
    from neurosmc.simulation import SensorNoise

    disturbance = _disturbance(noise_std=torch.tensor(NOISE) * torch.tensor([[1.0], [0.0], [2.0]]))
    runs = {}
    for backend in ("fused", "eager"):
        recorder = TrajectoryRecorder(tuple(range(SEEDS)), every=1)
        plant = Plant(paper_arm, JointFriction(1.0, 1.0), sensor=SensorNoise(range(SEEDS), 3, 1e-4, 1e-3),
                      disturbance=disturbance)
        result = simulate(plant, reference, SlidingModeController(switching="tanh", boundary_layer=PHI),
                          SimulationSettings(dt=DT, duration=SAMPLES * DT, substeps=2, backend=backend),
                          *moving_starts(SEEDS), batch=SEEDS, observers=[recorder])
        runs[backend] = result, recorder.data
    (fused, fused_data), (eager, eager_data) = runs["fused"], runs["eager"]
    assert fused.path == "fused"
    assert_round_off(fused.q, eager.q, 1e-11, "q")
    assert_round_off(fused_data["external"], eager_data["external"], 1e-11, "external")
    assert_round_off(fused.state["disturbance.noise"], eager.state["disturbance.noise"], 1e-11, "x")
    assert float(fused.state["disturbance.noise"][1].abs().max()) == 0.0  # seed 1's σ is 0


def test_an_external_torque_acts_after_the_motors_lag_as_in_a_numpy_loop(paper_arm, reference):
    """With a saturating drive and a motor lag, the disturbance is a load on the arm, not a command
    to the motors: the motors' torque stays within their limit, and the run equals the NumPy loop
    whose external torque is added after the lag."""
    from neurosmc.simulation.actuators import Actuator

    effort, lag = np.array([40.0, 40.0, 40.0]), np.array([0.004, 0.003, 0.002])
    disturbance = _disturbance(sine_random_phase=False, step_amplitude=torch.tensor([60.0, -60.0, 60.0]))
    plant = Plant(paper_arm, JointFriction(1.0, 1.0), disturbance=disturbance,
                  actuator=Actuator(3, DT, effort=torch.tensor(effort), time_constant=torch.tensor(lag)))
    recorder = TrajectoryRecorder(tuple(range(SEEDS)), every=1)
    result = simulate(plant, reference, SlidingModeController(switching="tanh", boundary_layer=PHI),
                      SimulationSettings(dt=DT, duration=SAMPLES * DT, substeps=2, backend="eager"),
                      *moving_starts(SEEDS), batch=SEEDS, observers=[recorder])
    q_d, qd_d, qdd_d = (x[:SAMPLES].numpy() for x in (reference.q, reference.qd, reference.qdd))
    q0, qd0 = moving_starts(SEEDS)
    external = recorder.data["external"].numpy()  # (T, B, n): checked against its definition above

    def smc_saturated(k, e, ed, q_d, qd_d, qdd_d, state):
        s = ed + LAM * e
        return np.clip(KC * s + KS * np.tanh(s / PHI), -effort, effort), state

    runs = [closed_loop(asset_path("three_link_rods.urdf"), q0[b].numpy(), q_d, qd_d, qdd_d, smc_saturated, None,
                        qd0=qd0[b].numpy(), lag=lag, external=lambda k, b=b: external[k, b]) for b in range(SEEDS)]
    assert_round_off(result.q, torch.tensor(np.stack([r[2] for r in runs])), 1e-9, "final q")
    assert_round_off(result.state["motor.torque"], torch.tensor(np.stack([r[5] for r in runs])), 1e-9, "motors")
    assert float(recorder.data["applied"].abs().max()) <= 40.0 + 1e-9  # the load never went through the drives

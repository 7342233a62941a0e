"""Components with state (neurosmc.simulation.component_state): the two controllers of the
components page, as the page prints them, on both paths against a NumPy loop on Pinocchio's
dynamics written here from their equations; resuming; records; and the refusal of a component that
changes its own attributes when called (neurosmc.simulation.mutation), on both paths."""

from __future__ import annotations

import copy
import dataclasses
import warnings

import numpy as np
import pytest
import torch
from conftest import PAPER_Q0, assert_round_off, backend
from numpy_loop import closed_loop, moving_starts

from docs_tools.pages import code_blocks, section
from neurosmc.control import ControlOutput, NeuroSlidingModeController, SlidingModeController
from neurosmc.experiment import build_reference
from neurosmc.networks.stacked import stacked
from neurosmc.robot import JointFriction, asset_path
from neurosmc.simulation import (
    FastPathFallback,
    Plant,
    SensorNoise,
    SimulationSettings,
    TrajectoryRecorder,
    simulate,
)
from neurosmc.simulation.mutation import ComponentMutation
from neurosmc.trajectories import SlantedCircle

SAMPLES = 60
SEEDS = 5  # seeds start off the path by their own offsets, so each has an error of its own to integrate
DT = 1e-3
LAM, KC, KS, PHI, KI = 10.0, 1.0, 100.0, 0.05, 20.0


@pytest.fixture(scope="module")
def page() -> dict:
    """The classes of the components page's 'Components with state', run as printed."""
    namespace: dict = {}
    exec(code_blocks("python", section("Components with state"))[0], namespace)
    return namespace


@pytest.fixture(scope="module")
def reference(paper_arm):
    settings = SimulationSettings(duration=SAMPLES * DT)
    return build_reference(paper_arm, SlantedCircle(), settings, torch.tensor(PAPER_Q0))


def _q0() -> torch.Tensor:
    return moving_starts(SEEDS)[0]


def _qd0() -> torch.Tensor:
    return moving_starts(SEEDS)[1]


def _simulate(paper_arm, reference, controller, fast, samples=SAMPLES, q0=None, qd0=None, initial_state=None,
              observers=()):
    settings = SimulationSettings(dt=DT, duration=samples * DT, substeps=2, backend=backend(fast))
    recorder = TrajectoryRecorder(tuple(range(SEEDS)), every=1)
    result = simulate(Plant(paper_arm, JointFriction(1.0, 1.0)), reference, controller, settings,
                      _q0() if q0 is None else q0, _qd0() if qd0 is None else qd0, batch=SEEDS,
                      observers=[recorder, *observers], initial_state=initial_state)
    return result, recorder.data


def _tanh_switching(s):
    return KS * np.tanh(s / PHI)


def _integral_smc(k, e, ed, q_d, qd_d, qdd_d, integral):
    integral = integral + DT * e  # the rectangle rule
    s = ed + LAM * e + KI * integral
    return KC * s + _tanh_switching(s), integral


def _delayed_smc(k, e, ed, q_d, qd_d, qdd_d, previous):
    s = ed + LAM * e
    return previous, KC * s + _tanh_switching(s)  # eq. (17) computed now, applied at the next sample


def _numpy_runs(reference, law, state0):
    q_d, qd_d, qdd_d = (x[:SAMPLES].numpy() for x in (reference.q, reference.qd, reference.qdd))
    return [closed_loop(asset_path("three_link_rods.urdf"), q0.numpy(), q_d, qd_d, qdd_d, law, copy.deepcopy(state0),
                        qd0=qd0.numpy()) for q0, qd0 in zip(_q0(), _qd0(), strict=True)]


@pytest.mark.parametrize("fast", ["auto", False])
@pytest.mark.parametrize("name", ["IntegralSMC", "DelayedSMC"])
def test_the_pages_stateful_controllers_match_a_numpy_loop(paper_arm, reference, page, name, fast):
    controller = page[name](switching="tanh", boundary_layer=PHI, **({"ki": KI, "dt": DT} if name == "IntegralSMC"
                                                                  else {}))
    result, data = _simulate(paper_arm, reference, controller, fast)
    assert result.path == ("fused" if fast else "eager")
    law = _integral_smc if name == "IntegralSMC" else _delayed_smc
    runs = _numpy_runs(reference, law, np.zeros(3))
    errors = torch.tensor(np.stack([r[0] for r in runs], 1))  # (T, B, n)
    torques = torch.tensor(np.stack([r[1] for r in runs], 1))
    assert_round_off(data["e"], errors, 1e-9, "e")
    # τ = Kc s + Ks tanh(s/φ) turns a round-off in s into (Kc + Ks/φ) times as much torque
    assert_round_off(data["tau"], torques, 1e-9 * (KC + KS / PHI) / KS, "tau")
    assert_round_off(result.q, torch.tensor(np.stack([r[2] for r in runs])), 1e-9, "final q")
    (key,) = result.state
    assert_round_off(result.state[key], torch.tensor(np.stack([r[4] for r in runs])), 1e-9, key)
    # the record field `state`: the state each sample's call was given
    assert data[f"state.{key}"].shape == (SAMPLES, SEEDS, 3)
    assert torch.equal(data[f"state.{key}"][0], torch.zeros(SEEDS, 3))


@pytest.mark.parametrize("fast", ["auto", False])
def test_a_run_resumed_from_its_state_equals_one_run(paper_arm, reference, page, fast):
    controller = page["IntegralSMC"](ki=KI, dt=DT, switching="tanh", boundary_layer=PHI)
    whole, _ = _simulate(paper_arm, reference, controller, fast)
    half = SAMPLES // 2
    first, _ = _simulate(paper_arm, reference, controller, fast, samples=half)
    later = reference.starting_at(half)
    second, _ = _simulate(paper_arm, later, controller, fast, samples=SAMPLES - half, q0=first.q, qd0=first.qd,
                          initial_state=first.state)
    assert_round_off(second.q, whole.q, 1e-12, "q")
    assert_round_off(second.state["controller.integral"], whole.state["controller.integral"], 1e-12, "integral")
    # without the state, the second half starts its integral from zero: a different run
    fresh, _ = _simulate(paper_arm, later, controller, fast, samples=SAMPLES - half, q0=first.q, qd0=first.qd)
    assert float((fresh.q - whole.q).abs().max()) > 1e-6


def test_a_state_of_other_names_or_shapes_is_refused(paper_arm, reference, page):
    controller = page["IntegralSMC"]()
    with pytest.raises(ValueError, match="not the state the components declare"):
        _simulate(paper_arm, reference, controller, False, initial_state={"controller.integral": torch.zeros(2, 3)})

    class Forgets(SlidingModeController):
        def initial_state(self, batch, n, dtype, device):
            return {"z": torch.zeros(batch, n, dtype=dtype, device=device)}

        def __call__(self, e, ed, q_n=None, *, state):
            return super().__call__(e, ed)

    class TakesNone(SlidingModeController):
        def initial_state(self, batch, n, dtype, device):
            return {"z": torch.zeros(batch, n, dtype=dtype, device=device)}

    for fast in ("auto", False):
        with warnings.catch_warnings():
            warnings.simplefilter("error", FastPathFallback)  # a refusal on the fused path too
            with pytest.raises(ValueError, match="declares a state .*z.* but its call returned none"):
                _simulate(paper_arm, reference, Forgets(), fast)
            with pytest.raises(ValueError, match=r"TakesNone declares a state \(initial_state\) but its call takes "
                                                 r"no state=: it is called as __call__\(e, ed\[, q_n\], state=\)"):
                _simulate(paper_arm, reference, TakesNone(), fast)


class _Rebinds(SlidingModeController):
    """∫e kept in an attribute, rebound at every call."""

    def __call__(self, e, ed, q_n=None):
        self.z = e if getattr(self, "z", None) is None else self.z + DT * e
        return super().__call__(e + self.z, ed)


class _PerSeedRebinds(SlidingModeController):
    """The same with the attribute made per seed ((B, n)) at construction."""

    def __init__(self, batch):
        super().__init__()
        self.z = torch.zeros(batch, 3, dtype=torch.float64)

    def __call__(self, e, ed, q_n=None):
        self.z = self.z + DT * e
        return super().__call__(e + self.z, ed)


class _InPlace(SlidingModeController):
    def __init__(self):
        super().__init__()
        self.z = torch.zeros(1, 3, dtype=torch.float64)

    def __call__(self, e, ed, q_n=None):
        self.z.add_(DT * e[:1])
        return super().__call__(e + self.z, ed)


class _Counts(SlidingModeController):
    def __init__(self):
        super().__init__()
        self.k = 0

    def __call__(self, e, ed, q_n=None):
        self.k += 1
        out = super().__call__(e, ed)
        return ControlOutput(tau=out.tau * (1.0 if self.k > 10 else 0.5), feedback=out.feedback,
                             switching=out.switching, surface=out.surface)


class _Caches(SlidingModeController):
    """A cache filled at the first call (the gains' own, and one of its own): not a state."""

    def __call__(self, e, ed, q_n=None):
        if not hasattr(self, "_scale"):
            self._scale = torch.ones(3, dtype=e.dtype)
        return super().__call__(self._scale * e, ed)


@pytest.mark.parametrize("fast", ["auto", False])
@pytest.mark.parametrize(("make", "said"), [
    (_Rebinds, "_Rebinds rebinds its tensor attribute z when it is called"),
    (lambda: _PerSeedRebinds(SEEDS), "_PerSeedRebinds rebinds its tensor attribute z when it is called"),
    (_InPlace, "_InPlace writes into its tensor z in place when it is called"),
    (_Counts, r"_Counts changes its attribute k \(\d+ to \d+\) when it is called"),
])
def test_a_component_that_changes_itself_is_refused_on_both_paths(paper_arm, reference, make, said, fast):
    with warnings.catch_warnings():
        warnings.simplefilter("error", FastPathFallback)  # refused by the fused path's own check, not run eagerly
        with pytest.raises(ComponentMutation, match=said) as refusal:
            _simulate(paper_arm, reference, make(), fast)
    assert "initial_state" in str(refusal.value) and "\n" not in str(refusal.value)


def test_a_cache_filled_at_the_first_call_runs_on_both_paths(paper_arm, reference):
    fused, _ = _simulate(paper_arm, reference, _Caches(), "auto")
    eager, _ = _simulate(paper_arm, reference, _Caches(), False)
    assert fused.path == "fused"
    assert_round_off(fused.q, eager.q, 1e-11, "q")


@pytest.mark.parametrize("fast", ["auto", False])
def test_a_friction_model_that_declares_a_state_its_call_does_not_take_is_refused(paper_arm, reference, fast):
    class Bristles(JointFriction):
        def initial_state(self, batch, n, dtype, device):
            return {"z": torch.zeros(batch, n, dtype=dtype, device=device)}

    settings = SimulationSettings(dt=DT, duration=0.01, backend=backend(fast))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # refused, not run around
        with pytest.raises(ValueError, match="Bristles declares a state .initial_state. but its call takes no state="):
            simulate(Plant(paper_arm, Bristles()), reference, SlidingModeController(), settings,
                     torch.tensor(PAPER_Q0))


class _FilteredSMC(SlidingModeController):
    """A first-order low-pass filter of ė (time constant 5 ms, by the exact discretisation) in the
    surface, its output per seed: a filter as a user writes one."""

    surface_gain = None

    def initial_state(self, batch, n, dtype, device):
        return {"ed_filtered": torch.zeros(batch, n, dtype=dtype, device=device)}

    def __call__(self, e, ed, q_n=None, *, state):
        keep = float(np.exp(-DT / 5e-3))
        filtered = keep * state["ed_filtered"] + (1.0 - keep) * ed
        out = super().__call__(e, filtered)
        return ControlOutput(tau=out.tau, feedback=out.feedback, switching=out.switching, surface=out.surface,
                             state={"ed_filtered": filtered})


class _CountingSMC(SlidingModeController):
    """A sample counter in the protocol (a float state), ramping the switching gain up over the
    first 20 samples: a counter as it may be kept."""

    def initial_state(self, batch, n, dtype, device):
        return {"k": torch.zeros(batch, 1, dtype=dtype, device=device)}

    def __call__(self, e, ed, q_n=None, *, state):
        out = super().__call__(e, ed)
        ramp = torch.clamp(state["k"] / 20.0, max=1.0)
        tau = out.feedback - out.switching * (1.0 - ramp)
        return ControlOutput(tau=tau, feedback=out.feedback, switching=out.switching * ramp, surface=out.surface,
                             state={"k": state["k"] + 1.0})


@pytest.mark.parametrize("make", [_FilteredSMC, _CountingSMC])
def test_a_filter_and_a_counter_in_the_protocol_run_fused_equal_to_eager(paper_arm, reference, make):
    fused, fused_data = _simulate(paper_arm, reference, make(), "auto")
    eager, eager_data = _simulate(paper_arm, reference, make(), False)
    assert fused.path == "fused"
    assert_round_off(fused.q, eager.q, 1e-11, "q")
    assert_round_off(fused_data["tau"], eager_data["tau"], 1e-11, "tau")
    (key,) = eager.state
    assert_round_off(fused.state[key], eager.state[key], 1e-11, key)
    if make is _CountingSMC:
        assert torch.equal(eager.state[key], torch.full((SEEDS, 1), float(SAMPLES), dtype=torch.float64))


class _DelayLineSMC(SlidingModeController):
    """The torque of eq. (17) applied ``delay`` samples late, through a delay line of per-seed
    state ((B, delay, n): above the unroll limit for 30 samples, so an array of the kernel's)."""

    surface_gain = None

    def __init__(self, delay: int):
        super().__init__(switching="tanh", boundary_layer=PHI)
        self.delay = delay

    def initial_state(self, batch, n, dtype, device):
        return {"line": torch.zeros(batch, self.delay, n, dtype=dtype, device=device)}

    def __call__(self, e, ed, q_n=None, *, state):
        now = super().__call__(e, ed)
        line = state["line"]
        return ControlOutput(tau=line[:, 0], feedback=now.feedback, switching=now.switching, surface=now.surface,
                             state={"line": torch.cat([line[:, 1:], now.tau[:, None]], 1)})


@pytest.mark.parametrize("delay", [2, 30])
def test_a_delay_line_runs_fused_equal_to_eager_and_to_numpy(paper_arm, reference, delay):
    fused, fused_data = _simulate(paper_arm, reference, _DelayLineSMC(delay), "auto")
    eager, _ = _simulate(paper_arm, reference, _DelayLineSMC(delay), False)
    assert fused.path == "fused"
    assert_round_off(fused.q, eager.q, 1e-11, "q")
    assert_round_off(fused.state["controller.line"], eager.state["controller.line"], 1e-11, "line")

    def law(k, e, ed, q_d, qd_d, qdd_d, line):
        s = ed + LAM * e
        return line[0], np.concatenate([line[1:], [KC * s + _tanh_switching(s)]])

    runs = _numpy_runs(reference, law, np.zeros((delay, 3)))
    assert_round_off(fused_data["tau"], torch.tensor(np.stack([r[1] for r in runs], 1)),
                     1e-9 * (KC + KS / PHI) / KS, "tau")
    assert torch.equal(fused_data["tau"][:delay], torch.zeros(delay, SEEDS, 3))  # nothing acts before the delay


class _DifferencingSensor(SensorNoise):
    """An encoder's velocity: q̇ measured as the difference of the last two angles over dt, through a
    first-order filter (time constant 5 ms); at the first sample, the true q̇. Its state per seed:
    the last angle, the filtered velocity and whether it has started. No noise (std 0), so that the
    NumPy loop can follow it."""

    def __init__(self, seeds):
        super().__init__(seeds, 3, 0.0, 0.0)

    def initial_state(self, batch, n, dtype, device):
        zeros = torch.zeros(batch, n, dtype=dtype, device=device)
        return {"q_last": zeros, "qd_filtered": zeros, "started": torch.zeros(batch, 1, dtype=dtype, device=device)}

    def corrupted(self, q, qd, noise, state=None):
        keep = float(np.exp(-DT / 5e-3))
        difference = (q - state["q_last"]) / DT
        filtered = torch.where(state["started"] > 0.5, keep * state["qd_filtered"] + (1.0 - keep) * difference, qd)
        return q, filtered, {"q_last": q, "qd_filtered": filtered, "started": torch.ones_like(state["started"])}


def test_a_sensor_with_state_runs_fused_equal_to_eager_and_to_numpy(paper_arm, reference):
    """The sensor's state is the loop's like the controller's: carried on both paths, handed back."""
    settings = SimulationSettings(dt=DT, duration=SAMPLES * DT, substeps=2)
    q0, qd0 = moving_starts(SEEDS)
    runs = {}
    for fast in ("auto", False):
        recorder = TrajectoryRecorder(tuple(range(SEEDS)), every=1)
        plant = Plant(paper_arm, JointFriction(1.0, 1.0), sensor=_DifferencingSensor(range(SEEDS)))
        result = simulate(plant, reference, SlidingModeController(switching="tanh", boundary_layer=PHI),
                          dataclasses.replace(settings,
                                              backend=backend(fast)), q0, qd0, batch=SEEDS, observers=[recorder])
        assert result.path == ("fused" if fast else "eager")
        runs[fast] = result, recorder.data
    (fused, fused_data), (eager, eager_data) = runs["auto"], runs[False]
    assert sorted(fused.state) == ["sensor.q_last", "sensor.qd_filtered", "sensor.started"]
    # the filtered velocity differences positions over DT, and the torque's tanh(s/φ) has the gain
    # Ks/φ on it: round-off grows to 2e-11 and 1e-10 of their scale at ATEN_CPU_CAPABILITY=default
    # (the scalar kernel sums in another order); a lost or frozen state differs at the scale of the state itself
    for key in fused.state:
        assert_round_off(fused.state[key], eager.state[key], 1e-9, key)
    assert_round_off(fused_data["tau"], eager_data["tau"], 1e-9, "tau")

    keep = float(np.exp(-DT / 5e-3))

    def law(k, e, ed, q_d, qd_d, qdd_d, state):  # e = q_d − q exactly; ė from the differenced angle
        q_last, filtered = state
        q, qd_true = q_d - e, qd_d - ed
        filtered = qd_true if k == 0 else keep * filtered + (1.0 - keep) * (q - q_last) / DT
        s = (qd_d - filtered) + LAM * e
        return KC * s + _tanh_switching(s), (q, filtered)

    numpy_runs = _numpy_runs(reference, law, (np.zeros(3), np.zeros(3)))
    assert_round_off(fused_data["tau"], torch.tensor(np.stack([r[1] for r in numpy_runs], 1)),
                     1e-9 * (KC + KS / PHI) / KS, "tau")


SIGMA0, SIGMA1, SIGMA2, COULOMB, STATIC, STRIBECK = 100.0, 1.0, 1.0, 1.0, 1.5, 0.1


class _LuGre(torch.nn.Module):
    """LuGre friction (Canudas de Wit, Olsson, Åström and Lischinsky, IEEE TAC 1995): the bristles'
    mean deflection z per joint, ż = q̇ − σ0 |q̇| z / g(q̇), g = Fc + (Fs − Fc) exp(−(q̇/v_s)²), and
    f = σ0 z + σ1 ż + σ2 q̇: a friction model with continuous state, integrated with the arm."""

    def initial_state(self, batch, n, dtype, device):
        return {"z": torch.zeros(batch, n, dtype=dtype, device=device)}

    def forward(self, q, qd, state=None):
        z = state["z"]
        g = COULOMB + (STATIC - COULOMB) * torch.exp(-(qd / STRIBECK) ** 2)
        z_rate = qd - SIGMA0 * qd.abs() * z / g
        return SIGMA0 * z + SIGMA1 * z_rate + SIGMA2 * qd, {"z": z_rate}


def _lugre(qd, z):
    g = COULOMB + (STATIC - COULOMB) * np.exp(-(qd / STRIBECK) ** 2)
    z_rate = qd - SIGMA0 * np.abs(qd) * z / g
    return SIGMA0 * z + SIGMA1 * z_rate + SIGMA2 * qd, z_rate


def test_a_friction_model_with_continuous_state_is_integrated_with_the_arm_on_both_paths(paper_arm, reference):
    """The LuGre bristles' z, by the same RK4 stages as q and q̇: fused against eager, and both
    against the NumPy loop integrating (q, q̇, z) together on Pinocchio's dynamics."""
    settings = SimulationSettings(dt=DT, duration=SAMPLES * DT, substeps=2)
    q0, qd0 = moving_starts(SEEDS)
    results = {}
    for fast, plant_kernel in (("auto", True), (False, True), (False, False)):
        recorder = TrajectoryRecorder(tuple(range(SEEDS)), every=1)
        result = simulate(Plant(paper_arm, _LuGre()), reference, SlidingModeController(switching="tanh",
                          boundary_layer=PHI), dataclasses.replace(settings, backend=backend(fast),
                                                                   plant_kernel=plant_kernel),
                          q0, qd0, batch=SEEDS, observers=[recorder])
        assert (result.path, result.plant_path) == (("fused", "fused") if fast else
                                                    ("eager", "kernel" if plant_kernel else "eager"))
        results[fast, plant_kernel] = result, recorder.data
    (fused, fused_data), (eager, _), (op_by_op, _) = results["auto", True], results[False, True], results[False, False]
    assert_round_off(eager.q, op_by_op.q, 1e-12, "q")  # the eager loop's plant kernel, z integrated with q
    assert_round_off(eager.state["friction.z"], op_by_op.state["friction.z"], 1e-12, "z")
    assert_round_off(fused.q, eager.q, 1e-11, "q")
    assert_round_off(fused.state["friction.z"], eager.state["friction.z"], 1e-11, "z")
    q_d, qd_d, qdd_d = (x[:SAMPLES].numpy() for x in (reference.q, reference.qd, reference.qdd))

    def smc(k, e, ed, q_d, qd_d, qdd_d, state):
        s = ed + LAM * e
        return KC * s + _tanh_switching(s), state

    runs = [closed_loop(asset_path("three_link_rods.urdf"), q0[b].numpy(), q_d, qd_d, qdd_d, smc, None,
                        qd0=qd0[b].numpy(), friction_with_state=(_lugre, np.zeros(3))) for b in range(SEEDS)]
    assert_round_off(fused.q, torch.tensor(np.stack([r[2] for r in runs])), 1e-9, "final q")
    z = torch.tensor(np.stack([r[5] for r in runs]))
    assert float(z.abs().max()) > 1e-4  # the bristles moved
    assert_round_off(fused.state["friction.z"], z, 1e-9, "z")
    assert_round_off(fused_data["tau"], torch.tensor(np.stack([r[1] for r in runs], 1)),
                     1e-9 * (KC + KS / PHI) / KS, "tau")


def test_the_compiled_plant_alone_refuses_a_friction_models_state(paper_arm, reference):
    settings = SimulationSettings(dt=DT, duration=0.01, backend="compiled")
    with pytest.raises(ValueError, match="sim.backend=compiled compiles the plant alone, which does not carry _LuGre"):
        simulate(Plant(paper_arm, _LuGre()), reference, SlidingModeController(), settings, torch.tensor(PAPER_Q0))


class _IntegralInputNSMC(NeuroSlidingModeController):
    """Neuro-SMC whose network sees the error and its integral, (e, ∫e): the network's caller reads
    the controller's state too."""

    def __init__(self):
        super().__init__(network_inputs="error")

    def initial_state(self, batch, n, dtype, device):
        return {"integral": torch.zeros(batch, n, dtype=dtype, device=device)}

    def network_input(self, q_d, qd_d, qdd_d, e, ed, state=None):
        return torch.cat([e, state["integral"]], -1)

    def __call__(self, e, ed, q_n=None, *, state):
        out = super().__call__(e, ed, q_n)
        return dataclasses.replace(out, state={"integral": state["integral"] + DT * e})


def test_a_network_sees_its_controllers_state_on_both_paths(paper_arm, reference):
    from neurosmc.learning import MomentumFeedbackLearning
    from neurosmc.networks import RBFLikeNetwork

    q0, qd0 = moving_starts(SEEDS)
    runs = {}
    for fast in ("auto", False):
        controller = _IntegralInputNSMC()
        network = stacked(RBFLikeNetwork, list(range(SEEDS)), controller.input_size(3), 3)
        recorder = TrajectoryRecorder(tuple(range(SEEDS)), every=1)
        result = simulate(Plant(paper_arm, JointFriction(1.0, 1.0)), reference, controller,
                          SimulationSettings(dt=DT, duration=SAMPLES * DT, backend=backend(fast)), q0, qd0, batch=SEEDS,
                          network=network, learning=MomentumFeedbackLearning(), observers=[recorder])
        assert result.path == ("fused" if fast else "eager")
        runs[fast] = result, recorder.data, network
    (fused, fused_data, fused_net), (eager, eager_data, eager_net) = runs["auto"], runs[False]
    assert_round_off(fused.state["controller.integral"], eager.state["controller.integral"], 1e-11, "integral")
    assert_round_off(fused_data["q_n"], eager_data["q_n"], 1e-11, "q_n")
    assert_round_off(fused_net.weight.detach(), eager_net.weight.detach(), 1e-11, "weights")
    assert float(fused_data["q_n"].abs().max()) > 1e-6
    # the network's input holds ∫e: without it (the state zero) the compensation differs
    plain = _IntegralInputNSMC()
    plain.network_input = lambda q_d, qd_d, qdd_d, e, ed, state=None: torch.cat([e, torch.zeros_like(e)], -1)
    network = stacked(RBFLikeNetwork, list(range(SEEDS)), plain.input_size(3), 3)
    recorder = TrajectoryRecorder(tuple(range(SEEDS)), every=1)
    simulate(Plant(paper_arm, JointFriction(1.0, 1.0)), reference, plain,
             SimulationSettings(dt=DT, duration=SAMPLES * DT, backend="eager"), q0, qd0, batch=SEEDS, network=network,
             learning=MomentumFeedbackLearning(), observers=[recorder])
    assert float((recorder.data["q_n"] - eager_data["q_n"]).abs().max()) > 1e-9


class _Overflows(SlidingModeController):
    """A state that overflows on one seed only: x times a per-seed factor each sample (1e10 on seed
    0, 0.5 on the others), not in the torque. A state that is not finite counts as diverging."""

    def __init__(self, batch):
        super().__init__(switching="tanh", boundary_layer=PHI)
        self.factor = torch.full((batch, 1), 0.5, dtype=torch.float64)
        self.factor[0] = 1e10

    def initial_state(self, batch, n, dtype, device):
        return {"x": torch.ones(batch, 1, dtype=dtype, device=device)}

    def __call__(self, e, ed, q_n=None, *, state):
        return dataclasses.replace(super().__call__(e, ed), state={"x": state["x"] * self.factor})


def test_a_state_that_stops_being_finite_is_a_divergence_frozen_alike_on_both_paths(paper_arm, reference):
    fused, _ = _simulate(paper_arm, reference, _Overflows(SEEDS), "auto")
    eager, _ = _simulate(paper_arm, reference, _Overflows(SEEDS), False)
    assert fused.path == "fused"
    for result in (fused, eager):
        caught = int(result.diverged_at[0])
        assert result.diverged.tolist() == [True] + [False] * (SEEDS - 1)
        assert caught == 30  # 1e10 ** 31 is past float64's 1.8e308: the update of sample 30 is caught
        assert float(result.state["controller.x"][0, 0]) == pytest.approx(1e300, rel=1e-12)  # the last finite one
        assert torch.equal(result.state["controller.x"][1:], torch.full((SEEDS - 1, 1), 0.5 ** SAMPLES,
                                                                        dtype=torch.float64))
    assert torch.equal(fused.diverged_at, eager.diverged_at)
    assert_round_off(fused.q, eager.q, 1e-11, "q")  # seed 0 frozen where it was caught, the others on

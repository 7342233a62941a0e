"""The baselines a reviewer asks for first (PD with gravity compensation, integral sliding mode,
time-delay estimation control), each in closed loop on the paper's arm against a NumPy loop written
here from the cited equations on Pinocchio's dynamics (its gravity for PD+G), one seed at a time,
on both paths, with gains per seed; their one-line refusals of bad gains; and each run from one
override."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import torch
from conftest import PAPER_Q0, assert_round_off, backend
from numpy_loop import closed_loop, moving_starts, pinocchio_model

from neurosmc.control import (
    DisturbanceObserverSMC,
    IntegralSlidingModeController,
    PDGravityController,
    SlotineLiController,
    SuperTwistingController,
    TimeDelayController,
)
from neurosmc.experiment import build_reference
from neurosmc.robot import JointFriction, asset_path
from neurosmc.run import from_overrides, run
from neurosmc.simulation import Plant, SimulationSettings, TrajectoryRecorder, simulate
from neurosmc.trajectories import SlantedCircle

SAMPLES, SEEDS, DT = 60, 3, 1e-3
URDF = asset_path("three_link_rods.urdf")
PER_SEED = torch.tensor([[1.0], [0.7], [1.4]], dtype=torch.float64)  # each seed's gains times this


@pytest.fixture(scope="module")
def reference(paper_arm):
    return build_reference(paper_arm, SlantedCircle(), SimulationSettings(duration=SAMPLES * DT),
                           torch.tensor(PAPER_Q0))


def _pd_gravity(kp, kd):
    """Takegaki & Arimoto: τ = Kp e + Kd ė + G(q), G from Pinocchio at q = q_d − e."""
    model, data = pinocchio_model(URDF)

    def law(k, e, ed, q_d, qd_d, qdd_d, state):
        return kp * e + kd * ed + pin.computeGeneralizedGravity(model, data, q_d - e), state

    return law


def _integral_smc(lam, kc, ks, ki, phi):
    """Slotine & Li eq. 7.4: ∫e += dt e; s = ė + λ e + k_i ∫e; τ = Kc s + Ks tanh(s / φ)."""

    def law(k, e, ed, q_d, qd_d, qdd_d, integral):
        integral = integral + DT * e
        s = ed + lam * e + ki * integral
        return kc * s + ks * np.tanh(s / phi), integral

    return law


def _time_delay(kp, kd, inertia):
    """Hsia & Gao: τ(k) = M̄ (q̈_d + Kd ė + Kp e) + τ(k−1) − M̄ (q̇(k) − q̇(k−1)) / dt, the estimate 0
    at the first sample; q̇ = q̇_d − ė."""

    def law(k, e, ed, q_d, qd_d, qdd_d, state):
        last_tau, last_qd = state
        qd = qd_d - ed
        estimate = np.zeros(3) if k == 0 else last_tau - inertia * (qd - last_qd) / DT
        tau = inertia * (qdd_d + kd * ed + kp * e) + estimate
        return tau, (tau, qd)

    return law


def _dob_smc(lam, ks, c, phi):
    """Chen et al.'s observer with eq. (9) on Pinocchio's exact model: b(v) = rnea(q, v, 0) = C(q, v) v + G,
    C(q, q̇) y = [b(q̇ + y) − b(q̇ − y)] / 4; z += dt c M⁻¹ (b(q̇) − τ(k−1) − c q̇ − z) (z(0) = −c q̇(0));
    τ = M (q̈_d + λ ė) + C (q̇_d + λ e) + G + Ks tanh(s / φ) − (z + c q̇)."""
    model, data = pinocchio_model(URDF)

    def law(k, e, ed, q_d, qd_d, qdd_d, state):
        z, last_tau = state
        q, qd = q_d - e, qd_d - ed
        def bias(v):
            return pin.rnea(model, data, q, v, np.zeros(3)).copy()
        mass = pin.crba(model, data, q).copy()
        mass = np.triu(mass) + np.triu(mass, 1).T
        z = -c * qd if k == 0 else z + DT * c * np.linalg.solve(mass, bias(qd) - last_tau - c * qd - z)
        y = qd_d + lam * e
        s = ed + lam * e
        tau = (mass @ (qdd_d + lam * ed) + (bias(qd + y) - bias(qd - y)) / 4 + pin.computeGeneralizedGravity(
            model, data, q) + ks * np.tanh(s / phi) - (z + c * qd))
        return tau, (z, tau)

    return law


def _super_twisting(lam, kc, k1, k2):
    """Levant: s = ė + λ e; τ = Kc s + k1 √|s| sgn(s) + z; z += dt k2 sgn(s) (τ with the z before)."""

    def law(k, e, ed, q_d, qd_d, qdd_d, z):
        s = ed + lam * e
        return kc * s + k1 * np.sqrt(np.abs(s)) * np.sign(s) + z, z + DT * k2 * np.sign(s)

    return law


ORDER = [0, 1, 2, 3, 4, 5, 7, 6, 8, 9]  # our inertial parameters from Pinocchio's (I_yy and I_xz swapped)


def _slotine_li(lam, kd, gamma, scale):
    """Slotine & Li: q̇_r = q̇_d + λ e, s = ė + λ e, τ = Y(q, q̇, q̇_r, q̈_r) â + K_D s, â += dt Γ Yᵀ s, Y
    from Pinocchio's joint-torque regressor polarised into the Christoffel C, â(0) its dynamic
    parameters times the model's mass scale."""
    model, data = pinocchio_model(URDF)
    columns = [10 * body + k for body in range(3) for k in ORDER]

    def newton_euler(q, w, acc):
        return pin.computeJointTorqueRegressor(model, data, q, w, acc).copy()[:, columns]

    def law(k, e, ed, q_d, qd_d, qdd_d, estimate):
        q, qd = q_d - e, qd_d - ed
        if estimate is None:
            estimate = scale * np.concatenate([model.inertias[i].toDynamicParameters() for i in range(1, 4)])[columns]
        v, a, s = qd_d + lam * e, qdd_d + lam * ed, ed + lam * e
        y = newton_euler(q, np.zeros(3), a) + (newton_euler(q, qd + v, np.zeros(3))
                                               - newton_euler(q, qd - v, np.zeros(3))) / 4
        return y @ estimate + kd * s, estimate + DT * gamma * (y.T @ s)

    return law


CASES = {
    "pd_gravity": (lambda arm, c: PDGravityController(Kp=400.0 * c, Kd=40.0 * c, robot=arm),
                   lambda c: (_pd_gravity(400.0 * c, 40.0 * c), None)),
    "integral_smc": (lambda arm, c: IntegralSlidingModeController(Kc=5.0 * c, Ks=30.0 * c, ki=25.0 * c,
                                                                  switching="tanh", boundary_layer=0.5, dt=DT),
                     lambda c: (_integral_smc(10.0, 5.0 * c, 30.0 * c, 25.0 * c, 0.5), np.zeros(3))),
    "super_twisting": (lambda arm, c: SuperTwistingController(Kc=2.0 * c, k1=40.0 * c, k2=800.0 * c, dt=DT),
                       lambda c: (_super_twisting(10.0, 2.0 * c, 40.0 * c, 800.0 * c), np.zeros(3))),
    "tde": (lambda arm, c: TimeDelayController(Kp=400.0 * c, Kd=40.0 * c, dt=DT,
                                               inertia=torch.tensor([0.5, 0.6, 0.1], dtype=torch.float64) * c),
            lambda c: (_time_delay(400.0 * c, 40.0 * c, np.array([0.5, 0.6, 0.1]) * c), (np.zeros(3), np.zeros(3)))),
    "dob_smc": (lambda arm, c: DisturbanceObserverSMC(Ks=20.0 * c, switching="tanh", boundary_layer=0.5,
                                                      observer_gain=30.0, dt=DT, robot=arm),
                lambda c: (_dob_smc(10.0, 20.0 * c, 30.0, 0.5), (np.zeros(3), np.zeros(3)))),
    "slotine_li": (lambda arm, c: SlotineLiController(Kd=20.0 * c, gamma=0.5, dt=DT, robot=arm,
                                                      model_error={"mass_scale": 0.8}),
                   lambda c: (_slotine_li(10.0, 20.0 * c, 0.5, 0.8), None)),
}


@pytest.mark.parametrize("fast", [True, False])
@pytest.mark.parametrize("name", list(CASES))
def test_each_baseline_is_its_equation_in_closed_loop(paper_arm, reference, name, fast):
    """The torque at every sample and the final state against the NumPy loop, a gain per seed (the
    controller holds (B, 1) gains; the loop runs each seed's own numbers)."""
    build, oracle = CASES[name]
    controller = build(paper_arm, PER_SEED)
    recorder = TrajectoryRecorder(tuple(range(SEEDS)), every=1)
    q0, qd0 = moving_starts(SEEDS)
    result = simulate(Plant(paper_arm, JointFriction(1.0, 1.0)), reference, controller,
                      SimulationSettings(dt=DT, duration=SAMPLES * DT, substeps=2, backend=backend(fast)), q0, qd0,
                      batch=SEEDS, observers=[recorder])
    assert result.path == ("fused" if fast else "eager")
    q_d, qd_d, qdd_d = (x[:SAMPLES].numpy() for x in (reference.q, reference.qd, reference.qdd))
    runs = []
    for b in range(SEEDS):
        law, state = oracle(float(PER_SEED[b]))
        runs.append(closed_loop(URDF, q0[b].numpy(), q_d, qd_d, qdd_d, law, state, dt=DT, qd0=qd0[b].numpy()))
    torques = torch.tensor(np.stack([r[1] for r in runs], 1))  # (T, B, n)
    assert float(torques.abs().max()) > 1.0
    assert_round_off(recorder.data["tau"], torques, 1e-9, "tau")
    assert_round_off(result.q, torch.tensor(np.stack([r[2] for r in runs])), 1e-9, "final q")
    assert_round_off(result.qd, torch.tensor(np.stack([r[3] for r in runs])), 1e-9, "final q-dot")


@pytest.mark.parametrize(("make", "said"), [
    (lambda arm: PDGravityController(Kp=0.0, robot=arm), "gain Kp must be positive"),
    (lambda arm: PDGravityController(Kd=[40.0, -1.0, 40.0], robot=arm), "gain Kd must be finite and non-negative"),
    (lambda arm: PDGravityController(), "needs the arm"),
    (lambda arm: IntegralSlidingModeController(ki=-1.0), "gain ki must be finite and non-negative"),
    (lambda arm: IntegralSlidingModeController(dt=0.0), "controller.dt must be a positive control period"),
    (lambda arm: TimeDelayController(inertia=0.0), "gain inertia must be positive"),
    (lambda arm: SuperTwistingController(k1=0.0), "gain k1 must be positive"),
    (lambda arm: SuperTwistingController(k1=10.0, k2=[1000.0, 300.0, 1000.0]),
     r"controller.k2 = 300 \(entry 1\) is outside the super-twisting condition k2 > 500 for k1 = 10"),
    (lambda arm: SuperTwistingController(k1=1.0, perturbation_gain=0.5),
     r"controller.k1 = 1 \(entry 0\) is outside the super-twisting condition k1 > 2 perturbation_gain = 1"),
    (lambda arm: SuperTwistingController(k2=torch.tensor([[1000.0], [200.0]])),
     r"controller.k2 = 200 \(entry 1\) is outside"),
    (lambda arm: TimeDelayController(Kp=-400.0), "gain Kp must be finite and non-negative"),
    (lambda arm: DisturbanceObserverSMC(observer_gain=0.0, robot=arm), "gain observer_gain must be positive"),
    (lambda arm: SlotineLiController(gamma=[1.0, -1.0], robot=arm), "controller.gamma must be positive definite"),
    (lambda arm: SlotineLiController(gamma=[1.0] * 7, robot=arm), r"or 30 positive numbers \(one per inertial"),
    (lambda arm: SlotineLiController(Kd=0.0, robot=arm), "gain Kd must be positive"),
])
def test_bad_gains_are_one_line_errors_naming_the_gain(paper_arm, make, said):
    with pytest.raises(ValueError, match=said) as caught:
        make(paper_arm)
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize("name", ["pd_gravity", "integral_smc", "super_twisting", "tde", "dob_smc", "slotine_li"])
def test_each_baseline_runs_from_one_override_fused_on_track(name):
    report = run(from_overrides([f"controller={name}", "sim.num_seeds=2", "sim.duration=0.5", "logger=none",
                                 "figures=false"]), progress=False)
    assert report.execution["path"] == "fused", name
    metrics = report.slices[0].metrics
    assert metrics["diverged"] == 0 and max(metrics["rms_joint_error"]["mean"]) < 0.05, metrics["rms_joint_error"]


def test_super_twisting_conditions_give_a_strict_lyapunov_function():
    """Every (k1, k2) the conditions admit makes V = ζᵀPζ (Moreno & Osorio's P = [[4k2 + k1², −k1],
    [−k1, 2]]) strictly decrease for every perturbation the bounds allow: −(ÃᵀP + PÃ) positive definite
    at the four vertices ρ̃1 = ±δ1, ρ̃2 = ±δ2 of ζ̇ = Ã ζ / |ζ1| (so on the whole polytope: the set is
    convex); and the condition is not vacuous (some pairs are refused)."""
    from neurosmc.control.super_twisting import check_super_twisting_pair

    rng = np.random.default_rng(0)
    admitted = refused = 0
    for _ in range(4000):
        d1, d2 = rng.uniform(0, 3) * rng.integers(0, 2), rng.uniform(0, 300)
        k1, k2 = rng.uniform(0.1, 100), rng.uniform(0.1, 3000)
        try:
            check_super_twisting_pair(k1, k2, d1, d2)
        except ValueError:
            refused += 1
            continue
        admitted += 1
        p = np.array([[4 * k2 + k1 ** 2, -k1], [-k1, 2.0]])
        for r1 in (-d1, d1):
            for r2 in (-d2, d2):
                a = np.array([[-(k1 - r1) / 2, 0.5], [-(k2 - r2), 0.0]])
                assert np.linalg.eigvalsh(-(a.T @ p + p @ a)).min() > 0, (k1, k2, d1, d2)
    assert admitted > 500 and refused > 500


def test_super_twisting_refused_pair_loses_the_scalar_loop_an_admitted_one_holds():
    """The scalar loop ẋ1 = −k1 √|x1| sgn x1 + x2, ẋ2 = −k2 sgn x1 + ρ2, with the worst perturbation the
    bound allows against the integral (ρ2 = δ2 sgn x1): k2 = δ2 / 2 (refused) drifts away, k2 at the
    condition's bound times 1.1 (admitted) settles to round-off (Euler at 10 µs)."""
    from neurosmc.control.super_twisting import check_super_twisting_pair, moreno_osorio_bound

    k1, d2 = 10.0, 50.0
    admitted = 1.1 * float(moreno_osorio_bound(torch.tensor(k1), torch.tensor(0.0), torch.tensor(d2)))
    check_super_twisting_pair(k1, admitted, 0.0, d2)
    with pytest.raises(ValueError, match="controller.k2"):
        check_super_twisting_pair(k1, d2 / 2, 0.0, d2)
    finals = {}
    for k2 in (d2 / 2, admitted):
        x1, x2, h = 1.0, 0.0, 1e-5
        for _ in range(300000):
            sign = np.sign(x1)
            x1, x2 = x1 + h * (-k1 * np.sqrt(abs(x1)) * sign + x2), x2 + h * (-k2 * sign + d2 * sign)
        finals[k2] = abs(x1)
    assert finals[d2 / 2] > 10.0 and finals[admitted] < 1e-4, finals

"""Structural invariants of the rigid-body dynamics, independent of any reference implementation.

* M(q) is symmetric positive definite.
* Ṁ − 2C is skew-symmetric, with C the Christoffel-symbol Coriolis matrix (the passivity property
  every energy-based controller relies on).
* h(q, q̇) = C(q, q̇) q̇ is purely quadratic in q̇.
* Power balance dE/dt = q̇ᵀτ along the forward dynamics, with E = ½ q̇ᵀ M q̇ + U(q).
* With τ = 0 and no friction, E is conserved by a long RK4 run (bounded by the integrator's
  truncation error); with joint friction E decreases, by exactly the work friction does.

Shapes: B batch, n joints; q, q̇, τ: (B, n); M, Ṁ, C: (B, n, n); E: (B,).
"""

from __future__ import annotations

import math

import pytest
import torch
from conftest import PAPER_Q0, batch_sizes, robots

from neurosmc.robot import JointFriction, RigidBodyRobot
from neurosmc.simulation import Plant
from neurosmc.simulation.integrators import rk4_step


def _state(n: int, batch: int, seed: int, speed: float = 1.0) -> tuple[torch.Tensor, torch.Tensor]:
    """q ~ U[-π, π], q̇ ~ N(0, speed²): each (batch, n) float64."""
    g = torch.Generator().manual_seed(seed)
    q = (torch.rand(batch, n, generator=g, dtype=torch.float64) * 2 - 1) * math.pi
    qd = torch.randn(batch, n, generator=g, dtype=torch.float64) * speed
    return q, qd


def _coriolis_matrix(robot: RigidBodyRobot, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
    """Christoffel C(q, q̇): (B, n, n) as ½ ∂h/∂q̇ with h = bias − gravity (B, n).

    h_i = Σ_jk Γ_ijk q̇_j q̇_k with Γ_ijk = Γ_ikj, so ∂h_i/∂q̇_j = 2 Σ_k Γ_ijk q̇_k = 2 C_ij. Samples are
    independent, so the Jacobian of the batch sum gives every sample's own Jacobian at once.
    """
    gravity = robot.gravity(q)

    def summed(v: torch.Tensor) -> torch.Tensor:  # (B, n) -> (n,)
        return (robot.bias_forces(q, v) - gravity).sum(0)

    jac = torch.autograd.functional.jacobian(summed, qd)  # (n, B, n): [i, b, j] = ∂h[b, i]/∂q̇[b, j]
    return 0.5 * jac.permute(1, 0, 2)


def _mass_matrix_rate(robot: RigidBodyRobot, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
    """Ṁ = d/dt M(q + t q̇) at t = 0: (B, n, n), by forward-mode differentiation."""
    _, mdot = torch.func.jvp(robot.mass_matrix, (q,), (qd,))
    return mdot


@robots
@batch_sizes
def test_mass_matrix_symmetric_positive_definite(robot, batch):
    q, _ = _state(robot.n_joints, batch, seed=11 + batch)
    M = robot.mass_matrix(q)
    assert M.shape == (batch, robot.n_joints, robot.n_joints)
    torch.testing.assert_close(M, M.transpose(-1, -2), rtol=0, atol=1e-14)
    eig = torch.linalg.eigvalsh(M)  # (B, n), ascending
    assert (eig[:, 0] > 0).all(), f"M(q) not positive definite: smallest eigenvalues {eig[:, 0]}"
    # a kinetic energy ½ q̇ᵀ M q̇ > 0 for every non-zero q̇, consistent with the eigenvalues
    _, qd = _state(robot.n_joints, batch, seed=99 + batch)
    kinetic = robot.kinetic_energy(q, qd)
    assert kinetic.shape == (batch,)
    assert (kinetic >= 0.5 * eig[:, 0] * (qd * qd).sum(-1) * (1 - 1e-12)).all()


@robots
@batch_sizes
def test_mdot_minus_two_c_is_skew(robot, batch):
    n = robot.n_joints
    q, qd = _state(n, batch, seed=23 + batch)
    mdot = _mass_matrix_rate(robot, q, qd)
    coriolis = _coriolis_matrix(robot, q, qd)
    assert mdot.shape == coriolis.shape == (batch, n, n)
    n_mat = mdot - 2 * coriolis
    # teeth: N is far from zero, so a skew check on it is not vacuous
    assert (n_mat.flatten(1).abs().amax(-1) > 1e-2).all(), n_mat.flatten(1).abs().amax(-1)
    torch.testing.assert_close(n_mat + n_mat.transpose(-1, -2), torch.zeros_like(n_mat), rtol=0, atol=1e-9)
    g = torch.Generator().manual_seed(7)
    x = torch.randn(batch, 5, n, generator=g, dtype=torch.float64)  # 5 random vectors per sample
    quad = torch.einsum("bki,bij,bkj->bk", x, n_mat, x)
    torch.testing.assert_close(quad, torch.zeros_like(quad), rtol=0, atol=1e-9)


@robots
@batch_sizes
def test_velocity_terms_are_quadratic(robot, batch):
    """h(q, q̇) = C(q, q̇) q̇ and h(q, s q̇) = s² h(q, q̇): no term linear in q̇ (friction is not in here)."""
    q, qd = _state(robot.n_joints, batch, seed=31 + batch)
    h = robot.bias_forces(q, qd) - robot.gravity(q)
    assert h.abs().max() > 1e-2
    coriolis = _coriolis_matrix(robot, q, qd)
    torch.testing.assert_close((coriolis @ qd[..., None])[..., 0], h, rtol=1e-12, atol=1e-11)
    h3 = robot.bias_forces(q, -3.0 * qd) - robot.gravity(q)
    torch.testing.assert_close(h3, 9.0 * h, rtol=1e-12, atol=1e-10)


@robots
@batch_sizes
def test_power_balance(robot, batch):
    """dE/dt = q̇ᵀτ along q̈ = FD(q, q̇, τ): links the energy functions, gravity and forward dynamics."""
    n = robot.n_joints
    q, qd = _state(n, batch, seed=41 + batch)
    tau = torch.randn(batch, n, generator=torch.Generator().manual_seed(5), dtype=torch.float64) * 3.0
    qdd = robot.forward_dynamics(q, qd, tau)

    def energy(qq: torch.Tensor, vv: torch.Tensor) -> torch.Tensor:
        return robot.kinetic_energy(qq, vv) + robot.potential_energy(qq)

    _, edot = torch.func.jvp(energy, (q, qd), (qd, qdd))  # (B,)
    power = (qd * tau).sum(-1)
    assert edot.shape == power.shape == (batch,)
    torch.testing.assert_close(edot, power, rtol=1e-10, atol=1e-10)
    # teeth: without τ the rate vanishes, but gravity alone makes the two energy parts exchange
    qdd0 = robot.forward_dynamics(q, qd, torch.zeros_like(tau))
    _, kdot = torch.func.jvp(robot.kinetic_energy, (q, qd), (qd, qdd0))
    assert (kdot.abs() > 1e-3).all(), kdot


def _energy(robot: RigidBodyRobot, q: torch.Tensor, qd: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    kinetic = robot.kinetic_energy(q, qd)
    return kinetic + robot.potential_energy(q), kinetic


def _initial_states() -> tuple[torch.Tensor, torch.Tensor]:
    """Batch of 3: the paper's q0 and two random configurations, q̇ ~ U[-0.5, 0.5] rad/s. (3, 3) each."""
    g = torch.Generator().manual_seed(2024)
    q = torch.cat(
        [
            torch.tensor([PAPER_Q0], dtype=torch.float64),
            (torch.rand(2, 3, generator=g, dtype=torch.float64) * 2 - 1) * math.pi,
        ]
    )
    qd = (torch.rand(3, 3, generator=g, dtype=torch.float64) * 2 - 1) * 0.5
    return q, qd


# Measured on the reference machine (float64, 10 s, dt = 1 ms): max |E(t) − E(0)| ≈ 1.5e-6 J on a
# total |E(0)| ≈ 280–300 J (potential energy, zero at the world origin) while up to ~100 J swap
# between kinetic and potential energy. Normalised as below that is ≈ 5e-9 (datum |E(0)| + K_max)
# and ≈ 1.5e-8 (K_max alone, independent of the potential's datum). RK4's energy error grows like
# dt⁴ per unit time, so round-off is not what sets it; the bounds leave a 10x margin.
ENERGY_DRIFT_BOUND = 5e-8  # relative to |E(0)| + max kinetic energy
ENERGY_DRIFT_BOUND_KINETIC = 1.5e-7  # relative to the max kinetic energy over the run


@pytest.mark.slow
def test_energy_conserved_without_friction(paper_arm):
    robot = paper_arm
    dt, steps, every = 1e-3, 4_000, 10  # 4 s: the arm falls and swings through several exchanges
    q, qd = _initial_states()
    tau = torch.zeros_like(q)

    def accel(qq: torch.Tensor, vv: torch.Tensor) -> torch.Tensor:
        return robot.forward_dynamics(qq, vv, tau)

    with torch.inference_mode():
        e0, k0 = _energy(robot, q, qd)
        drift = torch.zeros_like(e0)  # (3,) max |E(t) − E(0)|
        k_max = k0.clone()
        for step in range(1, steps + 1):
            q, qd = rk4_step(accel, q, qd, dt)
            if step % every == 0:
                e, k = _energy(robot, q, qd)
                drift = torch.maximum(drift, (e - e0).abs())
                k_max = torch.maximum(k_max, k)
    assert torch.isfinite(q).all() and torch.isfinite(qd).all()
    # teeth: the arm really falls and swings, so potential and kinetic energy are exchanged
    assert (k_max > 20 * k0).all() and (k_max > 1.0).all(), k_max
    relative = drift / (e0.abs() + k_max)
    relative_kinetic = drift / k_max
    print(
        f"energy drift over {steps * dt:g} s (RK4, dt = 1 ms, tau = 0, 3 states): "
        f"max |dE| = {drift.max().item():.3g} J, "
        f"relative to |E0| + K_max = {relative.max().item():.3g}, "
        f"relative to K_max = {relative_kinetic.max().item():.3g} "
        f"(|E0| = {e0.abs().min().item():.0f}..{e0.abs().max().item():.0f} J, "
        f"K_max = {k_max.min().item():.1f}..{k_max.max().item():.1f} J)"
    )
    assert (relative < ENERGY_DRIFT_BOUND).all(), relative
    assert (relative_kinetic < ENERGY_DRIFT_BOUND_KINETIC).all(), relative_kinetic


def _friction_run(robot, friction, steps, dt=1e-3):
    """RK4 with τ = 0 through the Plant; returns energies (steps + 1, B) and the friction work (B,)."""
    plant = Plant(robot, friction)
    q, qd = _initial_states()
    q, qd = q[1:], qd[1:] * 4.0  # (2, 3): moving fast enough for the friction to matter
    tau = torch.zeros_like(q)

    def accel(qq, vv):
        return plant.acceleration(qq, vv, tau)

    energies = [_energy(robot, q, qd)[0]]
    power = [(qd * friction(q, qd)).sum(-1)]  # dissipated power q̇ᵀ f ≥ 0: (B,)
    with torch.inference_mode():
        for _ in range(steps):
            q, qd = rk4_step(accel, q, qd, dt)
            energies.append(_energy(robot, q, qd)[0])
            power.append((qd * friction(q, qd)).sum(-1))
    power = torch.stack(power)
    work = (dt * (power[1:] + power[:-1]) / 2).sum(0)  # trapezoid rule
    return torch.stack(energies), work


def test_energy_decreases_with_friction(paper_arm):
    energies, _ = _friction_run(paper_arm, JointFriction(k1=2.0, k2=1.0), steps=300)
    step_change = energies[1:] - energies[:-1]  # (300, 2)
    assert (step_change < 1e-9).all(), f"energy increased by {step_change.max().item():.3g} J in one step"
    loss = energies[0] - energies[-1]
    assert (loss > 1.0).all(), f"friction dissipated only {loss} J in 0.3 s"


def test_energy_loss_equals_friction_work(paper_arm):
    """Viscous friction only (smooth): E(0) − E(T) = ∫ q̇ᵀ f dt to the accuracy of the trapezoid rule.

    Measured: about 5 J and 14 J lost in 0.3 s, agreeing with the integrated work to ~4e-6 relative
    (the trapezoid rule's O(dt²) error); the bound leaves ~10x.
    """
    energies, work = _friction_run(paper_arm, JointFriction(k1=2.0, k2=0.0), steps=300)
    loss = energies[0] - energies[-1]
    assert (work > 1.0).all(), work
    torch.testing.assert_close(loss, work, rtol=5e-5, atol=0.0)

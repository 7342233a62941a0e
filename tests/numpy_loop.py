"""An independent closed loop for the tests: the plant is Pinocchio's ABA, everything else NumPy,
one seed at a time, written from the equations (none of neurosmc's code runs in it).

plant: q̈ = ABA(q, q̇, τ − f(q̇)), f = sgn(q̇)(k1 |q̇| + k2) (eq. 41), RK4 over the control period in
``substeps`` steps with τ held; ``controller(k, e, ed, q_d, qd_d, qdd_d, state) -> (tau, state)``
is the law under test, with a per-seed state of its own.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from conftest import PAPER_Q0, oracle

pin = oracle("pinocchio")


def pinocchio_model(urdf: str | Path):
    model = pin.buildModelFromUrdf(str(urdf))
    return model, model.createData()


def friction(qd: np.ndarray, k1: float = 1.0, k2: float = 1.0) -> np.ndarray:
    """Eq. (41) in q̇: viscous plus Coulomb."""
    return np.sign(qd) * (k1 * np.abs(qd) + k2)


def closed_loop(urdf, q0, q_d, qd_d, qdd_d, controller, state, dt=1e-3, substeps=2, k1=1.0, k2=1.0, qd0=None,
                friction_with_state=None, lag=None, external=None):
    """One seed over len(q_d) samples from (q0, qd0 or 0): returns (errors e: (T, n), torques: (T, n),
    final q, final q̇, final state[, final friction state]). q_d, qd_d, qdd_d: (T, n) NumPy arrays;
    state: the controller's initial state. ``friction_with_state``: (f(qd, z) -> (torque, ż), z0) in
    place of eq. (41), z integrated with the arm by the same RK4. ``lag``: a motor lag's time
    constants (n,): the torque τ acts through τ_a, T τ̇_a = τ − τ_a from τ_a = 0, integrated with the
    arm by the same RK4 (then the final τ_a comes last). ``external``: k -> (n,) a torque on the arm
    at sample k, held over the sample and added after the lag."""
    model, data = pinocchio_model(urdf)
    q = np.array(q0, dtype=np.float64)
    qd = np.zeros(len(q0)) if qd0 is None else np.array(qd0, dtype=np.float64)
    model_f, z = (None, np.zeros(0)) if friction_with_state is None else friction_with_state
    n = len(q)
    z = np.concatenate([z, np.zeros(n)]) if lag is not None else z  # the applied torque after the friction's state
    h = dt / substeps

    load = np.zeros(n)

    def rates(q, qd, z, tau):
        if lag is not None:  # the applied torque is the lag's state
            z, applied = z[:-n], z[-n:]
            lag_rate = (tau - applied) / lag
            tau = applied
        tau = tau + load
        if model_f is None:
            out = pin.aba(model, data, q, qd, tau - friction(qd, k1, k2)).copy(), z * 0
        else:
            torque, z_rate = model_f(qd, z)
            out = pin.aba(model, data, q, qd, tau - torque).copy(), z_rate
        return out if lag is None else (out[0], np.concatenate([out[1], lag_rate]))

    errors, torques = [], []
    for k in range(len(q_d)):
        e, ed = q_d[k] - q, qd_d[k] - qd
        tau, state = controller(k, e, ed, q_d[k], qd_d[k], qdd_d[k], state)
        load[:] = 0.0 if external is None else external(k)
        errors.append(e)
        torques.append(tau)
        for _ in range(substeps):  # classical RK4 on (q, q̇, z), τ held
            a1, g1 = rates(q, qd, z, tau)
            v2, z2 = qd + 0.5 * h * a1, z + 0.5 * h * g1
            a2, g2 = rates(q + 0.5 * h * qd, v2, z2, tau)
            v3, z3 = qd + 0.5 * h * a2, z + 0.5 * h * g2
            a3, g3 = rates(q + 0.5 * h * v2, v3, z3, tau)
            v4, z4 = qd + h * a3, z + h * g3
            a4, g4 = rates(q + h * v3, v4, z4, tau)
            q, qd, z = (q + h / 6 * (qd + 2 * v2 + 2 * v3 + v4), qd + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4),
                        z + h / 6 * (g1 + 2 * g2 + 2 * g3 + g4))
    out = (np.array(errors), np.array(torques), q, qd, state)
    if lag is not None:
        z, applied = z[:-n], z[-n:]
    out = out if friction_with_state is None else (*out, z)
    return out if lag is None else (*out, applied)


def moving_starts(batch: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(q0, q̇0), (B, 3) each: the paper's q0 off by each seed's own offset, and moving. No joint's
    velocity is then exactly zero in an integrator's stage, where the Coulomb friction's sign would
    turn on round-off (a joint without a gravity load and no torque)."""
    offsets = torch.linspace(-0.02, 0.03, batch, dtype=torch.float64)[:, None] * torch.tensor([1.0, -0.5, 0.8])
    velocities = torch.linspace(0.05, 0.1, batch, dtype=torch.float64)[:, None] * torch.tensor([1.0, -1.0, 0.5])
    return torch.tensor(PAPER_Q0, dtype=torch.float64) + offsets, velocities

"""The dynamics of a serial chain as linear in its inertial parameters: Y(q, q̇, v, a) θ =
M(q) a + C(q, q̇) v + G(q), for any chain of revolute joints (what Slotine–Li adaptive control
needs; Slotine & Li, IJRR 6(3), 1987).

θ holds each body's 10 parameters in its own frame, about the frame's origin (the joint's):
φ_i = (m, m c_x, m c_y, m c_z, I_xx, I_xy, I_xz, I_yy, I_yz, I_zz), I the rotational inertia about
the origin (I_com + m (|c|² 1 − c cᵀ)); θ = (φ_1, ..., φ_n), 10 n entries.

Written in the world-frame spatial algebra of :mod:`neurosmc.robot.unrolled`: body i's world-frame
inertia about the world origin is linear in φ_i (m; h = m o + R h_b; I = R I_o Rᵀ + m(|o|² 1 − o oᵀ)
+ 2 (o·R h_b) 1 − o (R h_b)ᵀ − (R h_b) oᵀ, o and R the body's origin and rotation), so its force
I a_i + v_i ×* I v_i is linear in φ_i, and joint j's torque is s_jᵀ Σ_{i ≥ j} f_i (world frame: no
transforms between bodies). Hence Y_j,(i, k) = s_jᵀ f_i(e_k) for i ≥ j, 0 otherwise. C is the
Christoffel-symbol matrix (Ṁ − 2C skew), by the polarisation of the bias b(q, w) = C(q, w) w + G(q):
C(q, q̇) v = [b(q, q̇ + v) − b(q, q̇ − v)] / 4, so
Y(q, q̇, v, a) = Y_N(q, 0, a) + [Y_N(q, q̇ + v, 0) − Y_N(q, q̇ − v, 0)]₍no gravity₎ / 4,
Y_N(q, w, a) the Newton–Euler regressor of M a + C(q, w) w (+ G with gravity).

Shapes: q, qd, v, a: (B, n) -> Y: (B, n, 10 n); θ: (10 n,).
"""

from __future__ import annotations

import torch

from neurosmc.robot import unrolled
from neurosmc.robot.chain_model import ChainModel
from neurosmc.robot.unrolled import (
    _apply_inertia,
    _cross_force,
    _cross_motion,
    _kinematics,
    _sadd,
    _sdot,
    add,
    cross,
    dot,
    model_constants,
    mul,
    scale,
    sub,
)

PER_BODY = 10  # m, m c (3), I about the origin (xx, xy, xz, yy, yz, zz)
_INERTIA_ENTRIES = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def inertial_parameters(model: ChainModel) -> torch.Tensor:
    """θ of ``model`` (its URDF's bodies): (10 n,) in the order of the module docstring."""
    if model.mass.dim() != 1:
        raise ValueError("the inertial parameters are those of one arm, without per-seed payloads")
    rows = []
    eye = torch.eye(3, dtype=model.mass.dtype, device=model.mass.device)
    for i in range(model.n_joints):
        m, c, inertia = model.mass[i], model.com[i], model.inertia_com[i]
        about_origin = inertia + m * (c.dot(c) * eye - torch.outer(c, c))
        rows.append(torch.cat([m.reshape(1), m * c, torch.stack([about_origin[r, k] for r, k in _INERTIA_ENTRIES])]))
    return torch.cat(rows)


def _basis_inertia(k: int, rotation, origin) -> tuple:
    """The world-frame (m, h, I about the world origin) of parameter k of a body (the others 0)."""
    zero = [0.0, 0.0, 0.0]
    if k == 0:  # m: a point mass at the body's origin
        oo = dot(origin, origin)
        inertia = [[sub(oo if r == c else 0.0, mul(origin[r], origin[c])) for c in range(3)] for r in range(3)]
        return 1.0, list(origin), inertia
    if k <= 3:  # one component of the first moment h_b about the origin, rotated: h' = R e
        h = [rotation[r][k - 1] for r in range(3)]
        oh = dot(origin, h)
        inertia = [[sub(add(oh, oh) if r == c else 0.0, add(mul(origin[r], h[c]), mul(h[r], origin[c])))
                    for c in range(3)] for r in range(3)]
        return 0.0, h, inertia
    r0, c0 = _INERTIA_ENTRIES[k - 4]  # a symmetric unit entry E of I_o, rotated: R E Rᵀ
    a, b = [rotation[r][r0] for r in range(3)], [rotation[r][c0] for r in range(3)]
    if r0 == c0:
        inertia = [[mul(a[r], a[c]) for c in range(3)] for r in range(3)]
    else:
        inertia = [[add(mul(a[r], b[c]), mul(b[r], a[c])) for c in range(3)] for r in range(3)]
    return 0.0, zero, inertia


def _newton_euler_rows(m, q: list, qd: list, qdd: list, gravity: bool) -> list:
    """Y_N(q, q̇, q̈): n rows of 10 n scalars (M q̈ + C(q, q̇) q̇, + G with ``gravity``)."""
    rotations: list = []
    axes, origins, _, _, _ = _kinematics(m, q, rotations)
    subspace = [(axes[i], cross(origins[i], axes[i])) for i in range(m.n)]
    velocity = ([0.0] * 3, [0.0] * 3)
    acc = m.base_acceleration if gravity else ([0.0] * 3, [0.0] * 3)
    rows = [[0.0] * (PER_BODY * m.n) for _ in range(m.n)]
    for i in range(m.n):
        joint_velocity = (scale(qd[i], subspace[i][0]), scale(qd[i], subspace[i][1]))
        velocity = _sadd(velocity, joint_velocity)
        acc = _sadd(_sadd(acc, _cross_motion(velocity, joint_velocity)),
                    (scale(qdd[i], subspace[i][0]), scale(qdd[i], subspace[i][1])))
        for k in range(PER_BODY):
            mass, h, inertia = _basis_inertia(k, rotations[i], origins[i])
            momentum = _apply_inertia(mass, h, inertia, velocity)
            force = _sadd(_apply_inertia(mass, h, inertia, acc), _cross_force(velocity, momentum))
            for j in range(i + 1):  # joint j carries the forces of bodies j .. n − 1
                rows[j][PER_BODY * i + k] = _sdot(subspace[j], force)
    return rows


def regressor(model: ChainModel, q: torch.Tensor, qd: torch.Tensor, v: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
    """Y(q, q̇, v, a) with Y θ = M(q) a + C(q, q̇) v + G(q), C the Christoffel-symbol matrix:
    (B, n, 10 n). q, qd, v, a: (B, n)."""
    m = model_constants(model)
    columns = unrolled._columns
    q_, qd_, v_, a_ = (columns(x) for x in (q, qd, v, a))
    zeros = [0.0] * m.n
    inertial = _newton_euler_rows(m, q_, zeros, a_, gravity=True)  # M a + G
    plus = _newton_euler_rows(m, q_, [add(x, y) for x, y in zip(qd_, v_, strict=True)], zeros, gravity=False)
    minus = _newton_euler_rows(m, q_, [sub(x, y) for x, y in zip(qd_, v_, strict=True)], zeros, gravity=False)
    rows = [[add(inertial[j][p], mul(0.25, sub(plus[j][p], minus[j][p]))) for p in range(len(inertial[j]))]
            for j in range(m.n)]
    return torch.stack([unrolled._as_tensor(row, q) for row in rows], -2)

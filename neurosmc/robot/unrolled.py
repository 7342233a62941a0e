"""The world-frame dynamics of :mod:`neurosmc.robot.dynamics`, written entry by entry.

The same algorithms on the same :class:`ChainModel` (forward kinematics, the composite rigid body
algorithm, recursive Newton–Euler and a Cholesky solve), for any serial revolute chain, with every
small dimension (links, Cartesian components, 6-vector entries) unrolled in Python. Each value is
a Python float (a model constant, or a state for one seed without torch) or a tensor of shape (B,):
the whole evaluation is a sequence of elementwise operations on (B,) tensors, which
``torch.compile`` fuses into one loop over the batch, vectorised, with every intermediate in
registers. Constants stay Python floats, so exact zeros and ones of the model (joint axes,
placements, symmetric inertias) drop out of the arithmetic: the
structure of a particular arm is exploited without deriving anything by hand.

:mod:`neurosmc.robot.dynamics` stays the reference. Both are checked against Pinocchio, and a
closed-loop run on this one (the fast path: compiled by ``torch.compile``, or run symbolically into
the fused loop's generated kernel) equals the eager one to 1e-12.

Shapes: q, qd, tau: (B, n) at the public functions; inside, a vector is a list of 3 scalars, a
3×3 matrix a list of 3 rows, a spatial 6-vector a pair of 3-vectors (angular, linear).
"""

from __future__ import annotations

import dataclasses
import math

import torch

from neurosmc.robot.chain_model import ChainModel

Scalar = float | torch.Tensor
Vec = list  # [Scalar] * 3
Mat = list  # [[Scalar] * 3] * 3


# --- scalar arithmetic that folds model constants ------------------------------------------------


def _is(x: Scalar, value: float) -> bool:
    return isinstance(x, float) and x == value


def add(a: Scalar, b: Scalar) -> Scalar:
    if _is(a, 0.0):
        return b
    if _is(b, 0.0):
        return a
    return a + b


def sub(a: Scalar, b: Scalar) -> Scalar:
    if _is(b, 0.0):
        return a
    if _is(a, 0.0):
        return -b
    return a - b


def mul(a: Scalar, b: Scalar) -> Scalar:
    if _is(a, 0.0) or _is(b, 0.0):
        return 0.0
    if _is(a, 1.0):
        return b
    if _is(b, 1.0):
        return a
    if _is(a, -1.0):
        return -b
    if _is(b, -1.0):
        return -a
    return a * b


def sin(x: Scalar) -> Scalar:
    """math.sin for floats (one seed without torch), the value's own .sin() otherwise."""
    return math.sin(x) if isinstance(x, float) else x.sin()


def cos(x: Scalar) -> Scalar:
    return math.cos(x) if isinstance(x, float) else x.cos()


def sqrt(x: Scalar) -> Scalar:
    return math.sqrt(x) if isinstance(x, float) else x.sqrt()


def total(terms) -> Scalar:
    out: Scalar = 0.0
    for t in terms:
        out = add(out, t)
    return out


def dot(a: Vec, b: Vec) -> Scalar:
    return total(mul(x, y) for x, y in zip(a, b, strict=True))


def vadd(a: Vec, b: Vec) -> Vec:
    return [add(x, y) for x, y in zip(a, b, strict=True)]


def vsub(a: Vec, b: Vec) -> Vec:
    return [sub(x, y) for x, y in zip(a, b, strict=True)]


def scale(s: Scalar, a: Vec) -> Vec:
    return [mul(s, x) for x in a]


def cross(a: Vec, b: Vec) -> Vec:
    return [
        sub(mul(a[1], b[2]), mul(a[2], b[1])),
        sub(mul(a[2], b[0]), mul(a[0], b[2])),
        sub(mul(a[0], b[1]), mul(a[1], b[0])),
    ]


def matvec(m: Mat, v: Vec) -> Vec:
    return [dot(row, v) for row in m]


def matmul(a: Mat, b: Mat) -> Mat:
    return [[total(mul(a[i][k], b[k][j]) for k in range(3)) for j in range(3)] for i in range(3)]


def column(m: Mat, j: int) -> Vec:
    return [m[i][j] for i in range(3)]


# --- model constants -----------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class UnrolledModel:
    """The constants of a :class:`ChainModel` as Python floats (per-seed inertial parameters as
    (B,) tensors), ready for the entry-by-entry algorithms."""

    n: int
    placement: list  # n × Mat: P, P K, P K² of the joint rotation (Rodrigues)
    linear: list
    quadratic: list
    body_vectors: list  # n × [axis, com, following] in body frames, each Vec
    principal_axes: list  # n × Mat (columns are the principal axes), body frame
    principal_moments: list  # n × Vec
    mass: list  # n × Scalar
    base_position: Vec
    base_acceleration: tuple[Vec, Vec]
    ee_body: int
    ee_position: Vec


def _per_seed(t: torch.Tensor, batch_dims: int):
    """Nested lists of (B,) tensors for a tensor with a leading batch dim; floats otherwise."""
    if batch_dims == 0:
        return t.tolist()
    moved = t.movedim(0, -1).contiguous()  # batch last
    if moved.dim() == 1:
        return moved
    return [_per_seed_rows(row) for row in moved.unbind(0)]


def _per_seed_rows(t: torch.Tensor):
    if t.dim() == 1:
        return t
    return [_per_seed_rows(row) for row in t.unbind(0)]


def model_constants(model: ChainModel) -> UnrolledModel:
    """The model's constants, built once per model (kept on the model, like its cached properties)."""
    cached = model.__dict__.get("_unrolled_constants")
    if cached is None:
        cached = model.__dict__["_unrolled_constants"] = _build_constants(model)
    return cached


def _build_constants(model: ChainModel) -> UnrolledModel:
    placement, linear, quadratic = model.joint_motion_terms
    per_seed = model.mass.dim() == 2
    vectors = model.body_vectors  # (..., n, 3, 6)
    moments = model.principal_moments  # (..., n, 3)
    if per_seed:
        vec = _per_seed(vectors, 1)  # [n][3][6] of (B,)
        mom = _per_seed(moments, 1)
        mass = _per_seed(model.mass, 1)
    else:
        vec, mom, mass = vectors.tolist(), moments.tolist(), model.mass.tolist()
    n = model.n_joints
    body_vectors = [[[vec[i][r][c] for r in range(3)] for c in range(3)] for i in range(n)]
    axes = [[[vec[i][r][3 + c] for c in range(3)] for r in range(3)] for i in range(n)]
    gravity = model.gravity.tolist()
    return UnrolledModel(
        n=n, placement=(placement + quadratic).tolist(), linear=linear.tolist(), quadratic=quadratic.tolist(),
        body_vectors=body_vectors, principal_axes=axes, principal_moments=[list(m) for m in mom],
        mass=list(mass), base_position=model.base_position.tolist(),
        base_acceleration=([0.0, 0.0, 0.0], [-g for g in gravity]), ee_body=model.ee_body,
        ee_position=model.ee_position.tolist(),
    )


# --- the algorithms -------------------------------------------------------------------------------


def _kinematics(m: UnrolledModel, q: list, rotations: list | None = None):
    """Joint axes z_i, origins p_i, centres of mass c_i (world), principal axes (world) and the
    end effector. q: n × (B,). ``rotations``: a list the bodies' rotations (world from body) are
    appended to, when given."""
    rotation = None
    axes, origins, coms, principal = [], [], [], []
    origin = list(m.base_position)
    end_effector = None
    for i in range(m.n):
        s, c = sin(q[i]), cos(q[i])
        # the joint's rotation in its parent body, (P + P K²) + sin q P K − cos q P K² (Rodrigues)
        local = [[sub(add(m.placement[i][r][k], mul(s, m.linear[i][r][k])), mul(c, m.quadratic[i][r][k]))
                  for k in range(3)] for r in range(3)]
        rotation = local if rotation is None else matmul(rotation, local)
        if rotations is not None:
            rotations.append(rotation)
        axis_b, com_b, following_b = m.body_vectors[i]
        axes.append(matvec(rotation, axis_b))
        offset = matvec(rotation, com_b)
        origins.append(origin)
        coms.append(vadd(origin, offset))
        principal.append(matmul(rotation, m.principal_axes[i]))
        step = matvec(rotation, following_b)
        if i == m.ee_body:
            end_effector = vadd(origin, step) if i == m.n - 1 else vadd(origin, matvec(rotation, m.ee_position))
        origin = vadd(origin, step)
    return axes, origins, coms, principal, end_effector


def _body_inertias(m: UnrolledModel, coms: list, principal: list):
    """Per body: mass, first moment h = m c and rotational inertia about the world origin."""
    first, rot = [], []
    for i in range(m.n):
        a, d, c, mass = principal[i], m.principal_moments[i], coms[i], m.mass[i]
        ad = [[mul(a[r][k], d[k]) for k in range(3)] for r in range(3)]
        cc = dot(c, c)
        inertia = [[None] * 3 for _ in range(3)]
        for r in range(3):
            for k in range(r, 3):
                about_com = total(mul(ad[r][j], a[k][j]) for j in range(3))
                parallel = sub(cc if r == k else 0.0, mul(c[r], c[k]))
                inertia[r][k] = inertia[k][r] = add(about_com, mul(mass, parallel))
        first.append(scale(mass, c))
        rot.append(inertia)
    return first, rot


def _apply_inertia(mass: Scalar, h: Vec, rot: Mat, motion: tuple[Vec, Vec]) -> tuple[Vec, Vec]:
    """(I ω + h × v, m v − h × ω)."""
    w, v = motion
    return vadd(matvec(rot, w), cross(h, v)), vsub(scale(mass, v), cross(h, w))


def _cross_motion(velocity: tuple[Vec, Vec], motion: tuple[Vec, Vec]) -> tuple[Vec, Vec]:
    w, v = velocity
    return cross(w, motion[0]), vadd(cross(w, motion[1]), cross(v, motion[0]))


def _cross_force(velocity: tuple[Vec, Vec], force: tuple[Vec, Vec]) -> tuple[Vec, Vec]:
    w, v = velocity
    return vadd(cross(w, force[0]), cross(v, force[1])), cross(w, force[1])


def _sadd(a: tuple[Vec, Vec], b: tuple[Vec, Vec]) -> tuple[Vec, Vec]:
    return vadd(a[0], b[0]), vadd(a[1], b[1])


def _sdot(a: tuple[Vec, Vec], b: tuple[Vec, Vec]) -> Scalar:
    return add(dot(a[0], b[0]), dot(a[1], b[1]))


def _mass_matrix(m: UnrolledModel, subspace, first, rot) -> list:
    """Composite rigid body algorithm; M as n × n nested scalars (symmetric)."""
    n = m.n
    comp_m, comp_h, comp_rot = 0.0, [0.0] * 3, [[0.0] * 3 for _ in range(3)]
    forces = [None] * n
    for i in reversed(range(n)):  # composites of bodies i..n-1
        comp_m = add(comp_m, m.mass[i])
        comp_h = vadd(comp_h, first[i])
        comp_rot = [vadd(comp_rot[r], rot[i][r]) for r in range(3)]
        forces[i] = _apply_inertia(comp_m, comp_h, comp_rot, subspace[i])
    mass = [[None] * n for _ in range(n)]
    for i in range(n):
        for j in range(i + 1):
            mass[i][j] = mass[j][i] = _sdot(subspace[j], forces[i])
    return mass


def _bias(m: UnrolledModel, subspace, first, rot, qd: list) -> list:
    """Recursive Newton–Euler with q̈ = 0: C(q, q̇) q̇ + G(q), n scalars."""
    n = m.n
    velocity = ([0.0] * 3, [0.0] * 3)
    acc = m.base_acceleration  # gravity as an upward acceleration of the base
    forces = []
    for i in range(n):
        joint_velocity = (scale(qd[i], subspace[i][0]), scale(qd[i], subspace[i][1]))
        velocity = _sadd(velocity, joint_velocity)
        acc = _sadd(acc, _cross_motion(velocity, joint_velocity))
        momentum = _apply_inertia(m.mass[i], first[i], rot[i], velocity)
        forces.append(_sadd(_apply_inertia(m.mass[i], first[i], rot[i], acc), _cross_force(velocity, momentum)))
    tau = [None] * n
    transmitted = ([0.0] * 3, [0.0] * 3)
    for i in reversed(range(n)):
        transmitted = _sadd(transmitted, forces[i])
        tau[i] = _sdot(subspace[i], transmitted)
    return tau


def cholesky_solve(mass: list, rhs: list) -> list:
    """x solving M x = rhs, M symmetric positive definite as n × n nested scalars: the square-root
    free Cholesky M = L D Lᵀ (L unit lower triangular), forward substitution, scaling by D⁻¹, back
    substitution. One division per pivot (1 / D_j) and no square roots: divisions and roots are
    the slowest vector operations. Nothing raises; a seed with a non-finite M or rhs gets a
    non-finite x. A seed whose M is not positive definite (impossible for the composite rigid body
    M of positive masses and inertias) gets a finite but meaningless x: with no square root there
    is nothing to fail, so such a seed is caught only by the divergence check."""
    n = len(rhs)
    low = [[0.0] * n for _ in range(n)]
    pivots, inverse_pivot = [0.0] * n, [0.0] * n
    scaled = [[0.0] * n for _ in range(n)]  # L_jk D_k, reused by the later rows
    for j in range(n):
        for k in range(j):
            scaled[j][k] = mul(low[j][k], pivots[k])
        pivots[j] = sub(mass[j][j], total(mul(low[j][k], scaled[j][k]) for k in range(j)))
        inverse_pivot[j] = 1.0 / pivots[j]
        for i in range(j + 1, n):
            low[i][j] = mul(sub(mass[i][j], total(mul(low[i][k], scaled[j][k]) for k in range(j))), inverse_pivot[j])
    y = []
    for i in range(n):
        y.append(sub(rhs[i], total(mul(low[i][k], y[k]) for k in range(i))))
    x = [0.0] * n
    for i in reversed(range(n)):
        x[i] = sub(mul(y[i], inverse_pivot[i]), total(mul(low[k][i], x[k]) for k in range(i + 1, n)))
    return x


def _terms(model: ChainModel, q: list):
    return _terms_of(model_constants(model), q)


def _terms_of(m: UnrolledModel, q: list):
    axes, origins, coms, principal, end_effector = _kinematics(m, q)
    subspace = [(axes[i], cross(origins[i], axes[i])) for i in range(m.n)]
    first, rot = _body_inertias(m, coms, principal)
    return m, subspace, first, rot, end_effector


def forward_dynamics_rows(model: ChainModel, q: list, qd: list, tau: list) -> list:
    """q̈ from n scalars each of q, q̇ and τ (floats or (B,) tensors): n scalars."""
    return forward_dynamics_of(model_constants(model), q, qd, tau)


def forward_dynamics_of(m: UnrolledModel, q: list, qd: list, tau: list) -> list:
    """As :func:`forward_dynamics_rows`, on given constants (for instance symbolic ones)."""
    return forward_dynamics_and_end_effector_of(m, q, qd, tau)[0]


def forward_dynamics_and_end_effector_of(m: UnrolledModel, q: list, qd: list, tau: list) -> tuple[list, Vec]:
    """q̈ (n scalars) and the end-effector position at q (3 scalars), from one pass of kinematics."""
    m, subspace, first, rot, end_effector = _terms_of(m, q)
    mass = _mass_matrix(m, subspace, first, rot)
    bias = _bias(m, subspace, first, rot, qd)
    return cholesky_solve(mass, [sub(t, b) for t, b in zip(tau, bias, strict=True)]), end_effector


def _coriolis(m: UnrolledModel, subspace, first, rot, qd: list, y: list) -> list:
    """C(q, q̇) y, C the Christoffel-symbol matrix (for which Ṁ − 2C is skew): the polarisation
    of the bias b(q, v) = C(q, v) v + G(q), quadratic in v: [b(q, q̇ + y) − b(q, q̇ − y)] / 4."""
    plus = _bias(m, subspace, first, rot, [add(a, b) for a, b in zip(qd, y, strict=True)])
    minus = _bias(m, subspace, first, rot, [sub(a, b) for a, b in zip(qd, y, strict=True)])
    return [mul(0.25, sub(a, b)) for a, b in zip(plus, minus, strict=True)]


def mass_matrix_and_coriolis_of(m: UnrolledModel, q: list, qd: list, y: list) -> tuple[list, list]:
    """M(q) (n × n scalars) and C(q, q̇) y (n scalars) from one pass of kinematics."""
    m, subspace, first, rot, _ = _terms_of(m, q)
    return _mass_matrix(m, subspace, first, rot), _coriolis(m, subspace, first, rot, qd, y)


def forward_dynamics_mass_and_coriolis_of(m: UnrolledModel, q: list, qd: list, tau: list,
                                          y: list) -> tuple[list, Vec, list, list]:
    """q̈, the end effector, M(q) and C(q, q̇) y (as :func:`forward_dynamics_and_end_effector_of`
    and :func:`mass_matrix_and_coriolis_of`) from one pass of kinematics and one mass matrix."""
    m, subspace, first, rot, end_effector = _terms_of(m, q)
    mass = _mass_matrix(m, subspace, first, rot)
    bias = _bias(m, subspace, first, rot, qd)
    accel = cholesky_solve(mass, [sub(t, b) for t, b in zip(tau, bias, strict=True)])
    return accel, end_effector, mass, _coriolis(m, subspace, first, rot, qd, y)


def end_effector_of(m: UnrolledModel, q: list) -> Vec:
    """The end-effector position from n scalars of q, on given constants: 3 scalars."""
    return _kinematics(m, q)[-1]


def _columns(x: torch.Tensor) -> list:
    return list(x.unbind(-1))


def _as_tensor(values: list, like: torch.Tensor) -> torch.Tensor:
    """n scalars (floats or (B,) tensors) -> (B, n)."""
    return torch.stack([v if isinstance(v, torch.Tensor) else torch.full_like(like[..., 0], v) for v in values], -1)


def mass_matrix(model: ChainModel, q: torch.Tensor) -> torch.Tensor:
    """M(q): (B, n, n). q: (B, n)."""
    m, subspace, first, rot, _ = _terms(model, _columns(q))
    rows = _mass_matrix(m, subspace, first, rot)
    return torch.stack([_as_tensor(row, q) for row in rows], -2)


def bias_forces(model: ChainModel, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
    """C(q, q̇) q̇ + G(q): (B, n)."""
    m, subspace, first, rot, _ = _terms(model, _columns(q))
    return _as_tensor(_bias(m, subspace, first, rot, _columns(qd)), q)


def forward_dynamics(model: ChainModel, q: torch.Tensor, qd: torch.Tensor, tau: torch.Tensor) -> torch.Tensor:
    """q̈ solving M(q) q̈ = τ − C(q, q̇) q̇ − G(q). q, qd, tau: (B, n) -> (B, n)."""
    return _as_tensor(forward_dynamics_rows(model, _columns(q), _columns(qd), _columns(tau)), q)


def inverse_mass_times(model: ChainModel, q: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """M(q)⁻¹ y by :func:`cholesky_solve`: (B, n). q, y: (B, n)."""
    m, subspace, first, rot, _ = _terms(model, _columns(q))
    return _as_tensor(cholesky_solve(_mass_matrix(m, subspace, first, rot), _columns(y)), q)


def end_effector_position(model: ChainModel, q: torch.Tensor) -> torch.Tensor:
    """(B, 3)."""
    return _as_tensor(_terms(model, _columns(q))[-1], q)

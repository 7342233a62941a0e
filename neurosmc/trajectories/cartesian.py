"""Cartesian paths mapped to joint references by inverse kinematics (pytorch-kinematics).

A 3-joint arm (a square position Jacobian J):

q_d:   Newton iterations on FK(q) = x_d, continued along the path from a starting configuration so
       the solution stays on that configuration's elbow branch;
q̇_d:  J⁻¹ ẋ_d;
q̈_d:  J⁻¹ (ẍ_d − J̇ q̇_d), with J̇ q̇_d = d²/dε² FK(q + ε q̇_d) at ε = 0, the second
       forward-mode derivative of the forward kinematics along q̇_d (four times cheaper than a
       forward-mode derivative of the Jacobian, and the same to round-off).

A redundant arm (more than 3 joints, ``method="dls"``): damped least squares. q_d is the
configuration reaching x_d that is nearest the start configuration q_0 (in the sense of first-order
optimality: q_0 − q_d has no component in J's null space), found by steps
Δq = Jᵀ(JJᵀ + μ²I)⁻¹ (x_d − FK(q)) + (I − J⁺J)(q_0 − q) continued along the path as above; q̇_d
and q̈_d are its fourth-order central differences on the control grid (the path solved at two
samples beyond each end), consistent with q_d to about 1e-12 and 1e-8.

Either way a path that passes through (or next to) a singular configuration of the arm, where
the position Jacobian loses rank and q̇_d = J⁺ẋ_d grows without bound, is refused: the smallest
singular value of J along the path must stay above ``singular_tolerance`` (m/rad; the paper's arm
on its circle stays above 0.18).
"""

from __future__ import annotations

import functools
import math
from typing import Protocol

import torch

from neurosmc.robot import RigidBodyRobot
from neurosmc.trajectories.reference import JointReference

CHUNK = 4096  # path samples solved and differentiated at once: memory stays flat with the run's length


def by_chunks(function, *rows: torch.Tensor, size: int = CHUNK):
    """``function`` over consecutive chunks of ``size`` rows of ``rows`` (each (T, ...)), its
    outputs (a tensor or a tuple of tensors, rows first) concatenated: (T, ...)."""
    outputs = [function(*(r[i : i + size] for r in rows)) for i in range(0, rows[0].shape[0], size)]
    if isinstance(outputs[0], tuple):
        return tuple(torch.cat(parts) for parts in zip(*outputs, strict=True))
    return torch.cat(outputs)


class CartesianPath(Protocol):
    """A desired end-effector position path; each method maps t: (T,) to (T, 3)."""

    def position(self, t: torch.Tensor) -> torch.Tensor: ...
    def velocity(self, t: torch.Tensor) -> torch.Tensor: ...
    def acceleration(self, t: torch.Tensor) -> torch.Tensor: ...


def _position_jacobian(robot: RigidBodyRobot, q: torch.Tensor) -> torch.Tensor:
    return robot.jacobian(q)[:, :3]  # (T, 3, n)


def solve_never_failing(a: torch.Tensor, b: torch.Tensor, damping: float = 1e-9) -> torch.Tensor:
    """x with a x = b for each row of a: (T, m, m), b: (T, m); where a row's matrix is singular to
    the working precision (an iterate exactly at a singular configuration, which one machine's
    LU finds and another's does not), its damped least-squares solution (aᵀa + μ²I)⁻¹ aᵀ b instead.
    No exception either way, so whether a path is refused as singular is decided by the conditioning
    check on the solved path alone, on every machine."""
    x, info = torch.linalg.solve_ex(a, b)
    bad = (info != 0) | ~torch.isfinite(x).all(-1)
    if bool(bad.any()):
        at = a[bad].transpose(1, 2)
        eye = torch.eye(a.shape[-1], dtype=a.dtype, device=a.device)
        x = x.clone()
        x[bad] = torch.linalg.solve(at @ a[bad] + damping**2 * eye, (at @ b[bad][..., None])[..., 0])
    return x


class _NearSingular(Exception):
    """An iterate of the inverse kinematics came nearer a singular configuration than allowed:
    ``smallest`` is its position Jacobian's smallest singular value (m/rad)."""

    def __init__(self, smallest: float):
        super().__init__(smallest)
        self.smallest = smallest


def _conditioned(jac: torch.Tensor, singular: float) -> None:
    """:class:`_NearSingular` where a row's Jacobian jac: (T, 3, n) has a smallest singular value
    below ``singular`` (checked before any step is solved with it; 0 checks nothing)."""
    if singular > 0:
        smallest = float(smallest_singular_value(jac).min())
        if not smallest >= singular:
            raise _NearSingular(smallest)


def _newton(robot, q, target, iterations: int, tol: float, singular: float = 0.0) -> torch.Tensor:
    """Newton steps on FK(q) = target, all rows at once. q, target: (T, 3). ``singular``: see
    :func:`_conditioned`."""
    for _ in range(iterations):
        residual = target - robot.end_effector_position(q)
        if residual.abs().max() < tol:
            break
        jac = _position_jacobian(robot, q)
        _conditioned(jac, singular)
        q = q + solve_never_failing(jac, residual)
    return q


def _damped_newton(robot, q, target, iterations: int, tol: float, posture: torch.Tensor, damping: float,
                   singular: float = 0.0):
    """Damped least-squares steps on FK(q) = target with the posture's null-space step, all rows
    at once, until both steps are below ``tol``. q, target: (T, n), (T, 3); posture: (n,)."""
    eye = torch.eye(3, dtype=q.dtype, device=q.device)
    for _ in range(iterations):
        position, jac = robot.position_and_jacobian(q)  # (T, 3), (T, 3, n): one pass of kinematics
        _conditioned(jac, singular)
        residual = target - position
        gram = jac @ jac.transpose(1, 2)
        task = (jac.transpose(1, 2) @ torch.linalg.solve(gram + damping**2 * eye, residual[..., None]))[..., 0]
        away = posture - q
        projected = solve_never_failing(gram, (jac @ away[..., None])[..., 0])  # (JJᵀ)⁻¹ J away
        null = away - (jac.transpose(1, 2) @ projected[..., None])[..., 0]
        q = q + task + null
        if residual.abs().max() < tol and null.abs().max() < tol:
            break
    return q


def _out_of_reach(robot, q: torch.Tensor, target: torch.Tensor, damping: float = 1e-3, iterations: int = 200):
    """The workspace error when damped least-squares steps from q (1, n), which approach the
    nearest reachable point without ever solving with a singular matrix, leave ``target`` (1, 3)
    more than 1e-9 m away: an iterate near a singular configuration is then the arm stretched
    toward a point it cannot reach, not a singular point on the path."""
    eye = torch.eye(3, dtype=q.dtype, device=q.device)
    for _ in range(iterations):
        position, jac = robot.position_and_jacobian(q)
        residual = target - position
        if float(residual.norm()) < 1e-10:
            return
        gram = jac @ jac.transpose(1, 2)
        q = q + (jac.transpose(1, 2) @ torch.linalg.solve(gram + damping**2 * eye, residual[..., None]))[..., 0]
    residual = float((target - robot.end_effector_position(q)).norm())
    if not residual < 1e-9:
        raise ValueError(f"the path leaves the arm's workspace: inverse kinematics residual {residual:.3g} m")


def solve_path(
    robot: RigidBodyRobot,
    targets: torch.Tensor,
    q_start: torch.Tensor,
    waypoint_every: int = 250,
    tol: float = 1e-12,
    newton=None,
    singular_tolerance: float = 0.0,
    time: torch.Tensor | None = None,
) -> torch.Tensor:
    """Joint angles (T, n) reaching each target (T, 3), on the branch of q_start (n,).

    Solves every ``waypoint_every``-th target in sequence, each from the previous solution (a
    waypoint the iteration does not reach from there, as where the path swings the arm fast past a
    near-singular configuration, is approached through the targets halfway, down to consecutive
    samples), then all targets at once from the waypoints linearly interpolated.
    ``newton(robot, q, targets, iterations, tol, singular)``: the iteration (default: Newton steps
    for a square Jacobian). An iterate whose position Jacobian's smallest singular value is below
    ``singular_tolerance`` (m/rad) on the way to the next sample is refused as the singular
    configuration it is, at that sample's ``time`` (T,; the sample's index without it), before any
    step is solved with it: the same verdict on every machine, however its LU treats a matrix
    singular to round-off.
    """
    _newton_steps = newton or _newton
    num = targets.shape[0]

    def toward(k_from: int, q_from: torch.Tensor, k_to: int) -> list[tuple[int, torch.Tensor]]:
        try:
            q = _newton_steps(robot, q_from, targets[k_to : k_to + 1], iterations=50, tol=tol,
                              singular=singular_tolerance)
        except _NearSingular as near:
            if k_to - k_from <= 1:  # even from the sample before: near a singularity, or out of reach
                _out_of_reach(robot, q_from, targets[k_to: k_to + 1])
                at = time[k_to: k_to + 1] if time is not None else torch.tensor([float(k_to)])
                check_conditioning(torch.tensor([near.smallest]), at, singular_tolerance)
            q = None
        if q is not None:
            if bool(((q - q_from).abs() > math.pi).any()):  # the same pose, whole turns away: the nearest turn
                q = q_from + torch.remainder(q - q_from + math.pi, 2 * math.pi) - math.pi
            residual = float((targets[k_to] - robot.end_effector_position(q)[0]).norm())
            if residual < 1e-9:
                return [(k_to, q)]
            if k_to - k_from <= 1:  # not even from the sample before: out of reach
                raise ValueError(f"the path leaves the arm's workspace: inverse kinematics residual {residual:.3g} m")
        halfway = toward(k_from, q_from, (k_from + k_to) // 2)
        return halfway + toward(halfway[-1][0], halfway[-1][1], k_to)

    coarse = torch.arange(0, num, waypoint_every).tolist()
    if coarse[-1] != num - 1:
        coarse.append(num - 1)
    solved = [(0, _newton_steps(robot, q_start[None], targets[:1], iterations=50, tol=tol))]
    for k in coarse[1:]:
        solved += toward(solved[-1][0], solved[-1][1], k)
    idx = [k for k, _ in solved]
    waypoints = torch.cat([q for _, q in solved])  # (W, n)
    if len(idx) == 1:  # a single target: its waypoint is the solution (checked below)
        return _checked(robot, waypoints, targets)
    knots = torch.tensor(idx, dtype=targets.dtype, device=targets.device)
    rows = torch.arange(num, dtype=targets.dtype, device=targets.device)
    seg = (torch.searchsorted(knots, rows, right=True) - 1).clamp(0, len(idx) - 2)
    frac = ((rows - knots[seg]) / (knots[seg + 1] - knots[seg]))[:, None]
    guess = waypoints[seg] + frac * (waypoints[seg + 1] - waypoints[seg])
    q = by_chunks(lambda g, x: _newton_steps(robot, g, x, iterations=30 if newton is None else 200, tol=tol),
                  guess, targets)
    return _checked(robot, q, targets)


def smallest_singular_value(jac: torch.Tensor) -> torch.Tensor:
    """(T,) the smallest singular value of each position Jacobian jac: (T, 3, n), m/rad."""
    return torch.linalg.svdvals(jac)[:, -1]


def check_conditioning(smallest: torch.Tensor, time: torch.Tensor, tolerance: float) -> None:
    """A clear ValueError where ``smallest`` (T,), the position Jacobian's smallest singular value
    along the path, falls below ``tolerance`` (m/rad) at some control instant of time: (T,)."""
    worst = int(torch.argmin(smallest))
    if not bool(smallest[worst] >= tolerance):
        raise ValueError(f"the path passes through a singular configuration of the arm: the position Jacobian's "
                         f"smallest singular value is {float(smallest[worst]):.3g} m/rad at t = "
                         f"{float(time[worst]):.3f} s (below singular_tolerance = {tolerance:g} m/rad)")


def _check_path(robot, q: torch.Tensor, time: torch.Tensor, tolerance: float) -> None:
    """:func:`check_conditioning` of the position Jacobian along q: (T, n)."""
    smallest = by_chunks(lambda qq: smallest_singular_value(_position_jacobian(robot, qq)), q)
    check_conditioning(smallest, time, tolerance)


def _checked(robot, q: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """q unchanged if FK(q) reaches every target (T, 3) to 1e-9 m, else a clear ValueError."""
    worst = by_chunks(lambda qq, x: (x - robot.end_effector_position(qq)).norm(dim=-1), q, targets).max().item()
    if not worst < 1e-9:
        raise ValueError(f"the path leaves the arm's workspace: inverse kinematics residual {worst:.3g} m")
    return q


def joint_reference_from_cartesian(
    robot: RigidBodyRobot,
    path: CartesianPath,
    time: torch.Tensor,
    q_start: torch.Tensor,
    start_tolerance: float = 1e-3,
    method: str = "auto",
    damping: float = 1e-3,
    singular_tolerance: float = 1e-3,
) -> JointReference:
    """Map a Cartesian path to (q_d, q̇_d, q̈_d) on the control grid.

    Args:
        robot: the arm, at least 3 joints (a position task).
        path: the desired end-effector path.
        time: (T,) control instants, evenly spaced.
        q_start: (n,) configuration that selects the IK branch; FK(q_start) must lie within
            ``start_tolerance`` metres of the path's start.
        method: ``"auto"`` (the square Jacobian's exact derivatives for 3 joints, damped least
            squares for more), ``"exact"`` or ``"dls"`` (see the module docstring).
        damping: μ of the damped least-squares steps (m).
        singular_tolerance: the least smallest singular value of the position Jacobian allowed
            along the path (m/rad); a path closer to a singular configuration is refused.
    """
    if method not in ("auto", "exact", "dls"):
        raise ValueError(f"method must be auto, exact or dls, got {method!r}")
    n = robot.n_joints
    if n < 3 or (method == "exact" and n != 3):
        raise ValueError(f"a Cartesian position path needs {'exactly ' if method == 'exact' else 'at least '}"
                         f"3 joints, this arm has {n}")
    dtype, device = robot.dtype, robot.device
    time = time.to(dtype=dtype, device=device)
    q_start = torch.as_tensor(q_start, dtype=dtype, device=device)
    x = path.position(time)
    gap = (robot.end_effector_position(q_start[None])[0] - x[0]).norm().item()
    if gap > start_tolerance:
        raise ValueError(f"the start configuration is {gap:.4f} m from the path's start (limit {start_tolerance} m)")
    if not singular_tolerance >= 0:
        raise ValueError(f"singular_tolerance must be a non-negative number (m/rad), got {singular_tolerance}")
    if method == "dls" or (method == "auto" and n > 3):
        reference = _damped_reference(robot, path, time, q_start, damping, singular_tolerance)
        _check_path(robot, reference.q, time, singular_tolerance)
        return reference
    q = solve_path(robot, x, q_start, singular_tolerance=singular_tolerance, time=time)
    _check_path(robot, q, time, singular_tolerance)  # before J⁻¹ is taken
    qd, qdd = by_chunks(functools.partial(_joint_rates, robot), q, path.velocity(time), path.acceleration(time))
    return JointReference(time=time, q=q, qd=qd, qdd=qdd, position=x)


def _joint_rates(robot, q: torch.Tensor, xd: torch.Tensor, xdd: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """q̇ = J⁻¹ ẋ and q̈ = J⁻¹ (ẍ − J̇ q̇) of a square position Jacobian. q, xd, xdd: (T, 3)."""
    jac = _position_jacobian(robot, q)
    qd = solve_never_failing(jac, xd)

    def velocity(qq: torch.Tensor) -> torch.Tensor:  # J(qq) q̇, as a directional derivative of FK
        return torch.func.jvp(robot.end_effector_position, (qq,), (qd,))[1]

    _, jdot_qd = torch.func.jvp(velocity, (q,), (qd,))  # J̇ q̇ = d/dε J(q + ε q̇) q̇
    return qd, solve_never_failing(jac, xdd - jdot_qd)


def _damped_reference(robot, path, time: torch.Tensor, q_start: torch.Tensor, damping: float,
                      singular_tolerance: float = 0.0) -> JointReference:
    """q_d by damped least squares nearest q_start; q̇_d, q̈_d by fourth-order central differences."""
    if time.numel() < 2:
        raise ValueError("a damped least-squares reference needs at least two control instants")
    h = float(time[1] - time[0])
    if not torch.allclose(time[1:] - time[:-1], torch.full_like(time[1:], h), rtol=1e-9, atol=0):
        raise ValueError("a damped least-squares reference needs evenly spaced control instants")
    if not (damping > 0 and damping == damping):
        raise ValueError(f"damping must be positive, got {damping}")
    steps = torch.arange(-2, time.numel() + 2, dtype=time.dtype, device=time.device)
    wide = time[0] + h * steps  # two samples beyond each end
    newton = functools.partial(_damped_newton, posture=q_start, damping=damping)
    q = solve_path(robot, path.position(wide), q_start, tol=1e-14, newton=newton,
                   singular_tolerance=singular_tolerance, time=wide)
    qd = (q[:-4] - 8 * q[1:-3] + 8 * q[3:-1] - q[4:]) / (12 * h)
    qdd = (-q[:-4] + 16 * q[1:-3] - 30 * q[2:-2] + 16 * q[3:-1] - q[4:]) / (12 * h * h)
    return JointReference(time=time, q=q[2:-2], qd=qd, qdd=qdd, position=path.position(time))

"""Cartesian paths mapped to joint references by inverse kinematics (pytorch-kinematics).

q_d:   Newton iterations on FK(q) = x_d, continued along the path from a starting configuration so
       the solution stays on that configuration's elbow branch;
q̇_d:  J⁻¹ ẋ_d;
q̈_d:  J⁻¹ (ẍ_d − J̇ q̇_d), with J̇ q̇_d = d²/dε² FK(q + ε q̇_d) at ε = 0, the second
       forward-mode derivative of the forward kinematics along q̇_d (four times cheaper than a
       forward-mode derivative of the Jacobian, and the same to round-off).
"""

from __future__ import annotations

from typing import Protocol

import torch

from neurosmc.robot import RigidBodyRobot
from neurosmc.trajectories.reference import JointReference


class CartesianPath(Protocol):
    """A desired end-effector position path; each method maps t: (T,) to (T, 3)."""

    def position(self, t: torch.Tensor) -> torch.Tensor: ...
    def velocity(self, t: torch.Tensor) -> torch.Tensor: ...
    def acceleration(self, t: torch.Tensor) -> torch.Tensor: ...


def _position_jacobian(robot: RigidBodyRobot, q: torch.Tensor) -> torch.Tensor:
    return robot.jacobian(q)[:, :3]  # (T, 3, n)


def _newton(robot, q, target, iterations: int, tol: float) -> torch.Tensor:
    """Newton steps on FK(q) = target, all rows at once. q, target: (T, 3)."""
    for _ in range(iterations):
        residual = target - robot.end_effector_position(q)
        if residual.abs().max() < tol:
            break
        q = q + torch.linalg.solve(_position_jacobian(robot, q), residual)
    return q


def solve_path(
    robot: RigidBodyRobot,
    targets: torch.Tensor,
    q_start: torch.Tensor,
    waypoint_every: int = 250,
    tol: float = 1e-12,
) -> torch.Tensor:
    """Joint angles (T, n) reaching each target (T, 3), on the branch of q_start (n,).

    Solves every ``waypoint_every``-th target in sequence, each from the previous solution, then
    all targets at once from the waypoints linearly interpolated.
    """
    num = targets.shape[0]
    idx = torch.arange(0, num, waypoint_every).tolist()
    if idx[-1] != num - 1:
        idx.append(num - 1)
    waypoints = []
    q = q_start[None]
    for k in idx:
        q = _newton(robot, q, targets[k : k + 1], iterations=50, tol=tol)
        waypoints.append(q[0])
    waypoints = torch.stack(waypoints)  # (W, n)
    if len(idx) == 1:  # a single target: its waypoint is the solution (checked below)
        return _checked(robot, waypoints, targets)
    knots = torch.tensor(idx, dtype=targets.dtype, device=targets.device)
    rows = torch.arange(num, dtype=targets.dtype, device=targets.device)
    seg = (torch.searchsorted(knots, rows, right=True) - 1).clamp(0, len(idx) - 2)
    frac = ((rows - knots[seg]) / (knots[seg + 1] - knots[seg]))[:, None]
    guess = waypoints[seg] + frac * (waypoints[seg + 1] - waypoints[seg])
    q = _newton(robot, guess, targets, iterations=30, tol=tol)
    return _checked(robot, q, targets)


def _checked(robot, q: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """q unchanged if FK(q) reaches every target (T, 3) to 1e-9 m, else a clear ValueError."""
    worst = (targets - robot.end_effector_position(q)).norm(dim=-1).max().item()
    if not worst < 1e-9:
        raise ValueError(f"the path leaves the arm's workspace: inverse kinematics residual {worst:.3g} m")
    return q


def joint_reference_from_cartesian(
    robot: RigidBodyRobot,
    path: CartesianPath,
    time: torch.Tensor,
    q_start: torch.Tensor,
    start_tolerance: float = 1e-3,
) -> JointReference:
    """Map a Cartesian path to (q_d, q̇_d, q̈_d) on the control grid.

    Args:
        robot: the arm; needs exactly 3 joints (a position task with a square Jacobian).
        path: the desired end-effector path.
        time: (T,) control instants.
        q_start: (n,) configuration that selects the IK branch; FK(q_start) must lie within
            ``start_tolerance`` metres of the path's start.
    """
    if robot.n_joints != 3:
        raise ValueError(f"a Cartesian position path needs a 3-joint arm, this one has {robot.n_joints}")
    dtype, device = robot.dtype, robot.device
    time = time.to(dtype=dtype, device=device)
    q_start = torch.as_tensor(q_start, dtype=dtype, device=device)
    x = path.position(time)
    xd = path.velocity(time)
    xdd = path.acceleration(time)
    gap = (robot.end_effector_position(q_start[None])[0] - x[0]).norm().item()
    if gap > start_tolerance:
        raise ValueError(f"the start configuration is {gap:.4f} m from the path's start (limit {start_tolerance} m)")
    q = solve_path(robot, x, q_start)
    jac = _position_jacobian(robot, q)
    qd = torch.linalg.solve(jac, xd)

    def velocity(qq: torch.Tensor) -> torch.Tensor:  # J(qq) q̇, as a directional derivative of FK
        return torch.func.jvp(robot.end_effector_position, (qq,), (qd,))[1]

    _, jdot_qd = torch.func.jvp(velocity, (q,), (qd,))  # J̇ q̇ = d/dε J(q + ε q̇) q̇
    qdd = torch.linalg.solve(jac, xdd - jdot_qd)
    return JointReference(time=time, q=q, qd=qd, qdd=qdd, position=x)

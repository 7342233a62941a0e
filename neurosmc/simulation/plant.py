"""The simulated plant: rigid-body dynamics plus joint friction."""

from __future__ import annotations

import torch

from neurosmc.robot import JointFriction, RigidBodyRobot, dynamics


class Plant:
    """q̈ = M(q)⁻¹ (τ − C(q, q̇) q̇ − G(q) − f(q, q̇)), eq. (1) with the friction of eq. (41).

    Args:
        robot: the arm (possibly with per-seed inertial parameters).
        friction: joint friction, or None for none.
    """

    def __init__(self, robot: RigidBodyRobot, friction: JointFriction | None = None):
        self.robot = robot
        self.friction = friction

    def net_torque(self, q: torch.Tensor, qd: torch.Tensor, tau: torch.Tensor) -> torch.Tensor:
        """The torque that moves the arm: τ less the joint friction. q, qd, tau: (B, n) -> (B, n)."""
        return tau if self.friction is None else tau - self.friction(q, qd)

    def acceleration(self, q: torch.Tensor, qd: torch.Tensor, tau: torch.Tensor) -> torch.Tensor:
        """q, qd, tau: (B, n) -> q̈: (B, n)."""
        return dynamics.forward_dynamics(self.robot.model, q, qd, self.net_torque(q, qd, tau))

    def end_effector_position(self, q: torch.Tensor) -> torch.Tensor:
        """(B, 3) from the dynamics' own forward kinematics (equal to pytorch-kinematics' to
        1e-15, tested; cheaper inside the loop)."""
        return self.robot.body_end_effector_position(q)

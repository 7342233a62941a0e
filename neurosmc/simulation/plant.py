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

    def acceleration(self, q: torch.Tensor, qd: torch.Tensor, tau: torch.Tensor) -> torch.Tensor:
        """q, qd, tau: (B, n) -> q̈: (B, n)."""
        if self.friction is not None:
            tau = tau - self.friction(q, qd)
        return dynamics.forward_dynamics(self.robot.model, q, qd, tau)

    def end_effector_position(self, q: torch.Tensor) -> torch.Tensor:
        """(B, 3) from the dynamics' own forward kinematics (equal to pytorch-kinematics' to
        1e-15, tested; cheaper inside the loop)."""
        return self.robot.body_end_effector_position(q)

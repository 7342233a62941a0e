"""Batched rigid-body dynamics of a serial revolute chain, in the world frame.

Everything is expressed in world coordinates with spatial (Plücker) vectors taken at the world
origin: a motion is (angular velocity, linear velocity of the body point at the origin), a force is
(moment about the origin, force). In those coordinates the joint motion subspaces need no frame
transforms between links, so the recursions of the classical algorithms become prefix and suffix
sums over the link axis and the only loop left is the chain of rotations.

- ``mass_matrix_from``: composite rigid body algorithm (Featherstone, RBDA §6.2), the composite
  inertias by suffix sums.
- ``inverse_dynamics_from``: recursive Newton–Euler (RBDA §5.3): velocities and accelerations by
  prefix sums, body forces, joint torques from the transmitted forces by suffix sums.
- ``forward_dynamics``: both on one kinematics pass, then a batched solve of M qdd = tau − bias.

Small tensors make every torch op cost its dispatch overhead, so the code keeps the op count low:
body-fixed vectors are rotated by one matmul, spatial 6-vectors travel as (B, n, 6) tensors.

Shapes: q, qd, qdd, tau: (B, n). Body inertial parameters may carry a leading batch dimension
(per-seed payloads) and broadcast.
"""

from __future__ import annotations

import dataclasses

import torch

from neurosmc.robot.chain_model import ChainModel


@dataclasses.dataclass(frozen=True)
class ChainKinematics:
    """World-frame placement of every body for one batch of configurations.

    rotation: (B, n, 3, 3) body orientations; origin: (B, n, 3) joint origins (= body origins);
    axis: (B, n, 3) joint axes; com: (B, n, 3) centres of mass; end_effector: (B, 3);
    com_offset: (B, n, 3) com − origin; step: (B, n, 3) from each origin to the next (the last
    body: to the end effector when welded to it, else zero).
    """

    rotation: torch.Tensor
    origin: torch.Tensor
    axis: torch.Tensor
    com: torch.Tensor
    end_effector: torch.Tensor
    com_offset: torch.Tensor
    step: torch.Tensor
    principal_axes: torch.Tensor


def kinematics(model: ChainModel, q: torch.Tensor) -> ChainKinematics:
    """Forward kinematics of every body. q: (B, n)."""
    placement, linear, quadratic = model.joint_motion_terms  # each (n, 3, 3)
    s, c = torch.sin(q)[..., None, None], torch.cos(q)[..., None, None]
    local = (placement + quadratic) + s * linear - c * quadratic  # (B, n, 3, 3) body i in body i-1
    local_i = local.unbind(1)
    rotations = [local_i[0]]
    for i in range(1, model.n_joints):
        rotations.append(rotations[-1] @ local_i[i])
    rotation = torch.stack(rotations, dim=1)  # (B, n, 3, 3)
    # body-fixed vectors (axis, com, next joint / end effector) rotated at once: (B, n, 3, 3)
    rotated = rotation @ model.body_vectors  # (B, n, 3, 6)
    axis, com_offset, step = rotated[..., :3].unbind(-1)  # each (B, n, 3)
    principal = rotated[..., 3:]  # (B, n, 3, 3) principal axes of inertia, world frame
    # p_{i+1} = p_i + R_i p0_{i+1}; the first placement is already in the world frame
    reach = step.cumsum(1) + model.base_position  # (B, n, 3): p_2, ..., p_n, p_ee
    origin = reach - step  # p_1, ..., p_n
    if model.ee_body == model.n_joints - 1:
        end_effector = reach[:, -1]
    else:
        end_effector = origin[:, model.ee_body] + (rotation[:, model.ee_body] @ model.ee_position)
    return ChainKinematics(rotation, origin, axis, origin + com_offset, end_effector, com_offset, step, principal)


@dataclasses.dataclass(frozen=True)
class _WorldInertia:
    """Spatial inertias at the world origin: mass (.., n), first moment h = m c (B, n, 3),
    rotational inertia about the origin (B, n, 3, 3); ``subspace``: joint axes as spatial
    motions S_i = (z_i, p_i × z_i), (B, n, 6)."""

    mass: torch.Tensor
    first_moment: torch.Tensor
    rot_inertia: torch.Tensor
    subspace: torch.Tensor


def _world_inertia(model: ChainModel, kin: ChainKinematics) -> _WorldInertia:
    c = kin.com
    axes = kin.principal_axes  # R I Rᵀ = (R Q) diag(d) (R Q)ᵀ with I = Q diag(d) Qᵀ
    inertia_com = (axes * model.principal_moments[..., None, :]) @ axes.transpose(-1, -2)  # (B, n, 3, 3)
    outer = c[..., :, None] * c[..., None, :]  # c cᵀ
    parallel = (c * c).sum(-1)[..., None, None] * model.eye3 - outer
    mass = model.mass
    subspace = torch.cat([kin.axis, torch.linalg.cross(kin.origin, kin.axis, dim=-1)], dim=-1)
    return _WorldInertia(mass, mass[..., None] * c, inertia_com + mass[..., None, None] * parallel, subspace)


def _apply_inertia(mass, first_moment, rot_inertia, motion):
    """Spatial inertia times k spatial motions per body: (I ω + h × v, m v − h × ω).

    mass (.., n), first_moment (B, n, 3), rot_inertia (B, n, 3, 3), motion (B, n, k, 6) -> (B, n, k, 6).
    """
    angular, linear = motion[..., :3], motion[..., 3:]
    h = first_moment[:, :, None]
    moment = (rot_inertia @ angular.transpose(-1, -2)).transpose(-1, -2) + torch.linalg.cross(h, linear, dim=-1)
    force = mass[..., None, None] * linear - torch.linalg.cross(h, angular, dim=-1)
    return torch.cat([moment, force], dim=-1)


def _cross_motion(velocity, motion):
    """Spatial motion cross product V ×m X for (B, n, 6) tensors."""
    w, v = velocity[..., None, :3], velocity[..., 3:]
    both = torch.linalg.cross(w, motion.unflatten(-1, (2, 3)), dim=-1)  # (ω × xω, ω × xv)
    return both.flatten(-2) + torch.cat([torch.zeros_like(v), torch.linalg.cross(v, motion[..., :3], dim=-1)], -1)


def _cross_force(velocity, force):
    """Spatial force cross product V ×* F for (B, n, 6) tensors."""
    w, v = velocity[..., None, :3], velocity[..., 3:]
    both = torch.linalg.cross(w, force.unflatten(-1, (2, 3)), dim=-1)  # (ω × fn, ω × ff)
    return both.flatten(-2) + torch.cat([torch.linalg.cross(v, force[..., 3:], dim=-1), torch.zeros_like(v)], -1)


def _suffix_sum(x: torch.Tensor) -> torch.Tensor:
    """x: (B, n, k) -> sum over links i..n-1 for each i: (B, n, k)."""
    return x.flip(1).cumsum(1).flip(1)


def mass_matrix_from(model: ChainModel, kin: ChainKinematics, inertia: _WorldInertia | None = None) -> torch.Tensor:
    """Composite rigid body algorithm. Returns M: (B, n, n), symmetric positive definite."""
    w = _world_inertia(model, kin) if inertia is None else inertia
    batch, n = kin.com.shape[:2]
    # composites of bodies i..n-1: first moment and rotational inertia summed in one matmul
    packed = torch.cat([w.first_moment, w.rot_inertia.reshape(batch, n, 9)], dim=-1)  # (B, n, 12)
    composite = _suffix_sum(packed)
    comp_h, comp_inertia = composite[..., :3], composite[..., 3:].reshape(batch, n, 3, 3)
    force = _apply_inertia(model.composite_mass, comp_h, comp_inertia, w.subspace[:, :, None])[:, :, 0]
    a = w.subspace @ force.transpose(-1, -2)  # a[j, i] = S_j · I^c_i S_i, used for j <= i
    return torch.triu(a) + torch.triu(a, diagonal=1).transpose(-1, -2)


def inverse_dynamics_from(
    model: ChainModel,
    kin: ChainKinematics,
    qd: torch.Tensor | None,
    qdd: torch.Tensor | None,
    with_gravity: bool = True,
    inertia: _WorldInertia | None = None,
) -> torch.Tensor:
    """Recursive Newton–Euler. qd, qdd: (B, n) or None for zero. Returns tau: (B, n)."""
    w = _world_inertia(model, kin) if inertia is None else inertia
    subspace = w.subspace
    acc = torch.zeros_like(subspace) if qdd is None else subspace * qdd[..., None]
    if qd is not None:
        # V_i = sum_{j<=i} S_j qd_j; joint j adds the velocity-product term V_j ×m S_j qd_j
        joint_velocity = subspace * qd[..., None]
        velocity = joint_velocity.cumsum(1)
        acc = acc + _cross_motion(velocity, joint_velocity)
    acc = acc.cumsum(1)
    if with_gravity:  # a fictitious upward acceleration of the base stands for gravity
        acc = acc + model.base_acceleration
    if qd is None:
        force = _apply_inertia(w.mass, w.first_moment, w.rot_inertia, acc[:, :, None])[:, :, 0]
    else:  # I A + V ×* (I V), both inertia products in one pass
        both = _apply_inertia(w.mass, w.first_moment, w.rot_inertia, torch.stack([acc, velocity], dim=2))
        force = both[:, :, 0] + _cross_force(velocity, both[:, :, 1])
    transmitted = _suffix_sum(force)  # (B, n, 6): force across joint i
    return (subspace * transmitted).sum(-1)


def forward_dynamics(model: ChainModel, q: torch.Tensor, qd: torch.Tensor, tau: torch.Tensor) -> torch.Tensor:
    """qdd solving M(q) qdd = tau − C(q, qd) qd − G(q). q, qd, tau: (B, n) -> (B, n).

    The solve never raises: a seed whose state is not finite gets a non-finite qdd, and the other
    seeds are unaffected.
    """
    kin = kinematics(model, q)
    inertia = _world_inertia(model, kin)
    mass = mass_matrix_from(model, kin, inertia)
    bias = inverse_dynamics_from(model, kin, qd, None, inertia=inertia)
    return torch.linalg.solve_ex(mass, tau - bias, check_errors=False)[0]


def potential_energy_from(model: ChainModel, kin: ChainKinematics) -> torch.Tensor:
    """(B,) gravitational potential energy, zero at the world origin."""
    return -(model.mass * (kin.com @ model.gravity)).sum(-1)

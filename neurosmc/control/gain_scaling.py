"""Gains per joint shaped by the arm's inertia (``gain_scaling=effective_inertia`` or ``inertia``).

A fixed gain acts on a light joint as on a heavy one: a torque τ_i on joint i alone changes its
velocity by (M⁻¹)_ii τ_i dt in a sample, so gains chosen for one arm's heavy joints chatter, or
diverge, on another arm's wrist. With gain scaling each controller gain that is a torque per unit of
error (N·m per rad, per rad/s, per unit of s: a controller's ``INERTIA_GAINS``) is multiplied per
joint by

    w_i = m_i / max_j m_j

at the starting angles q0, m_i either

- ``effective_inertia``: 1 / (M(q0)⁻¹)_ii, what the joint weighs with the other joints free, which
  sets its one-sample step; or
- ``inertia``: M_ii(q0), the mass matrix's diagonal, what it weighs with the others held.

They differ where two axes nearly line up: the Panda's joints 1 and 3 at its starting angles have
M_11 = 1.40 kg·m² but an effective inertia of 0.038. The heaviest joint keeps the gain given, every
joint gets the same gain per unit of its inertia, and one number (tuned once) sets the level. A
gain given per joint is shaped the same way; a grid's gain per seed becomes one per seed and joint.
Inertia is not load: a joint's gravity torque is not scaled with it, which a model-free law's gains
must still overcome.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping

import torch

SCALINGS = ("none", "inertia", "effective_inertia")


def effective_inertia(robot, q0: torch.Tensor) -> torch.Tensor:
    """m: (n,) float64, 1 / (M(q0)⁻¹)_ii, each joint's inertia with the others free; q0: (n,)."""
    mass = robot.mass_matrix(q0.reshape(1, -1))[0].to(torch.float64)
    return 1.0 / torch.linalg.inv(mass).diagonal()


def inertia_weights(robot, q0: torch.Tensor, scaling: str = "effective_inertia") -> torch.Tensor:
    """w: (n,) float64, m_i / max_j m_j for q0: (n,) the starting angles; m the effective inertia
    (:func:`effective_inertia`), or M_ii for ``scaling="inertia"``."""
    if scaling == "inertia":
        m = robot.mass_matrix(q0.reshape(1, -1))[0].diagonal().to(torch.float64)
    elif scaling == "effective_inertia":
        m = effective_inertia(robot, q0)
    else:
        raise ValueError(f"gain_scaling must be one of {', '.join(SCALINGS)}, got {scaling!r}")
    return m / m.max()


def inertia_gains(target) -> tuple[str, ...]:
    """The constructor arguments of the controller class ``target`` that gain scaling shapes; a
    one-line ``ValueError`` for a class that declares none."""
    names = tuple(getattr(target, "INERTIA_GAINS", ()))
    if not names:
        why = getattr(target, "INERTIA_GAINS_WHY", "it declares no INERTIA_GAINS (the gains that are torques "
                                                   "per unit of error)")
        raise ValueError(f"gain scaling does not apply to {target.__name__}: {why}")
    return names


def scaled_gains(target, given: Mapping, weights: torch.Tensor) -> dict:
    """The constructor arguments ``INERTIA_GAINS`` of ``target`` times ``weights`` (n,): ``given``'s
    value of each (a number, one per joint, or a (B, 1) / (B, n) tensor per seed), else the class's
    default. Numbers come back as lists (one per joint), tensors as (B, n) tensors."""
    defaults = inspect.signature(target).parameters
    scaled = {}
    for name in inertia_gains(target):
        value = given[name] if name in given else defaults[name].default
        if isinstance(value, torch.Tensor):
            scaled[name] = value.to(torch.float64) * weights.to(value.device)
            continue
        vector = torch.as_tensor(value, dtype=torch.float64).flatten()
        if vector.numel() not in (1, weights.numel()):
            raise ValueError(f"gain {name} has {vector.numel()} entries, the arm has {weights.numel()} joints")
        scaled[name] = (vector * weights).tolist()
    return scaled

"""The discrete switching band of a sliding law sampled every dt, from the arm's inertia along the
path (a run-level number per seed and joint, beside the tracking metrics).

Held for one sample, the switching torque Ks f(s) moves the surface of joint i by about
Ks·dt / M_ii (ṡ = q̈_d − q̈ + λė, q̈ ≈ M⁻¹τ): the sign law cannot hold s inside a band narrower than
that, so it chatters between ±Ks every few samples. Inside a boundary layer φ the switching term is
a gain Ks/φ on s, and the sampled loop s_k+1 ≈ (1 − dt·Ks/(φ·M_ii)) s_k is stable only while

    band number = Ks·dt / (φ·M_ii) < 2

(Kc adds Kc·dt/M_ii, negligible beside Ks/φ at the gains here); above 2 the layer chatters like the
sign law. M_ii is the plant's arm's (each seed's own where they differ) at the desired path's
configurations, its smallest value along the path (the joint's worst case).

- ``switching_band``: Ks·dt / min_t M_ii(q_d(t)), rad/s, every law with a switching term;
- ``band_number``: switching_band / φ, the boundary-layer laws only (saturation, tanh).
"""

from __future__ import annotations

import torch

# at most this many path configurations are weighed (evenly spaced samples of the reference)
PATH_POINTS = 500


def smallest_inertia_along(robot, q_path: torch.Tensor, batch: int) -> torch.Tensor:
    """min over the path of each joint's M_ii, per seed: q_path (T, n) -> (batch, n), float64; a
    robot with per-seed inertial parameters (a mass scale, payloads) weighs each seed's own arm
    (the one it starts with: a payload picked up later is not in it)."""
    step = max(1, q_path.shape[0] // PATH_POINTS)
    q = q_path[::step].to(dtype=robot.dtype, device=robot.device)
    if robot.model.mass.dim() == 1:  # one arm for every seed
        diagonal = torch.diagonal(robot.mass_matrix(q), dim1=-2, dim2=-1)
        return diagonal.to(torch.float64).amin(0).cpu().expand(batch, -1).clone()
    smallest = None
    for point in q:  # each seed's arm at one configuration of the path
        diagonal = torch.diagonal(robot.mass_matrix(point.expand(batch, -1)), dim1=-2, dim2=-1).to(torch.float64)
        smallest = diagonal if smallest is None else torch.minimum(smallest, diagonal)
    return smallest.cpu()


def switching_band(controller, robot, q_path: torch.Tensor, dt: float, batch: int) -> dict[str, torch.Tensor]:
    """``switching_band`` and (with a boundary layer) ``band_number``, (batch, n) each, for a
    controller offering ``switching_band_gains`` (the sliding laws); {} for one that does not."""
    gains = getattr(controller, "switching_band_gains", None)
    if gains is None:
        return {}
    n = q_path.shape[-1]
    ks, phi = gains(n, torch.float64, "cpu")
    inertia = smallest_inertia_along(robot, q_path, batch)
    band = ks.to(torch.float64).cpu() * dt / inertia  # (batch, n)
    out = {"switching_band": band}
    if phi is not None:
        out["band_number"] = band / phi.to(torch.float64).cpu()
    return out

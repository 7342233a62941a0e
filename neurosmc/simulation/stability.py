"""What the paper's stability argument says of one control sample, with the plant's true model.

The paper's proofs work with the Lyapunov function V = ½ sᵀ D s (eq. 10) and the closed-loop
error equation D ṡ + C s = τ_m − τ (eq. 5, with τ_m = D(q̈_d + λė) + C(q̇_d + λe) + G), and ask
the switching gain to cover what the rest of the controller leaves: k_m > |Δ| with Δ = Δτ_m for the
model-based law (eq. 16), Δτ_n for SMC (eq. 19), the network's residual for neuro-SMC (eqs. 21, 39).
Per seed, at the sample's state (q, q̇), its torque τ and the plant's acceleration q̈ under it:

- ``lyapunov``: V = ½ sᵀ D(q) s (eq. 10), D the plant's own (per-seed payloads and mass scales);
- ``sliding``: sᵀṡ with ṡ = q̈_d − q̈ + λė (eq. 3 differentiated), the sliding condition's left side;
- ``uncovered``: Δ = τ_m + f − (τ − Ks f(s)), what the switching term is left to cover (f the
  plant's friction); by eq. 5 with friction, Δ = D ṡ + C(q, q̇) s + Ks f(s), C the
  Christoffel-symbol matrix (for which Ḋ − 2C is skew, the property eq. 13 rests on);
- ``margin``: k_m − ‖Δ‖∞, k_m the smallest switching gain (0 for a law without a switching term):
  negative where the magnitude condition (16), (19), (39) fails.

:func:`stability_terms` is written once, entry by entry on :mod:`neurosmc.robot.unrolled`'s scalars:
the eager loop runs it on (B,) tensors, the fused kernel on its symbolic lanes.

A controller offers the gains this needs by two methods (the controller protocol's optional part):
``surface_gain(n, dtype, device) -> (n,)`` λ of s = ė + λ e, and ``switching_bound(n, dtype, device)
-> ()`` k_m ((B, n) and (B,) for gains per seed). A run whose controller has neither has no
stability quantities.
"""

from __future__ import annotations

import torch

from neurosmc.robot import unrolled

STABILITY_FIELDS = ("lyapunov", "sliding", "uncovered", "margin")


def stability_terms(model: unrolled.UnrolledModel, q: list, qd: list, qdd: list, qdd_d: list, ed: list, s: list,
                    switching: list, lam: list, k_m, dynamics: tuple[list, list] | None = None) -> dict:
    """Each argument a list of n scalars (floats, (B,) tensors or symbolic values; ``k_m`` one):
    ``lyapunov`` and ``sliding`` scalars, ``uncovered`` n scalars, ``margin`` a scalar (see the
    module docstring). ``dynamics``: (M(q), C(q, q̇) s) of ``model`` where they are at hand
    already (the fused kernel's first integration stage), else computed here."""
    n = len(q)
    ds = [unrolled.add(unrolled.sub(qdd_d[i], qdd[i]), unrolled.mul(lam[i], ed[i])) for i in range(n)]  # ṡ
    mass, coriolis_s = dynamics or unrolled.mass_matrix_and_coriolis_of(model, q, qd, s)
    mass_s = [unrolled.total(unrolled.mul(mass[i][j], s[j]) for j in range(n)) for i in range(n)]
    mass_ds = [unrolled.total(unrolled.mul(mass[i][j], ds[j]) for j in range(n)) for i in range(n)]
    lyapunov = unrolled.mul(0.5, unrolled.dot(s, mass_s))  # eq. (10)
    uncovered = [unrolled.add(unrolled.add(mass_ds[i], coriolis_s[i]), switching[i]) for i in range(n)]  # eq. (5)
    largest = uncovered[0].abs()
    for value in uncovered[1:]:
        largest = largest.maximum(value.abs())
    return {"lyapunov": lyapunov, "sliding": unrolled.dot(s, ds), "uncovered": uncovered,
            "margin": unrolled.sub(k_m, largest)}  # eqs. (16), (19), (39)


def controller_gains(controller, n: int, dtype, device) -> tuple[torch.Tensor, torch.Tensor] | None:
    """(λ (n,), k_m ()) from the controller's ``surface_gain`` and ``switching_bound`` ((B, n) and
    (B,) where they are per seed); None if it has not both (a subclass whose s is not ė + λ e opts
    out by setting ``surface_gain = None``)."""
    if getattr(controller, "surface_gain", None) is None or getattr(controller, "switching_bound", None) is None:
        return None
    lam = torch.as_tensor(controller.surface_gain(n, dtype, device), dtype=dtype, device=device)
    k_m = torch.as_tensor(controller.switching_bound(n, dtype, device), dtype=dtype, device=device)
    per_seed = lam.dim() == 2 or k_m.dim() == 1
    if not per_seed:
        return lam.expand(n), k_m.reshape(())
    batch = lam.shape[0] if lam.dim() == 2 else k_m.shape[0]
    return lam.expand(batch, n), k_m.expand(batch)


def stability_quantities(chain, q: torch.Tensor, qd: torch.Tensor, qdd: torch.Tensor, qdd_d: torch.Tensor,
                         ed: torch.Tensor, s: torch.Tensor, switching: torch.Tensor, lam: torch.Tensor,
                         k_m: torch.Tensor) -> dict[str, torch.Tensor]:
    """:func:`stability_terms` on tensors: q, qd, qdd, ed, s, switching: (B, n); qdd_d: (n,) or
    (B, n); lam: (n,) or (B, n); k_m: () or (B,); ``chain`` the plant's :class:`~neurosmc.robot.chain_model.ChainModel`.
    Returns lyapunov, sliding, margin: (B,); uncovered: (B, n)."""
    batch = q.shape[0]

    def columns(x):
        return list(x.expand(batch, -1).unbind(-1))

    out = stability_terms(unrolled.model_constants(chain), columns(q), columns(qd), columns(qdd), columns(qdd_d),
                          columns(ed), columns(s), columns(switching),
                          lam.tolist() if lam.dim() == 1 else list(lam.unbind(-1)), k_m)
    return {"lyapunov": out["lyapunov"], "sliding": out["sliding"], "uncovered": torch.stack(out["uncovered"], -1),
            "margin": out["margin"]}

"""Mean, standard deviation and 95% confidence interval over seeds."""

from __future__ import annotations

import math

import torch

# two-sided 97.5% quantiles of Student's t for 1..30 degrees of freedom
_T975 = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
    2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
]


def t_quantile_975(dof: int) -> float:
    """Student t 0.975 quantile; beyond 30 degrees of freedom a series in 1/dof around 1.96."""
    if dof < 1:
        raise ValueError("need at least one degree of freedom")
    if dof <= len(_T975):
        return _T975[dof - 1]
    z = 1.959963984540054
    return z + (z**3 + z) / (4 * dof) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * dof**2)


def summarize(per_seed: torch.Tensor, valid: torch.Tensor) -> dict:
    """Aggregate over the valid seeds.

    per_seed: (B,) or (B, n); valid: (B,) bool.
    Returns {"mean", "std", "ci95", "per_seed"} as JSON-ready lists or floats; invalid seeds are
    ``None`` in ``per_seed``; ``std`` (sample, ddof = 1) and ``ci95``, the half-width t·std/√N,
    are None below two valid seeds.
    """
    x = per_seed.detach().double().cpu()
    valid = valid.cpu()
    good = x[valid]
    count = int(good.shape[0])
    nan = torch.full(x.shape[1:], math.nan, dtype=torch.float64)
    mean = good.mean(0) if count else nan
    std = good.std(0, unbiased=True) if count > 1 else None
    ci = t_quantile_975(count - 1) * std / math.sqrt(count) if count > 1 else None

    def plain(t):
        if t is None:
            return None
        out = t.tolist()
        return _nan_to_none(out)

    rows = [plain(row) if ok else None for row, ok in zip(x, valid.tolist(), strict=True)]
    return {"mean": plain(mean), "std": plain(std), "ci95": plain(ci), "per_seed": rows}


def _nan_to_none(value):
    if isinstance(value, list):
        return [_nan_to_none(v) for v in value]
    return None if isinstance(value, float) and not math.isfinite(value) else value

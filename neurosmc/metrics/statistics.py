"""Mean, standard deviation and 95% confidence interval over seeds (Student's t from scipy.stats)."""

from __future__ import annotations

import math

import torch


def t_quantile_975(dof: int) -> float:
    """Student's t 0.975 quantile at ``dof`` degrees of freedom (``scipy.stats.t``)."""
    from scipy import stats

    if dof < 1:
        raise ValueError("need at least one degree of freedom")
    return float(stats.t.ppf(0.975, dof))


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

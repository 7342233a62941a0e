"""Whether a run's seeds kept the track: the counts and times a run reports beside its errors.

A seed is *lost* when it diverged (its state left the divergence limits and it was frozen) or went
*off track* (it survived, but its joint error reached ``metrics.on_track_threshold`` after
``metrics.settle_time``). The errors of a run are over the seeds that did not diverge, so a run that
lost most of its seeds can show small errors: every report of errors shows these beside them.
"""

from __future__ import annotations

import math

import torch


def track_summary(diverged: torch.Tensor, diverged_time: torch.Tensor, on_track: torch.Tensor | None,
                  left_track_time: torch.Tensor | None) -> dict:
    """JSON-ready counts, fractions and first times of the lost seeds.

    diverged: (B,) bool; diverged_time: (B,) s, the sample each diverged seed diverged at (any
    value elsewhere); on_track: (B,) 1.0 / 0.0, None for a run shorter than the settle time;
    left_track_time: (B,) s, when a seed's error first reached the threshold (NaN where it never did).

    Returns ``num_seeds``, ``diverged``, ``diverged_fraction``, ``first_divergence_s`` (None when
    none diverged); with ``on_track``: ``off_track`` (seeds that survived but left the track),
    ``on_track_fraction`` (of all seeds: a diverged one is not on track), ``first_off_track_s``.
    """
    diverged = diverged.detach().cpu().bool()
    batch = int(diverged.numel())
    count = int(diverged.sum())
    out = {"num_seeds": batch, "diverged": count, "diverged_fraction": count / batch if batch else None,
           "first_divergence_s": _first(diverged_time, diverged)}
    if on_track is not None:
        off = ~diverged & (on_track.detach().cpu() < 0.5)
        out["off_track"] = int(off.sum())
        out["on_track_fraction"] = (batch - count - int(off.sum())) / batch if batch else None
        out["first_off_track_s"] = _first(left_track_time, off) if left_track_time is not None else None
    return out


def _first(times: torch.Tensor, where: torch.Tensor) -> float | None:
    picked = times.detach().cpu().double()[where]
    picked = picked[torch.isfinite(picked)]
    return round(float(picked.min()), 6) if picked.numel() else None


def on_track_seeds(track: dict) -> int | None:
    """Seeds that kept the track; None for a run shorter than the settle time (not judged)."""
    return track["num_seeds"] - track["diverged"] - track["off_track"] if "off_track" in track else None


def lost_seeds(track: dict) -> int:
    """Seeds that diverged or went off track."""
    return track["diverged"] + track.get("off_track", 0)


def track_warning(track: dict, label: str = "") -> str | None:
    """One line saying how many seeds were lost and from when, or None when none was; e.g.
    ``warning: neuro-SMC: 29 of 32 seeds diverged (the first at t = 1.1 s); the errors are over the
    other 3``."""
    parts = []
    batch = track["num_seeds"]
    if track["diverged"]:
        parts.append(f"{track['diverged']} of {batch} seeds diverged (the first at t = "
                     f"{_seconds(track['first_divergence_s'])})")
    if track.get("off_track"):
        who = f"{track['off_track']} more of {batch}" if track["diverged"] else \
            f"{track['off_track']} of {batch} seed{'s' if batch != 1 else ''}"
        parts.append(f"{who} went off track "
                     f"(the first at t = {_seconds(track['first_off_track_s'])})")
    if not parts:
        return None
    left = batch - track["diverged"]
    tail = f"; the errors are over the other {left}" if track["diverged"] and left else ""
    return f"warning: {label + ': ' if label else ''}{' and '.join(parts)}{tail}"


def _seconds(value: float | None) -> str:
    return "?" if value is None or not math.isfinite(value) else f"{value:.3g} s"


def track_status(track: dict | None) -> str:
    """``ok`` when every seed kept the track (or none diverged in a run too short to judge it),
    ``all seeds diverged``, else ``lost track: N of B seeds (D diverged)``."""
    if track is None:
        return "ok"
    batch, lost = track["num_seeds"], lost_seeds(track)
    if batch and track["diverged"] == batch:
        return "all seeds diverged"
    if lost == 0:
        return "ok"
    return f"lost track: {lost} of {batch} seeds ({track['diverged']} diverged)"

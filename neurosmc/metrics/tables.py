"""Markdown tables comparing a reproduction with the paper's Tables 1 and 2."""

from __future__ import annotations

from neurosmc.metrics.track import on_track_seeds
from neurosmc.paper import PAPER_TABLE1_CARTESIAN_ERROR_M, PAPER_TABLE2_RMS_JOINT_ERROR_RAD


def _pm(stat: dict, index: int | None = None) -> str:
    mean, ci = stat["mean"], stat["ci95"]
    if index is not None:
        mean, ci = (mean[index] if mean else None), (ci[index] if ci else None)
    if mean is None:
        return "n/a (all diverged)"
    return f"{mean:.3e}" if ci is None else f"{mean:.3e} ± {ci:.1e}"


def _ratio(a: dict, b: dict, index: int | None = None) -> str:
    num, den = b["mean"], a["mean"]
    if index is not None:
        num, den = (num[index] if num else None), (den[index] if den else None)
    if num is None or den is None or den == 0:
        return "n/a"
    return f"{num / den:.2f}"


def _kept(metrics: dict, name: str) -> str:
    """``SMC: 32 on track, 0 diverged`` (on track only where the run lasted past the settle time)."""
    track = metrics.get("track") or {}
    on = on_track_seeds(track) if track else None
    if on is None:
        return f"{name}: {metrics['diverged']} diverged"
    return f"{name}: {on} on track, {track['off_track']} off track, {track['diverged']} diverged"


def comparison_tables(smc: dict, nsmc: dict) -> str:
    """Tables 1 and 2 side by side with the paper; ± is the 95% confidence half-width over seeds."""
    p1, p2 = PAPER_TABLE1_CARTESIAN_ERROR_M, PAPER_TABLE2_RMS_JOINT_ERROR_RAD
    lines = [
        f"Seeds: {smc['num_seeds']} each; {_kept(smc, 'SMC')}; {_kept(nsmc, 'neuro-SMC')}. "
        "Here: mean ± 95% CI over the seeds that did not diverge.",
        "",
        "Table 1. Cartesian tracking error (m). The paper does not say whether its number is an RMS or a",
        "maximum, so both are reported against it.",
        "",
        "| error | paper SMC | paper neuro-SMC | paper ratio | SMC here | neuro-SMC here | ratio here |",
        "|---|---|---|---|---|---|---|",
    ]
    paper_ratio = f"{p1['nsmc'] / p1['smc']:.2f}"
    for key, name in (("rms_cartesian_error", "RMS ‖x_d − x‖"), ("max_cartesian_error", "max ‖x_d − x‖")):
        lines.append(f"| {name} | {p1['smc']:.4f} | {p1['nsmc']:.4f} | {paper_ratio} | {_pm(smc[key])} | "
                     f"{_pm(nsmc[key])} | {_ratio(smc[key], nsmc[key])} |")
    lines += [
        "",
        "Table 2. RMS joint tracking error (rad). Ratio = neuro-SMC / SMC.",
        "",
        "| joint | paper SMC | paper neuro-SMC | paper ratio | SMC here | neuro-SMC here | ratio here |",
        "|---|---|---|---|---|---|---|",
    ]
    stat_s, stat_n = smc["rms_joint_error"], nsmc["rms_joint_error"]
    for j in range(len(p2["smc"])):
        lines.append(f"| {j + 1} | {p2['smc'][j]:.3e} | {p2['nsmc'][j]:.3e} | {p2['nsmc'][j] / p2['smc'][j]:.2f} | "
                     f"{_pm(stat_s, j)} | {_pm(stat_n, j)} | {_ratio(stat_s, stat_n, j)} |")
    lines += [
        "",
        "Also measured (not in the paper): max |τ| (N·m) and chattering, the mean |τ_k − τ_{k−1}| per sample.",
        "",
        "| joint | max abs τ SMC | max abs τ neuro-SMC | chattering SMC | chattering neuro-SMC |",
        "|---|---|---|---|---|",
    ]
    for j in range(len(p2["smc"])):
        lines.append(f"| {j + 1} | {_pm(smc['max_abs_torque'], j)} | {_pm(nsmc['max_abs_torque'], j)} | "
                     f"{_pm(smc['chattering'], j)} | {_pm(nsmc['chattering'], j)} |")
    return "\n".join(lines) + "\n"

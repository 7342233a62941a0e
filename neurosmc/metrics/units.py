"""What each metric and each swept option is measured in, for the axes and columns a person reads.

A metric is stored in SI (metres, radians, N·m); :func:`display` says how a figure shows it
(Cartesian errors in mm). An option's unit is looked up by its last name (``controller.Ks`` → Ks);
an option not listed has no unit shown rather than a guessed one.
"""

from __future__ import annotations

# metric key -> (what it is, its SI unit; "" for a pure number)
METRICS: dict[str, tuple[str, str]] = {
    "rms_cartesian_error": ("Cartesian RMS error", "m"),
    "steady_rms_cartesian_error": ("last lap's Cartesian RMS error", "m"),
    "max_cartesian_error": ("largest Cartesian error", "m"),
    "rms_joint_error": ("joint RMS error", "rad"),
    "chattering": ("chattering, mean |τ_k − τ_k−1|", "N·m"),
    "applied_chattering": ("applied torque's chattering, mean |τ_a,k − τ_a,k−1|", "N·m"),
    "max_abs_torque": ("peak |τ|", "N·m"),
    "final_abs_compensation": ("final |q_n|", "rad"),
    "switching_band": ("switching band Ks·dt / min M_ii", "rad/s"),
    "band_number": ("band number Ks·dt / (φ·min M_ii)", ""),
    "final_weight_norm": ("final ‖w‖", ""),
    "max_weight_norm": ("largest ‖w‖", ""),
    "steady_start_weight_norm": ("‖w‖ at the last lap's start", ""),
    "stability_margin": ("stability margin min k_m − ‖Δ‖∞", "N·m"),
    "sliding_condition_fraction": ("fraction of samples with sᵀṡ < 0", ""),
    "on_track_fraction": ("fraction of seeds on track", ""),
    "diverged_fraction": ("fraction of seeds diverged", ""),
}

# how a figure shows an SI unit: (unit shown, factor from SI)
_SHOWN = {"m": ("mm", 1e3)}

# an option's last name -> its unit ("" for a pure number)
OPTIONS: dict[str, str] = {
    "Ks": "N·m", "Kc": "N·m·s/rad", "lam": "1/s", "Kp": "N·m/rad", "Kd": "N·m·s/rad",
    "boundary_layer": "rad/s", "observer_gain": "1/s",
    "dt": "s", "plant_dt": "s", "duration": "s", "payload_step_time": "s",
    "payload": "kg", "payload_mass_max": "kg", "payload_step_mass_max": "kg",
    "mass_scale": "", "mass_scale_std": "", "link_mass_scale_std": "", "friction_scale_std": "",
    "friction_coefficient_std": "", "momentum": "", "num_seeds": "", "hidden_units": "",
    "sensor_noise_q": "rad", "sensor_noise_qd": "rad/s", "start_offset_std": "rad", "start_velocity_std": "rad/s",
    "radius": "m", "amplitude": "m", "tilt": "rad", "angular_rate": "rad/s",
}


def display(metric: str) -> tuple[str, float]:
    """(axis label with its unit, the factor from the stored SI value to the one shown) of
    ``metric``: ``rms_cartesian_error`` → ("Cartesian RMS error (mm)", 1000)."""
    name, unit = METRICS.get(metric, (metric, None))
    shown, factor = _SHOWN.get(unit, (unit, 1.0))
    if shown is None:  # a metric this table does not know: its key, no unit claimed
        return metric, 1.0
    return (f"{name} ({shown})" if shown else f"{name} (dimensionless)"), factor


def option_label(key: str) -> str:
    """``key`` with its unit where :data:`OPTIONS` knows it: ``controller.Ks (N·m)``,
    ``learning.momentum (dimensionless)``, else ``key`` alone."""
    unit = OPTIONS.get(key.rsplit(".", 1)[-1])
    if unit is None:
        return key
    return f"{key} ({unit or 'dimensionless'})"

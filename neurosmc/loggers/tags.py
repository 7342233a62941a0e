"""TensorBoard tag names, defined once. Per-joint tags end in ``joint<j>`` (1-based)."""

JOINT_ERROR = "tracking/joint_error/joint{j}"
CARTESIAN_ERROR = "tracking/cartesian_error"
TORQUE = "control/tau/joint{j}"
SWITCHING = "control/switching/joint{j}"
SURFACE = "control/s/joint{j}"
COMPENSATION = "network/q_n/joint{j}"
UPDATE_NORM = "network/update_norm"
WEIGHT_NORM = "network/weight_norm"
DIVERGED = "tracking/diverged"
LYAPUNOV = "stability/lyapunov"  # V = ½ sᵀ D s, eq. (10)
MARGIN = "stability/margin"  # k_m − ‖Δ‖∞, eqs. (16), (19), (39)

# suffixes of a statistic over seeds; individual seeds are ``seed<b>``
MEAN, LOW, HIGH = "mean", "p05", "p95"

# the quantities of a logged sample, in the order the logger writes them, each with what it is
QUANTITIES = (
    (JOINT_ERROR, "|e| per joint (rad)"),
    (CARTESIAN_ERROR, "‖x_d − x‖ (m)"),
    (TORQUE, "τ per joint (N·m)"),
    (SWITCHING, "the switching term Ks sgn(s) per joint"),
    (SURFACE, "the sliding surface s per joint"),
    (COMPENSATION, "q_n per joint (with a network)"),
    (UPDATE_NORM, "‖Δw‖ of the sample's update (with learning)"),
    (WEIGHT_NORM, "‖w‖ after it (with learning)"),
    (LYAPUNOV, "V = ½ sᵀ D s (with the stability monitors)"),
    (MARGIN, "k_m − ‖Δ‖∞ (with the stability monitors)"),
)


def tags_markdown() -> str:
    """The README's list of the scalar tags the logger writes (``<j>``: the joint, from 1)."""
    lines = [f"- `{tag.format(j='<j>')}/{{{MEAN},{LOW},{HIGH},seed<b>}}`: {what}" for tag, what in QUANTITIES]
    lines.append(f"- `{DIVERGED}`: the seeds diverged by that sample")
    return "\n".join(lines)

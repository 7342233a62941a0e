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

"""The paper's published numbers (Jung, IJCAS): its set-up (Section 6: the initial joint angles,
the gains, the network's size and learning rate) and Tables 1 and 2. Written here once: the
components' defaults are these (``SlidingModeController(lam=LAM, ...)``), the configs read the
components' defaults through their schemas (``neurosmc/config_schema.py``) and q0 through the
``paper`` resolver (``q0: ${paper:Q0}``)."""

from __future__ import annotations

Q0 = (0.6378, 0.8260, -1.2445)  # rad: the arm's initial joint angles, on the circle's start (the IK elbow branch)
LAM = 10.0  # λ of the sliding surface s = ė + λe (eq. 3), every joint
KC = 1.0  # K_c = diag[1, 1, 1] (eq. 17)
KS = 100.0  # K_s = diag[100, 100, 100] (eq. 17)
HIDDEN_UNITS = 6  # the RBF-like network's hidden units (eqs. 6-7)
LEARNING_RATE = 0.002  # η' = η λ of eq. (25), with the paper's η = 0.0002 and λ = 10 (variant=readings/literal_rate: η)

PAPER_TABLE1_CARTESIAN_ERROR_M = {"smc": 0.0062, "nsmc": 0.0018}
PAPER_TABLE2_RMS_JOINT_ERROR_RAD = {
    "smc": [4.9740e-04, 0.0048, 0.0046],
    "nsmc": [2.3973e-04, 0.0011, 0.0034],
}


def paper_values() -> dict:
    return {
        "table1_cartesian_error_m": dict(PAPER_TABLE1_CARTESIAN_ERROR_M),
        "table2_rms_joint_error_rad": {k: list(v) for k, v in PAPER_TABLE2_RMS_JOINT_ERROR_RAD.items()},
    }

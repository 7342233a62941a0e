"""The paper's published numbers (Jung, IJCAS): its set-up (the initial joint angles of
Section 6) and Tables 1 and 2. Code and tests read them here; the robot configs write q0 out
(``configs/robot/three_link_rods.yaml``, checked equal to this by ``tests/test_configs.py``)."""

from __future__ import annotations

Q0 = (0.6378, 0.8260, -1.2445)  # rad: the arm's initial joint angles, on the circle's start (the IK elbow branch)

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

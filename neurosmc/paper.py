"""The paper's published numbers (Jung, IJCAS): Tables 1 and 2."""

from __future__ import annotations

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

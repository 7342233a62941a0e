"""Reference paths in Cartesian or joint space, mapped to (q_d, q̇_d, q̈_d) on the control grid."""

from neurosmc.trajectories.cartesian import CartesianPath, joint_reference_from_cartesian, solve_path
from neurosmc.trajectories.figure_eight import FigureEight
from neurosmc.trajectories.joint_sinusoid import JointSinusoid
from neurosmc.trajectories.reference import JointReference
from neurosmc.trajectories.slanted_circle import SlantedCircle

__all__ = [
    "CartesianPath",
    "FigureEight",
    "JointReference",
    "JointSinusoid",
    "SlantedCircle",
    "joint_reference_from_cartesian",
    "solve_path",
]

"""Figures from finished rollouts (the only package that imports matplotlib)."""

from neurosmc.plots.arm import animate_arm, plot_configuration
from neurosmc.plots.paper_figures import figure_compensation, figure_desired_trajectory, figure_tracking

__all__ = ["animate_arm", "figure_compensation", "figure_desired_trajectory", "figure_tracking", "plot_configuration"]

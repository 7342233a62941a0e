"""Figures from finished rollouts (the only package that imports matplotlib)."""

from neurosmc.plots.paper_figures import figure_compensation, figure_desired_trajectory, figure_tracking

__all__ = ["figure_compensation", "figure_desired_trajectory", "figure_tracking"]

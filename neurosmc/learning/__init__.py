"""Online update rules for the compensator network."""

from neurosmc.learning.momentum import MomentumFeedbackLearning

__all__ = ["MomentumFeedbackLearning"]

"""Online update rules for the compensator network (the protocol: :mod:`neurosmc.learning.momentum`)."""

from neurosmc.learning.lewis import LewisLearning
from neurosmc.learning.lyapunov import LyapunovLearning
from neurosmc.learning.momentum import MomentumFeedbackLearning

__all__ = ["LewisLearning", "LyapunovLearning", "MomentumFeedbackLearning"]

"""Controllers: the sliding surface, non-model-based SMC, and neuro-SMC by reference compensation."""

from neurosmc.control.sliding_mode import (
    ControlOutput,
    NeuroSlidingModeController,
    SlidingModeController,
    sliding_surface,
    tracking_errors,
)

__all__ = ["ControlOutput", "NeuroSlidingModeController", "SlidingModeController", "sliding_surface", "tracking_errors"]

"""Per-seed metrics and their aggregates over seeds."""

from neurosmc.metrics.statistics import summarize, t_quantile_975
from neurosmc.metrics.tracking import TrackingMetrics

__all__ = ["TrackingMetrics", "summarize", "t_quantile_975"]

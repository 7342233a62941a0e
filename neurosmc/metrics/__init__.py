"""Per-seed metrics and their aggregates over seeds."""

from neurosmc.metrics.stability import StabilityMonitors
from neurosmc.metrics.statistics import summarize, t_quantile_975
from neurosmc.metrics.tracking import TrackingMetrics, cartesian_error

__all__ = ["StabilityMonitors", "TrackingMetrics", "cartesian_error", "summarize", "t_quantile_975"]

"""Loggers: observers of the closed loop that write dashboards."""

from neurosmc.loggers import tags
from neurosmc.loggers.tensorboard import TensorBoardLogger

__all__ = ["TensorBoardLogger", "tags"]

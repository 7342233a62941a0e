"""neurosmc: neural-network-assisted sliding mode control of robot manipulators, batched in torch."""

__version__ = "0.1.0"

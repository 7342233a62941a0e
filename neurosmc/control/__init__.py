"""Controllers: the sliding surface, non-model-based SMC, neuro-SMC by reference compensation and
at the torque level, PD, computed torque and model-based SMC (eq. 9); the baselines (PD with
gravity compensation, integral sliding mode, time-delay estimation, model-based SMC with a
disturbance observer, Slotine–Li adaptive control, super-twisting; Lewis's NN controller); switching functions."""

from neurosmc.control.arm_model import ArmModel, ModelError
from neurosmc.control.disturbance_observer import DisturbanceObserverSMC
from neurosmc.control.integral_smc import IntegralSlidingModeController
from neurosmc.control.lewis import LewisController
from neurosmc.control.model_based import ComputedTorqueController, Measurement, ModelSlidingModeController
from neurosmc.control.pd import PDController
from neurosmc.control.pd_gravity import PDGravityController
from neurosmc.control.sliding_mode import (
    ControlOutput,
    NeuroSlidingModeController,
    SlidingModeController,
    sliding_surface,
    tracking_errors,
)
from neurosmc.control.slotine_li import SlotineLiController
from neurosmc.control.super_twisting import SuperTwistingController
from neurosmc.control.switching import SWITCHING, switching_function
from neurosmc.control.time_delay import TimeDelayController
from neurosmc.control.torque_compensation import TorqueCompensationController

__all__ = ["ArmModel", "ComputedTorqueController", "ControlOutput", "DisturbanceObserverSMC",
           "IntegralSlidingModeController", "LewisController", "Measurement", "ModelError",
           "ModelSlidingModeController",
           "NeuroSlidingModeController", "PDController", "PDGravityController", "SWITCHING", "SlidingModeController",
           "SlotineLiController", "SuperTwistingController", "TimeDelayController", "TorqueCompensationController",
           "sliding_surface", "switching_function", "tracking_errors"]

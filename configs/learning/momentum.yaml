# Eqs. (25)-(26): dw = eta' (dq_n/dw)^T Kc v ; w += dw(t) + alpha dw(t-1).
defaults:
  - momentum_schema
  - _self_

_target_: neurosmc.learning.MomentumFeedbackLearning
# learning_rate: eta' = eta * lambda with the paper's eta = 0.0002 (variant=readings/literal_rate: eta itself);
# momentum: alpha of eq. (26).
# torque: commanded (v as computed, the paper's) | applied (v + sat(tau) - tau: the part of v the
#   actuator's effort limit lets through; needs actuator.effort).
# Every number not set here is the class's own default (the paper's: neurosmc.paper); --cfg job prints them.

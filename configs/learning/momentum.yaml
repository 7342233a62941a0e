# Eqs. (25)-(26): dw = eta' (dq_n/dw)^T Kc v ; w += dw(t) + alpha dw(t-1).
defaults:
  - momentum_schema
  - _self_

_target_: neurosmc.learning.MomentumFeedbackLearning
# learning_rate: eta' = eta * lambda with the paper's eta = 0.0002 (variant=readings/literal_rate: eta itself);
# momentum: alpha of eq. (26).
# torque: commanded (v as computed, the paper's) | applied (v + sat(tau) - tau: the part of v the
#   actuator's effort limit lets through; needs actuator.effort).
# rate_per: sample (the paper's: a step per control sample whatever sim.dt) | second (learning_rate per
#   second: each sample's step is learning_rate * sim.dt; 2.0 equals the default 0.002 at 1 ms).
dt: ${sim.dt}     # the control period a rate per second is taken over
# Every number not set here is the class's own default (the paper's: neurosmc.paper); --cfg job prints them.

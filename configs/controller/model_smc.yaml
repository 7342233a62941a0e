# Model-based SMC, eq. (9): tau = D^(qdd_d + lam de) + C^(dq_d + lam e) + G^ + Ks sgn(s).
defaults:
  - model_smc_schema
  - _self_

_target_: neurosmc.control.ModelSlidingModeController
lam: 10.0
Ks: 100.0
switching: sign        # sign | saturation | tanh
boundary_layer: 0.05
model_error:
  mass_scale: 1.0
  payload: 0.0
  friction: false

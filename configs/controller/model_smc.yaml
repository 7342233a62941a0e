# Model-based SMC, eq. (9): tau = D^(qdd_d + lam de) + C^(dq_d + lam e) + G^ + Ks sgn(s).
defaults:
  - model_smc_schema
  - _self_

_target_: neurosmc.control.ModelSlidingModeController
# lam, Ks: the paper's; switching: sign | saturation | tanh; boundary_layer: phi of saturation and tanh;
# model_error.mass_scale, .payload, .friction: as controller=computed_torque (an exact model by default).
# Every number not set here is the class's own default (the paper's: neurosmc.paper); --cfg job prints them.

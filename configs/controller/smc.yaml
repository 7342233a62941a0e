# Non-model-based sliding mode control, eq. (17): tau = Kc (de + lam e) + Ks sgn(s).
defaults:
  - smc_schema
  - _self_

_target_: neurosmc.control.SlidingModeController
# lam, Kc, Ks: the paper's (Kc and Ks a scalar for diag(K, K, K), or one value per joint);
# switching: sign (the paper) | saturation: sat(s / phi) | tanh: tanh(s / phi);
# boundary_layer: phi of saturation and tanh (scalar or per joint).
# Every number not set here is the class's own default (the paper's: neurosmc.paper); --cfg job prints them.

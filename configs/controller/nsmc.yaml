# Neuro-sliding mode control by reference compensation, eq. (20): tau = Kc (de + lam (e + q_n)) + Ks sgn(s).
defaults:
  - nsmc_schema
  - _self_

_target_: neurosmc.control.NeuroSlidingModeController
# lam, Kc, Ks: the paper's (Kc and Ks a scalar for diag(K, K, K), or one value per joint);
# switching: sign (the paper) | saturation: sat(s / phi) | tanh: tanh(s / phi);
# boundary_layer: phi of saturation and tanh (scalar or per joint);
# network_inputs: trajectory (q_d, dq_d, ddq_d, the paper's) | error (e, de).
# Every number not set here is the class's own default (the paper's: neurosmc.paper); --cfg job prints them.

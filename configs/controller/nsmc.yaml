# Neuro-sliding mode control by reference compensation, eq. (20): tau = Kc (de + lam (e + q_n)) + Ks sgn(s).
defaults:
  - nsmc_schema
  - _self_

_target_: neurosmc.control.NeuroSlidingModeController
lam: 10.0
Kc: 1.0
Ks: 100.0
switching: sign        # sign (the paper) | saturation: sat(s / phi) | tanh: tanh(s / phi)
boundary_layer: 0.05   # phi of saturation and tanh (scalar or per joint)
network_inputs: trajectory   # trajectory (q_d, dq_d, ddq_d) | error (e, de)

# Non-model-based sliding mode control, eq. (17): tau = Kc (de + lam e) + Ks sgn(s).
defaults:
  - smc_schema
  - _self_

_target_: neurosmc.control.SlidingModeController
lam: 10.0
Kc: 1.0      # scalar for diag(Kc, Kc, Kc), or one value per joint
Ks: 100.0
switching: sign        # sign (the paper) | saturation: sat(s / phi) | tanh: tanh(s / phi)
boundary_layer: 0.05   # phi of saturation and tanh (scalar or per joint)

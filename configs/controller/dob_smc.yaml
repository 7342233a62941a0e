# Model-based SMC (eq. 9) with the nonlinear disturbance observer of Chen et al. (IEEE TIE 2000):
# tau = eq. (9) - d^, dz/dt = -L z + L (C^ dq + G^ - tau - c dq), d^ = z + c dq, L = c D^-1.
defaults:
  - dob_smc_schema
  - _self_

_target_: neurosmc.control.DisturbanceObserverSMC
# lam, Ks, switching, boundary_layer, model_error: as controller=model_smc; observer_gain: c (positive).
dt: ${sim.dt}     # the control period the observer is integrated over
# Every number not set here is the class's own default (the paper's: neurosmc.paper); --cfg job prints them.

# Super-twisting (Levant 1993): tau = Kc s + k1 |s|^(1/2) sgn(s) + z, dz/dt = k2 sgn(s), s = de + lam e;
# z per seed, from 0. (k1, k2) are checked against Moreno & Osorio 2012's conditions for the stated
# perturbation_gain (delta1) and perturbation_rate (delta2, N m / s).
defaults:
  - super_twisting_schema
  - _self_

_target_: neurosmc.control.SuperTwistingController
# lam, Kc as controller=smc; k1, k2: positive (scalar or per joint).
dt: ${sim.dt}     # the control period z is integrated over
# Every number not set here is the class's own default; --cfg job prints them.

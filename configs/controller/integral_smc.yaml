# Integral sliding mode: s = de + lam e + ki int(e) dt, tau = Kc s + Ks sgn(s) (Slotine & Li 1991, eq. 7.4;
# ki = lam^2 / 4 by default), the integral per seed, from 0.
defaults:
  - integral_smc_schema
  - _self_

_target_: neurosmc.control.IntegralSlidingModeController
# lam, Kc, Ks, switching, boundary_layer: as controller=smc; ki: the integral gain (null: lam^2 / 4).
dt: ${sim.dt}     # the control period the integral is taken over
# Every number not set here is the class's own default (the paper's: neurosmc.paper); --cfg job prints them.

# Time-delay estimation control (Hsia & Gao 1990; Jin et al. 2009): tau = Mbar (qdd_d + Kd de + Kp e)
# + tau(k-1) - Mbar (dq(k) - dq(k-1)) / dt, a constant inertia estimate and the last period's torque and
# differenced velocity in place of a model.
defaults:
  - tde_schema
  - _self_

_target_: neurosmc.control.TimeDelayController
# Kp, Kd: positive (scalar or per joint); inertia: Mbar's diagonal in kg m^2 (scalar or per joint).
dt: ${sim.dt}     # the control period the velocity is differenced over
# Every number not set here is the class's own default; --cfg job prints them.

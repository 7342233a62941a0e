# Slotine-Li adaptive control (IJRR 1987): tau = Y(q, dq, dq_r, ddq_r) a^ + Kd s, da^/dt = Gamma Y^T s,
# dq_r = dq_d + lam e, s = de + lam e; Y the regressor of the arm's dynamics in its inertial parameters
# (10 per body), a^ from the controller's model (model_error), per seed.
defaults:
  - slotine_li_schema
  - _self_

_target_: neurosmc.control.SlotineLiController
# lam, Kd: positive (Kd scalar or per joint); gamma: Gamma's diagonal, a number or one per parameter;
# model_error.mass_scale, .payload, .friction: the model a^ starts from, as controller=computed_torque.
dt: ${sim.dt}     # the control period the estimate is integrated over
# Every number not set here is the class's own default (the paper's: neurosmc.paper); --cfg job prints them.

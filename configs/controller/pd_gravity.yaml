# PD with gravity compensation (Takegaki & Arimoto 1981): tau = Kp e + Kd de + G^(q), G^ from the
# controller's model of the same URDF (exact by default).
defaults:
  - pd_gravity_schema
  - _self_

_target_: neurosmc.control.PDGravityController
# Kp, Kd: positive, scalar for diag(K, K, K), or one value per joint; model_error.mass_scale, .payload,
# .friction: as controller=computed_torque.
# Every number not set here is the class's own default; --cfg job prints them.

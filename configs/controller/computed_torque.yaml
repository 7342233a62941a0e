# Computed torque: tau = D^(qdd_d + Kd de + Kp e) + C^ dq + G^, the model from the same URDF (exact by default).
defaults:
  - computed_torque_schema
  - _self_

_target_: neurosmc.control.ComputedTorqueController
# Kp, Kd: scalar for diag(K, K, K), or one value per joint; model_error.mass_scale: links' masses and
# inertias in the model times this; model_error.payload: kg at the end effector the model believes in;
# model_error.friction: true: the model includes the plant's friction.
# Every number not set here is the class's own default; --cfg job prints them.

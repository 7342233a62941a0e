# Computed torque: tau = D^(qdd_d + Kd de + Kp e) + C^ dq + G^, the model from the same URDF (exact by default).
defaults:
  - computed_torque_schema
  - _self_

_target_: neurosmc.control.ComputedTorqueController
Kp: 400.0
Kd: 40.0
model_error:
  mass_scale: 1.0    # links' masses and inertias in the model times this
  payload: 0.0       # kg at the end effector the model believes in
  friction: false    # true: the model includes the plant's friction

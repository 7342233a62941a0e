# PD control: tau = Kp e + Kd de (no model, no switching term; its sliding surface is de + Kp/Kd e).
defaults:
  - pd_schema
  - _self_

_target_: neurosmc.control.PDController
Kp: 400.0    # scalar for diag(Kp, Kp, Kp), or one value per joint
Kd: 40.0

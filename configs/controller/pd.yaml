# PD control: tau = Kp e + Kd de (no model, no switching term; its sliding surface is de + Kp/Kd e).
defaults:
  - pd_schema
  - _self_

_target_: neurosmc.control.PDController
# Kp, Kd: scalar for diag(K, K, K), or one value per joint.
# Every number not set here is the class's own default; --cfg job prints them.

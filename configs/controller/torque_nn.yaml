# Neuro-SMC with the network at the torque level: tau = Kc s + Ks sgn(s) + q_n, trained by the same v
# (feedback-error learning), the usual alternative to reference compensation (controller=nsmc).
defaults:
  - torque_nn_schema
  - _self_

_target_: neurosmc.control.TorqueCompensationController
# lam, Kc, Ks, switching, boundary_layer, network_inputs: as controller=nsmc.
# Every number not set here is the class's own default (the paper's: neurosmc.paper); --cfg job prints them.

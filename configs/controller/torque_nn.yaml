# Neuro-SMC with the network at the torque level: tau = Kc s + Ks sgn(s) + q_n, trained by the same v
# (feedback-error learning), the usual alternative to reference compensation (controller=nsmc).
defaults:
  - torque_nn_schema
  - _self_

_target_: neurosmc.control.TorqueCompensationController
lam: 10.0
Kc: 1.0
Ks: 100.0
switching: sign        # sign | saturation | tanh
boundary_layer: 0.05   # phi of saturation and tanh
network_inputs: trajectory   # trajectory (q_d, dq_d, ddq_d) | error (e, de)

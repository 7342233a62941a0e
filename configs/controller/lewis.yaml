# Lewis, Yesildirek & Liu 1996's NN robot controller: tau = q_n + Kv r + Kz (||Z||_F + Z_B) r, r = de + lam e,
# the network at the torque level seeing x = (e, de, q_d, dq_d, ddq_d); its tuning laws are learning=lewis and
# its two-layer net network=mlp (variant=baselines/lewis sets all three).
defaults:
  - lewis_schema
  - _self_

_target_: neurosmc.control.LewisController
# lam, Kv (positive), Kz, Z_B (non-negative), network_inputs: lewis | trajectory | error.
# Every number not set here is the class's own default; --cfg job prints them.

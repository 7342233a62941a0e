# Eqs. (25)-(26): dw = eta' (dq_n/dw)^T Kc v ; w += dw(t) + alpha dw(t-1).
defaults:
  - momentum_schema
  - _self_

_target_: neurosmc.learning.MomentumFeedbackLearning
learning_rate: 0.002   # eta' = eta * lambda with the paper's eta = 0.0002; 0.0002 is the literal reading
momentum: 0.9

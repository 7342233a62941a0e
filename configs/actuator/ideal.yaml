# The ideal actuator: the commanded torque acts at once, unlimited (actuator.<key>=... sets a stage).
defaults:
  - actuator_schema
  - _self_

# Every stage off (neurosmc.simulation.actuators.Actuator's defaults), in the order they act:
#   delay          whole control samples from computing a torque to applying it (0 before any was computed)
#   rate_limit     N·m/s per joint: |τ(k) − τ(k−1)| ≤ rate_limit · dt (a number, or a list per joint)
#   effort         N·m per joint: |τ| ≤ effort (a number, a list per joint, or urdf: the URDF's effort limits)
#   time_constant  s per joint: a first-order motor lag T dτa/dt = τ − τa, integrated with the arm
# The learning rule learns from the controller's feedback torque v as commanded (eqs. 22-26;
# learning.torque=applied: from the part of v the effort limit lets through); the metrics report the
# commanded torque and, with an actuator, the applied one beside it.

# A joint-space reference q_d = q0 + A sin(w t); the Cartesian metrics use FK(q_d).
defaults:
  - joint_sinusoid_schema
  - _self_

path:
  _target_: neurosmc.trajectories.JointSinusoid
  amplitude: [0.3, 0.2, 0.3]   # rad, per joint (or one value)
  angular_rate: 1.0            # rad/s, per joint (or one value)
q0: [0.6378, 0.8260, -1.2445]

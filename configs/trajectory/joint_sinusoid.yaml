# A joint-space reference q_d = q0 + A sin(w t); the Cartesian metrics use FK(q_d).
defaults:
  - joint_sinusoid_schema
  - _self_

path:
  _target_: neurosmc.trajectories.JointSinusoid
  amplitude: 0.2              # rad, one value or one per joint
  # angular_rate (rad/s, per joint or one value): JointSinusoid's default
q0: ${robot.q0}                 # the arm's start configuration (its robot option's); it picks the IK branch
